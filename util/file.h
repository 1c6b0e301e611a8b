/* The project's one whole-file reader (the server's configuration and
 * decode inputs, the command line's files, the renderer's package
 * folder).  No other file I/O lives here: decoders/ stays without any. */
#ifndef W3DC_FILE_H
#define W3DC_FILE_H

#include <stddef.h>
#include <sys/stat.h>

/* Reads the regular file at path, of at most max bytes, into a malloc'd
 * buffer with a NUL after its last byte (text can be parsed in place):
 * 0 with *data (the caller frees it), *size and, when st is not NULL, the
 * file's status as it was read; -1 with *why, a static message (errno's
 * text, "not a regular file", "larger than the limit", "out of memory",
 * "shorter than its size").  With W3DC_FILE_NOFOLLOW a symbolic link is
 * refused (the server's catalog files: it serves what it listed). */
#define W3DC_FILE_NOFOLLOW 1u
int w3dc_file_read(const char *path, size_t max, unsigned flags, unsigned char **data,
                   size_t *size, struct stat *st, const char **why);

#endif
