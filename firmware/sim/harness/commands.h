/* commands.h: the line protocol of classhil_sim (prefix hs_cmd_). See README.md for the list. */
#ifndef HS_COMMANDS_H
#define HS_COMMANDS_H

#include <stdio.h>

struct hs;

#define HS_LINE_MAX 8192
#define HS_CMD_OK 0
#define HS_CMD_QUIT 1

/* Runs one command line and writes its one-line answer to out. */
int hs_command(struct hs *h, char *line, FILE *out);

#endif /* HS_COMMANDS_H */
