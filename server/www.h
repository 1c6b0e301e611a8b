/* The viewer's files (www/) that compress, kept in memory with their gzip
 * form, so that its scripts, styles and WebAssembly go gzipped as nginx's
 * gzip_static would send them (docs/SERVER.md).  An entry is the file as
 * it was read, checked against the file's status on every request: a
 * changed file is read again.  Bounded: files of at most 1 MiB, at most
 * 256 of them (the viewer has a few dozen); others are served from the
 * file as they are.  Loop thread only. */
#ifndef W3DC_WWW_H
#define W3DC_WWW_H

#include <sys/stat.h>

#include "buf.h"

struct w3dc_www;

struct w3dc_www *w3dc_www_new(void);
void w3dc_www_free(struct w3dc_www *w);
/* The file at path (its status st, as the caller has it) when it is of a
 * type that compresses (text, scripts, SVG, WebAssembly): 0 with a
 * reference each to its bytes and to its gzip form (NULL when that is not
 * smaller), or -1 when it is not kept (another type, too large, no room,
 * unreadable: the caller serves the file). */
int w3dc_www_get(struct w3dc_www *w, const char *path, const struct stat *st,
                 struct w3dc_buf **identity, struct w3dc_buf **gzip);

#endif
