#include "www.h"

#include <stdlib.h>
#include <string.h>

#include "file.h"
#include "http.h"

#define WWW_MAX_FILE (1u << 20)
#define WWW_MAX_ENTRIES 256

struct entry {
    char *path;
    struct timespec mtime;
    off_t size;
    ino_t ino;
    struct w3dc_buf *identity, *gzip;
};

struct w3dc_www {
    struct entry entries[WWW_MAX_ENTRIES];
    size_t count;
};

struct w3dc_www *w3dc_www_new(void)
{
    return calloc(1, sizeof(struct w3dc_www));
}

static void entry_clear(struct entry *e)
{
    free(e->path);
    w3dc_buf_unref(e->identity);
    w3dc_buf_unref(e->gzip);
    memset(e, 0, sizeof *e);
}

void w3dc_www_free(struct w3dc_www *w)
{
    if (!w)
        return;
    for (size_t i = 0; i < w->count; i++)
        entry_clear(&w->entries[i]);
    free(w);
}

static int compresses(const char *path)
{
    const char *type = w3dc_http_mime(path);
    return strncmp(type, "text/", 5) == 0 || strcmp(type, "application/json") == 0 ||
           strcmp(type, "image/svg+xml") == 0 || strcmp(type, "application/wasm") == 0;
}

static int same_file(const struct entry *e, const struct stat *st)
{
    return e->size == st->st_size && e->ino == st->st_ino &&
           e->mtime.tv_sec == st->st_mtim.tv_sec && e->mtime.tv_nsec == st->st_mtim.tv_nsec;
}

/* Reads path into e (which is empty); -1 when it cannot be kept. */
static int entry_fill(struct entry *e, const char *path)
{
    unsigned char *data;
    size_t size;
    struct stat st;
    const char *why;
    if (w3dc_file_read(path, WWW_MAX_FILE, 0, &data, &size, &st, &why) != 0)
        return -1;
    e->identity = w3dc_buf_copy(data, size);
    free(data);
    e->path = strdup(path);
    if (!e->identity || !e->path) {
        entry_clear(e);
        return -1;
    }
    e->gzip = w3dc_buf_gzip(e->identity);
    e->mtime = st.st_mtim;
    e->size = st.st_size;
    e->ino = st.st_ino;
    return 0;
}

int w3dc_www_get(struct w3dc_www *w, const char *path, const struct stat *st,
                 struct w3dc_buf **identity, struct w3dc_buf **gzip)
{
    if (st->st_size > WWW_MAX_FILE || !compresses(path))
        return -1;
    struct entry *e = NULL, *empty = NULL;
    for (size_t i = 0; i < w->count && !e; i++) {
        if (!w->entries[i].path)
            empty = empty ? empty : &w->entries[i];
        else if (strcmp(w->entries[i].path, path) == 0)
            e = &w->entries[i];
    }
    if (e && !same_file(e, st))
        entry_clear(e);  /* changed: read again */
    if (!e)
        e = empty ? empty : w->count < WWW_MAX_ENTRIES ? &w->entries[w->count++] : NULL;
    /* An empty slot is filled; one that cannot be stays empty. */
    if (!e || (!e->identity && entry_fill(e, path) != 0))
        return -1;
    /* The file read may be newer than the caller's status: the caller's
     * validators must describe these bytes. */
    if (!same_file(e, st))
        return -1;
    *identity = w3dc_buf_ref(e->identity);
    *gzip = e->gzip ? w3dc_buf_ref(e->gzip) : NULL;
    return 0;
}
