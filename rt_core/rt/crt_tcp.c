/* crt_tcp.c: see crt_tcp.h. */
#include "crt_tcp.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

int crt_tcp_is_loopback(const char *addr)
{
    if (strcmp(addr, "localhost") == 0)
        return 1;
    struct in_addr a;
    if (inet_pton(AF_INET, addr, &a) != 1)
        return 0;
    return (ntohl(a.s_addr) >> 24) == 127;
}

int crt_tcp_bind_allowed(const char *addr, const char *token, char *err, size_t errlen)
{
    if (crt_tcp_is_loopback(addr))
        return 0;
    if (!token || !*token) {
        snprintf(err, errlen,
                 "tcp.address = %s is not loopback: set tcp.token in the configuration or CLASSHIL_TOKEN", addr);
        return -1;
    }
    if (strlen(token) > CRT_TOKEN_MAX) { /* it could never match: HELLO.node_name holds 16 bytes */
        snprintf(err, errlen, "tcp.token / CLASSHIL_TOKEN: %zu bytes, at most %d (it travels in HELLO.node_name)",
                 strlen(token), CRT_TOKEN_MAX);
        return -1;
    }
    return 0;
}

int crt_tcp_listen(const char *addr, int port, int *bound_port, char *err, size_t errlen)
{
    struct sockaddr_in sa;
    memset(&sa, 0, sizeof sa);
    sa.sin_family = AF_INET;
    sa.sin_port = htons((unsigned short)port);
    if (strcmp(addr, "localhost") == 0)
        addr = "127.0.0.1";
    if (inet_pton(AF_INET, addr, &sa.sin_addr) != 1) {
        snprintf(err, errlen, "tcp.address: '%s' is not an IPv4 address", addr);
        return -1;
    }
    int fd = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd < 0) {
        snprintf(err, errlen, "socket: %s", strerror(errno));
        return -1;
    }
    int one = 1;
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (bind(fd, (struct sockaddr *)&sa, sizeof sa) != 0 || listen(fd, 8) != 0) {
        snprintf(err, errlen, "tcp %s:%d: %s", addr, port, strerror(errno));
        close(fd);
        return -1;
    }
    socklen_t sl = sizeof sa;
    getsockname(fd, (struct sockaddr *)&sa, &sl);
    if (bound_port)
        *bound_port = ntohs(sa.sin_port);
    return fd;
}

int crt_tcp_accept(int lfd)
{
    int fd = accept4(lfd, NULL, NULL, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0)
        return -1;
    int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    return fd;
}

int crt_token_equal(const char *expected, const void *got, size_t len)
{
    size_t el = strlen(expected);
    const unsigned char *g = got;
    unsigned diff = (unsigned)(el ^ len);
    for (size_t i = 0; i < len; i++)
        diff |= (unsigned)(g[i] ^ (unsigned char)(i < el ? expected[i] : 0));
    return diff == 0;
}
