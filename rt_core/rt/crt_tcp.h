/* crt_tcp.h: the TCP control and telemetry endpoint's socket policy. It listens on 127.0.0.1 by
 * default; any other address is allowed only with a non-empty shared token (from the configuration
 * or CLASSHIL_TOKEN), which every client must then present in its HELLO. */
#ifndef CRT_TCP_H
#define CRT_TCP_H

#include <stddef.h>

#define CRT_TOKEN_MAX 16 /* bytes: the size of HELLO.node_name, where the token travels */

/* 1 when addr is an IPv4 loopback address (127.0.0.0/8) or "localhost". */
int crt_tcp_is_loopback(const char *addr);
/* 0 when listening on addr is allowed with this token (non-empty, at most CRT_TOKEN_MAX bytes, for a
 * non-loopback address), else -1 with err saying why. */
int crt_tcp_bind_allowed(const char *addr, const char *token, char *err, size_t errlen);
/* Non-blocking listening socket on addr:port (port 0 picks one); *bound_port gets the port.
 * Returns the fd or -1 with err. */
int crt_tcp_listen(const char *addr, int port, int *bound_port, char *err, size_t errlen);
/* Accepts one pending client as a non-blocking TCP_NODELAY socket; -1 when none. */
int crt_tcp_accept(int lfd);
/* Constant-time comparison of a presented token (len bytes) with the expected one. 1 when equal. */
int crt_token_equal(const char *expected, const void *got, size_t len);

#endif
