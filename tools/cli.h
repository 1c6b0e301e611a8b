/* What the subcommands share: whole-file I/O, atomic writes, option help.
 * Functions print their own error message ("w3dc: PATH: reason") to stderr
 * and return -1 on failure, 0 on success. */
#ifndef W3DC_CLI_H
#define W3DC_CLI_H

#include <stddef.h>
#include <stdio.h>

/* Reads the whole file into a malloc'd buffer (NUL-terminated one past *size). */
int w3dc_cli_read_file(const char *path, unsigned char **data, size_t *size);

/* Writes data to path through a temporary file in the same folder and a rename,
 * so that a reader never sees a half-written file. */
int w3dc_cli_write_file(const char *path, const void *data, size_t size);

/* True when arg is -h or --help. */
int w3dc_cli_is_help(const char *arg);

/* Opens path for writing ("-" or NULL: stdout). */
FILE *w3dc_cli_open_output(const char *path);

#endif
