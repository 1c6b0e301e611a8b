/* The catalog: every package of the content folder, validated, with the
 * files it names (DESIGN.md §4).  A content folder holds one folder per
 * object, `<id>/<id>.json` plus the files that package names.
 *
 * A catalog is built in one go and never changes afterwards; a change on
 * disk builds a new one (w3dc_catalog_build with the previous catalog, so
 * that files whose inode, size, mtime and ctime (nanoseconds) did not
 * change since a record older than the file-system clock's granularity
 * keep their hash and probe results without being read again) and the
 * site swaps them.  Files that are not regular (a FIFO, a device) are
 * refused without blocking.
 *
 * Only files that a valid package names are in the catalog; each one's
 * real path is checked to lie inside its object's folder (no symlink
 * leaves it).  A package that fails validation (bad JSON, a missing file,
 * a stream whose header does not probe, a count over the limits) is left
 * out and listed in `invalid` with a message that names the file and the
 * field, never a file-system path.  Safe on untrusted content. */
#ifndef W3DC_CATALOG_H
#define W3DC_CATALOG_H

#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>
#include <time.h>

#include "buf.h"

#define W3DC_CATALOG_NAME_MAX 256

enum w3dc_kind {
    W3DC_KIND_PACKAGE,    /* the JSON package */
    W3DC_KIND_MESH,       /* .s3d */
    W3DC_KIND_SKELETON,   /* .anm */
    W3DC_KIND_ANIMATION,  /* .bba */
    W3DC_KIND_TEXTURE,
};

struct w3dc_file {
    char name[W3DC_CATALOG_NAME_MAX]; /* as the package names it */
    char *path;                       /* real path */
    enum w3dc_kind kind;
    uint64_t size, hash;              /* hash: FNV-1a 64 of the bytes */
    time_t mtime;                     /* Last-Modified */
    struct timespec mtim, ctim;       /* to the nanosecond: is it unchanged? */
    dev_t dev;
    ino_t ino;
    char etag[48];
    uint32_t vertices, triangles, bones, frames;  /* from the probes */
    uint32_t fps_num, fps_den;        /* an animation's output frame rate, fps_num / fps_den */
    /* Held in memory: the package JSON (and its gzip form), and the small
     * files (up to 64 KiB each, 64 MiB in all; catalog.c); else NULL. */
    struct w3dc_buf *body, *gzip;
};

struct w3dc_material {
    int texture;                      /* file index, -1 = none */
    float diffuse[3], emissive[3], specular[3];
    float ambient, shininess, transparency;
};

struct w3dc_clip {
    char name[128];
    int file;
};

struct w3dc_shape {
    float transform[16];
    int mesh, skeleton;               /* file indexes; skeleton -1 = none */
    struct w3dc_material *materials;
    size_t nmaterials;
    struct w3dc_clip *clips;
    size_t nclips;
};

struct w3dc_object {
    char id[128];
    char name[256];
    struct w3dc_file *files;          /* files[0] is the package */
    size_t nfiles;
    struct w3dc_shape *shapes;
    size_t nshapes;
    uint32_t vertices, triangles, bones;
    uint64_t raw_bytes;               /* every file but the package */
};

struct w3dc_invalid {
    char id[128];
    char error[384];
};

struct w3dc_catalog {
    struct w3dc_object *objects;      /* sorted by id */
    size_t nobjects;
    struct w3dc_invalid *invalid;
    size_t ninvalid;
    char **folders;                   /* the object folders (for watching) */
    size_t nfolders;
    time_t scanned;                   /* when the build started */
};

/* The decode limits are not applied here: a mesh too large for the
 * server to decode is still fine for a client that decodes it. */
struct w3dc_catalog_limits {
    uint64_t max_file_bytes;          /* per file */
};

/* Builds the catalog of the folder content into *out, with the live
 * recordings of object id in {recordings}/{id}/ (live.h; NULL or absent:
 * none) as clips.  prev (may be NULL) is the catalog this one replaces.  Returns 0, or -1 when content cannot
 * be read at all or memory is out (err says which). */
int w3dc_catalog_build(const char *content, const char *recordings,
                       const struct w3dc_catalog_limits *limits,
                       const struct w3dc_catalog *prev, struct w3dc_catalog *out,
                       char *err, size_t errsize);
void w3dc_catalog_free(struct w3dc_catalog *c);
const struct w3dc_object *w3dc_catalog_find(const struct w3dc_catalog *c, const char *id);
/* The file of obj named name, or NULL (only named files exist). */
const struct w3dc_file *w3dc_object_file(const struct w3dc_object *obj, const char *name);
/* FNV-1a 64 of [data, data + size). */
uint64_t w3dc_catalog_hash(const void *data, size_t size);

#endif
