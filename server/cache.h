/* Caches of decoded representations (W3DV/W3DS/W3DA buffers, posters).
 *
 * Memory: an LRU bounded in bytes.  An entry holds the identity buffer and
 * its gzip variant, both shared (w3dc_buf): a hit hands out references, an
 * eviction drops the cache's references while responses in flight keep
 * theirs.  Loop thread only.
 *
 * Disk: one file per key in a folder, so that a restart or a second
 * instance does not decode again.  A file is written to a temporary name
 * and renamed, and starts with a 32-byte header (magic, payload size,
 * CRC-32 of the payload, CRC-32 of the header): a truncated or corrupted
 * file fails the check, is removed and is never served.  Keys are made of
 * the content hash and the decoder version, so a changed input or a new
 * decoder never meets an old entry.  The folder is bounded in bytes
 * (w3dc_disk_cache_bound): past the bound the least recently used entries
 * go (a read refreshes an entry's mtime).  Safe from any thread. */
#ifndef W3DC_CACHE_H
#define W3DC_CACHE_H

#include <stddef.h>
#include <stdint.h>

#include "buf.h"

struct w3dc_cache;

struct w3dc_cache_stats {
    uint64_t hits, misses, bytes, entries, evictions;
};

/* A cache of at most max_bytes (identity + gzip sizes); NULL if out of
 * memory.  max_bytes 0 keeps nothing. */
struct w3dc_cache *w3dc_cache_new(uint64_t max_bytes);
void w3dc_cache_free(struct w3dc_cache *c);
/* The entry of key, now the most recently used: *identity and *gzip (NULL
 * when there is no smaller gzip form) get one reference each for the
 * caller.  Returns 0, or -1 on a miss.  Counts the hit or miss. */
int w3dc_cache_get(struct w3dc_cache *c, const char *key, struct w3dc_buf **identity,
                   struct w3dc_buf **gzip);
/* Stores references to identity and gzip (may be NULL) under key,
 * replacing an entry of the same key, then evicts the least recently used
 * entries above the bound (an entry larger than the bound is not kept).
 * Returns 0, or -1 when memory is out. */
int w3dc_cache_put(struct w3dc_cache *c, const char *key, struct w3dc_buf *identity,
                   struct w3dc_buf *gzip);
/* Drops every entry whose key starts with prefix (a content hash). */
void w3dc_cache_drop(struct w3dc_cache *c, const char *prefix);
void w3dc_cache_stats(const struct w3dc_cache *c, struct w3dc_cache_stats *out);

/* The payload stored under key in dir, or NULL when there is none or the
 * file fails its check (then the file is removed). */
struct w3dc_buf *w3dc_disk_cache_read(const char *dir, const char *key);
/* Writes b under key (temporary file, fsync-free rename).  Returns 0, or -1
 * with errno set to the reason. */
int w3dc_disk_cache_write(const char *dir, const char *key, const struct w3dc_buf *b);

struct w3dc_disk_cache_stats {
    uint64_t files, bytes;        /* entries kept, with their headers */
    uint64_t evicted, stale;      /* entries removed; temporary files removed */
};
/* Bounds the folder dir to max_bytes from now on (0: no bound), for every
 * write of this process, and trims it at once: temporary files that a
 * killed writer left (`KEY.tmp.PID.N` whose PID is gone, or older than a
 * minute) are removed, then the least recently used entries until the rest
 * fits.  A write that takes the folder's known size over the bound trims
 * it again.  Several instances may share the folder, each with its bound.
 * out may be NULL.  Returns 0, or -1 when dir cannot be listed. */
int w3dc_disk_cache_bound(const char *dir, uint64_t max_bytes, struct w3dc_disk_cache_stats *out);

#endif
