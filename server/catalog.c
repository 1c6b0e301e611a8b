#include "catalog.h"

#include <dirent.h>
#include <errno.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "anm.h"
#include "bba.h"
#include "http.h"
#include "log.h"
#include "package.h"
#include "sc3dmc.h"

/* w3dc_package_parse's default cap on a package's text. */
#define MAX_PACKAGE_BYTES (1u << 20)

/* Files up to HELD_FILE_BYTES are held in memory with the catalog (which
 * reads every file anyway, for its hash), up to HELD_TOTAL_BYTES in all:
 * served from there, a small file costs no open, fstat and close per
 * request, and its bytes are always those its ETag names. */
#define HELD_FILE_BYTES (64u << 10)
#define HELD_TOTAL_BYTES (64u << 20)

uint64_t w3dc_catalog_hash(const void *data, size_t size)
{
    const unsigned char *p = data;
    uint64_t h = 0xcbf29ce484222325u;  /* FNV-1a 64 offset basis */
    for (size_t i = 0; i < size; i++)
        h = (h ^ p[i]) * 0x100000001b3u;  /* FNV 64 prime */
    return h;
}

/* Object ids (folder names, and a segment of every URL): letters, digits
 * and ". _ -", not starting with a dot. */
static int valid_id(const char *s)
{
    size_t n = strlen(s);
    if (n == 0 || n >= 128 || s[0] == '.')
        return 0;
    for (size_t i = 0; i < n; i++) {
        char c = s[i];
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
              c == '.' || c == '_' || c == '-'))
            return 0;
    }
    return 1;
}

/* Everything one package build needs. */
struct loader {
    const char *folder;              /* real path of the object's folder */
    const struct w3dc_catalog_limits *limits;
    const struct w3dc_object *prev;  /* the same object in the old catalog */
    time_t prev_scanned;             /* when the old catalog was made */
    struct w3dc_object *obj;
    char *err;
    size_t errsize;
    uint64_t *held;                  /* the catalog's bytes of small files held */
};

static int fail(struct loader *l, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static int fail(struct loader *l, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(l->err, l->errsize, fmt, ap);
    va_end(ap);
    return -1;
}

/* Probes a stream's header: counts for the catalog, a clear error for a
 * stream that is not what its name says. */
static int probe(struct loader *l, struct w3dc_file *f, const unsigned char *data)
{
    switch (f->kind) {
    case W3DC_KIND_MESH: {
        struct w3dc_sc3dmc_info info;
        struct w3dc_sc3dmc_error e = {0};
        if (w3dc_sc3dmc_probe(data, f->size, NULL, &info, &e) != 0)
            return fail(l, "%s: %s", f->name, e.message[0] ? e.message : w3dc_sc3dmc_strerror(e.result));
        f->vertices = info.ncoord;
        f->triangles = info.ntriangles;
        return 0;
    }
    case W3DC_KIND_SKELETON: {
        size_t bones = 0;
        struct w3dc_anm_error e = {0};
        int rc = w3dc_anm_probe(data, f->size, NULL, &bones, &e);
        if (rc != 0)
            return fail(l, "%s: %s", f->name, e.message[0] ? e.message : w3dc_anm_strerror(rc));
        f->bones = (uint32_t)bones;
        return 0;
    }
    case W3DC_KIND_ANIMATION: {
        static _Thread_local struct w3dc_bba_header h;  /* large: not on the stack */
        int rc = w3dc_bba_probe(data, f->size, NULL, &h);
        if (rc != 0)
            return fail(l, "%s: %s", f->name, w3dc_bba_strerror(rc));
        f->bones = h.num_bones;
        f->frames = h.num_output_frames;
        f->fps_num = h.fps_num;
        f->fps_den = h.fps_den;
        return 0;
    }
    default:
        return 0;
    }
}

static int same_time(struct timespec a, struct timespec b)
{
    return a.tv_sec == b.tv_sec && a.tv_nsec == b.tv_nsec;
}

/* The prior catalog's record of a file, when it is provably the same file:
 * same real path, inode, size, and mtime and ctime to the nanosecond (ctime
 * cannot be set back, as mtime can), and the record is not racy.  A file
 * changed in the tick the record was made in keeps its timestamps through
 * a rewrite: the kernel stamps files with a coarse clock (a jiffy, 4 ms),
 * and some file systems with whole seconds.  So, as git does with its
 * index, a record whose ctime is not well before the scan that made it
 * (RACY_S) is trusted for nothing and the file is read again; files that
 * stay put become trusted on the next scan. */
#define RACY_S 2
static const struct w3dc_file *unchanged(const struct loader *l, const char *path,
                                         const struct stat *st)
{
    if (!l->prev)
        return NULL;
    for (size_t i = 1; i < l->prev->nfiles; i++) {
        const struct w3dc_file *f = &l->prev->files[i];
        if (strcmp(f->path, path) == 0 && f->size == (uint64_t)st->st_size &&
            same_time(f->mtim, st->st_mtim) && same_time(f->ctim, st->st_ctim) &&
            f->ino == st->st_ino && f->dev == st->st_dev)
            return f->ctim.tv_sec + RACY_S < l->prev_scanned ? f : NULL;
    }
    return NULL;
}

/* Adds the file name (relative to the package) of the given kind, or
 * returns the index it already has.  -1 with l->err set on failure. */
static int add_file(struct loader *l, const char *name, enum w3dc_kind kind)
{
    struct w3dc_object *o = l->obj;
    for (size_t i = 0; i < o->nfiles; i++)
        if (strcmp(o->files[i].name, name) == 0)
            return o->files[i].kind == kind ? (int)i
                                            : fail(l, "%s: named as two kinds of file", name);
    const char *why = w3dc_package_url_problem(name);
    if (why || strlen(name) >= W3DC_CATALOG_NAME_MAX)
        return fail(l, "the URL '%.100s' %s", name, why ? why : "is too long");
    char joined[PATH_MAX], real[PATH_MAX];
    if ((size_t)snprintf(joined, sizeof joined, "%s/%s", l->folder, name) >= sizeof joined)
        return fail(l, "%s: name too long", name);
    if (!realpath(joined, real))
        return fail(l, "%s: %s", name, errno == ENOENT ? "no such file" : "cannot be opened");
    size_t flen = strlen(l->folder);
    if (strncmp(real, l->folder, flen) != 0 || real[flen] != '/')
        return fail(l, "%s: leaves the object's folder (symbolic link)", name);

    struct w3dc_file *grown = realloc(o->files, (o->nfiles + 1) * sizeof *grown);
    if (!grown)
        return fail(l, "out of memory");
    o->files = grown;
    struct w3dc_file *f = &o->files[o->nfiles];
    memset(f, 0, sizeof *f);
    snprintf(f->name, sizeof f->name, "%s", name);
    f->kind = kind;
    if (!(f->path = strdup(real)))
        return fail(l, "out of memory");
    o->nfiles++;  /* from here w3dc_catalog_free releases it */

    struct stat st;
    int fd = w3dc_open_regular(real, &st);
    if (fd < 0)
        return fail(l, "%s: not a regular file", name);
    f->size = (uint64_t)st.st_size;
    f->mtime = st.st_mtime;
    f->mtim = st.st_mtim;
    f->ctim = st.st_ctim;
    f->dev = st.st_dev;
    f->ino = st.st_ino;
    uint64_t cap = kind == W3DC_KIND_PACKAGE ? MAX_PACKAGE_BYTES : l->limits->max_file_bytes;
    if (f->size > cap) {
        close(fd);
        return fail(l, "%s: %llu bytes, over the limit of %llu", name,
                    (unsigned long long)f->size, (unsigned long long)cap);
    }
    const struct w3dc_file *same = kind == W3DC_KIND_PACKAGE ? NULL : unchanged(l, real, &st);
    int hold = kind != W3DC_KIND_PACKAGE && f->size <= HELD_FILE_BYTES &&
               *l->held + f->size <= HELD_TOTAL_BYTES;
    int rc = 0;
    if (same) {
        f->hash = same->hash;
        f->vertices = same->vertices;
        f->triangles = same->triangles;
        f->bones = same->bones;
        f->frames = same->frames;
        f->fps_num = same->fps_num;
        f->fps_den = same->fps_den;
        f->body = hold ? w3dc_buf_ref(same->body) : NULL;
    } else {
        struct w3dc_buf *b = w3dc_buf_new((size_t)f->size);
        if (!b)
            rc = fail(l, "%s: out of memory", name);
        else if (w3dc_read_full(fd, b->data, b->size) != 0)
            rc = fail(l, "%s: read error", name);
        else
            rc = probe(l, f, b->data);
        if (rc == 0) {
            f->hash = w3dc_catalog_hash(b->data, b->size);
            if (kind == W3DC_KIND_PACKAGE || hold)
                f->body = w3dc_buf_ref(b);
            if (kind == W3DC_KIND_PACKAGE)
                f->gzip = w3dc_buf_gzip(b);
        }
        w3dc_buf_unref(b);
    }
    if (f->body && kind != W3DC_KIND_PACKAGE)
        *l->held += f->size;
    close(fd);
    w3dc_http_etag(f->etag, sizeof f->etag, f->hash, f->size, "");
    return rc ? rc : (int)(o->nfiles - 1);
}

/* ---- the package (decoders/package.h parses and validates it) ------------ */

static void to_floats(float *out, const double *in, int n)
{
    for (int i = 0; i < n; i++)
        out[i] = (float)in[i];
}

static int read_shape(struct loader *l, const struct w3dc_package_shape *ps, struct w3dc_shape *s)
{
    to_floats(s->transform, ps->transform, 16);
    s->skeleton = -1;
    if ((s->mesh = add_file(l, ps->filename, W3DC_KIND_MESH)) < 0)
        return -1;
    if (!(s->materials = calloc(ps->material_count, sizeof *s->materials)))
        return fail(l, "out of memory");
    for (size_t i = 0; i < ps->material_count; i++) {
        const struct w3dc_package_material *pm = &ps->materials[i];
        struct w3dc_material *m = &s->materials[s->nmaterials++];
        m->texture = -1;
        to_floats(m->diffuse, pm->diffuse, 3);
        to_floats(m->emissive, pm->emissive, 3);
        to_floats(m->specular, pm->specular, 3);
        m->ambient = (float)pm->ambient;
        m->shininess = (float)pm->shininess;
        m->transparency = (float)pm->transparency;
        if (pm->texture && (m->texture = add_file(l, pm->texture, W3DC_KIND_TEXTURE)) < 0)
            return -1;
    }
    const struct w3dc_package_animation *pa = ps->animation;
    if (!pa)
        return 0;
    if ((s->skeleton = add_file(l, pa->anm_filename, W3DC_KIND_SKELETON)) < 0)
        return -1;
    if (pa->stream_count && !(s->clips = calloc(pa->stream_count, sizeof *s->clips)))
        return fail(l, "out of memory");
    for (size_t i = 0; i < pa->stream_count; i++) {
        struct w3dc_clip *clip = &s->clips[s->nclips];
        const struct w3dc_package_stream *st = &pa->streams[i];
        snprintf(clip->name, sizeof clip->name, "%s", st->name ? st->name : st->file_name);
        if ((clip->file = add_file(l, st->file_name, W3DC_KIND_ANIMATION)) < 0)
            return -1;
        s->nclips++;
    }
    return 0;
}

static int read_package(struct loader *l, const struct w3dc_buf *json)
{
    struct w3dc_object *o = l->obj;
    struct w3dc_package pkg;
    static _Thread_local struct w3dc_package_report report;  /* large: not on the stack */
    report.count = 0;
    int rc = w3dc_package_parse((const char *)json->data, json->size, NULL, &pkg, &report);
    if (rc != W3DC_PACKAGE_OK) {
        const struct w3dc_package_problem *p = report.count ? &report.items[0] : NULL;
        if (p && p->path[0])
            fail(l, "%s: %s", p->path, p->message);
        else
            fail(l, "%s", p ? p->message : w3dc_package_strerror(rc));
        w3dc_package_free(&pkg);
        return -1;
    }
    snprintf(o->name, sizeof o->name, "%s", pkg.name ? pkg.name : o->id);
    rc = (o->shapes = calloc(pkg.shape_count, sizeof *o->shapes)) ? 0 : fail(l, "out of memory");
    for (size_t i = 0; i < pkg.shape_count && rc == 0; i++) {
        rc = read_shape(l, &pkg.shapes[i], &o->shapes[i]);
        o->nshapes++;
    }
    w3dc_package_free(&pkg);
    return rc;
}

/* ---- recordings of live streams ----------------------------------------- */

#define RECORDING_SUFFIX "-live.bba"  /* live.h: {clip}-live.bba */

static int is_recording(const struct dirent *e)
{
    size_t n = strlen(e->d_name), k = sizeof RECORDING_SUFFIX - 1;
    return e->d_name[0] != '.' && n > k && strcmp(e->d_name + n - k, RECORDING_SUFFIX) == 0;
}

/* The recordings of live streams in folder (the object's recordings
 * folder, or the object's own, where older versions wrote them) are clips
 * of the first shape with a skeleton (the one a live stream animates),
 * named after the file without ".bba" ("{clip}-live"), unless the package
 * names the file itself (or a file of that name is in already).  A
 * recording that does not load (over the size limit, damaged) is left out
 * with a warning: the author's package stays valid. */
static int add_recordings(struct loader *l, const char *folder)
{
    struct w3dc_object *o = l->obj;
    const char *own = l->folder;
    l->folder = folder;  /* add_file's files lie inside it */
    struct w3dc_shape *s = NULL;
    for (size_t i = 0; i < o->nshapes && !s; i++)
        if (o->shapes[i].skeleton >= 0)
            s = &o->shapes[i];
    struct dirent **names;
    int n = s ? scandir(l->folder, &names, is_recording, alphasort) : -1;
    int rc = 0;
    for (int i = 0; i < n; i++) {
        const char *name = names[i]->d_name;
        struct w3dc_clip *grown = NULL;
        size_t had = o->nfiles;
        if (rc == 0 && !w3dc_object_file(o, name) &&
            !(grown = realloc(s->clips, (s->nclips + 1) * sizeof *grown)))
            rc = fail(l, "out of memory");
        if (grown) {
            s->clips = grown;
            int f = add_file(l, name, W3DC_KIND_ANIMATION);
            if (f >= 0) {
                struct w3dc_clip *c = &s->clips[s->nclips++];
                snprintf(c->name, sizeof c->name, "%.*s", (int)(strlen(name) - 4), name);
                c->file = f;
            } else {
                w3dc_log(W3DC_LOG_WARN, "%s: %s (a live recording: left out)", o->id, l->err);
                while (o->nfiles > had)  /* the entry add_file appended */
                    free(o->files[--o->nfiles].path);
            }
        }
        free(names[i]);
    }
    if (n >= 0)
        free(names);
    l->folder = own;
    return rc;
}

static void object_free(struct w3dc_object *o)
{
    for (size_t i = 0; i < o->nfiles; i++) {
        free(o->files[i].path);
        w3dc_buf_unref(o->files[i].body);
        w3dc_buf_unref(o->files[i].gzip);
    }
    free(o->files);
    for (size_t i = 0; i < o->nshapes; i++) {
        free(o->shapes[i].materials);
        free(o->shapes[i].clips);
    }
    free(o->shapes);
    memset(o, 0, sizeof *o);
}

/* Loads object id from folder; on failure the object is freed and err
 * says why, prefixed with the package's file name. */
static int load_object(const char *folder, const char *recordings, const char *id,
                       const struct w3dc_catalog_limits *limits,
                       const struct w3dc_object *prev, time_t prev_scanned,
                       struct w3dc_object *o, uint64_t *held, char *err, size_t errsize)
{
    char msg[320], package[W3DC_CATALOG_NAME_MAX];
    struct loader l = {folder, limits, prev, prev_scanned, o, msg, sizeof msg, held};
    memset(o, 0, sizeof *o);
    snprintf(o->id, sizeof o->id, "%s", id);
    snprintf(package, sizeof package, "%s.json", id);
    int rc = add_file(&l, package, W3DC_KIND_PACKAGE);
    if (rc == 0)
        rc = read_package(&l, o->files[0].body);
    if (rc == 0)
        rc = add_recordings(&l, folder);
    if (rc == 0 && recordings)
        rc = add_recordings(&l, recordings);
    if (rc < 0) {
        /* add_file's messages already start with the file's name. */
        if (strncmp(msg, package, strlen(package)) == 0)
            snprintf(err, errsize, "%s", msg);
        else
            snprintf(err, errsize, "%.100s: %.270s", package, msg);
        object_free(o);
        return -1;
    }
    for (size_t i = 1; i < o->nfiles; i++)
        o->raw_bytes += o->files[i].size;
    for (size_t i = 0; i < o->nshapes; i++) {
        const struct w3dc_shape *s = &o->shapes[i];
        o->vertices += o->files[s->mesh].vertices;
        o->triangles += o->files[s->mesh].triangles;
        if (s->skeleton >= 0 && o->files[s->skeleton].bones > o->bones)
            o->bones = o->files[s->skeleton].bones;
    }
    return 0;
}

static int compare_names(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* The ids of the folder, sorted (so the catalog's order is stable). */
static char **list_ids(const char *root, size_t *count)
{
    DIR *d = opendir(root);
    if (!d)
        return NULL;
    char **ids = NULL;
    size_t n = 0;
    struct dirent *e;
    while ((e = readdir(d))) {
        if (!valid_id(e->d_name))
            continue;
        char **grown = realloc(ids, (n + 1) * sizeof *ids);
        if (!grown || !(grown[n] = strdup(e->d_name))) {
            ids = grown ? grown : ids;
            break;
        }
        ids = grown;
        n++;
    }
    closedir(d);
    if (n)
        qsort(ids, n, sizeof *ids, compare_names);
    *count = n;
    return ids ? ids : calloc(1, sizeof *ids);
}

/* The real path of {root}/{id} into out when it is a folder inside root. */
static int inside(const char *root, const char *id, char out[PATH_MAX])
{
    char joined[PATH_MAX];
    struct stat st;
    size_t rlen = strlen(root);
    return (size_t)snprintf(joined, sizeof joined, "%s/%s", root, id) < sizeof joined &&
           realpath(joined, out) && stat(out, &st) == 0 && S_ISDIR(st.st_mode) &&
           strncmp(out, root, rlen) == 0 && out[rlen] == '/';
}

int w3dc_catalog_build(const char *content, const char *recordings,
                       const struct w3dc_catalog_limits *limits,
                       const struct w3dc_catalog *prev, struct w3dc_catalog *out,
                       char *err, size_t errsize)
{
    memset(out, 0, sizeof *out);
    /* The clock the kernel stamps files with (see unchanged). */
    struct timespec now;
    clock_gettime(CLOCK_REALTIME_COARSE, &now);
    out->scanned = now.tv_sec;
    char root[PATH_MAX];
    if (!realpath(content, root)) {
        snprintf(err, errsize, "content folder %s: %s", content, strerror(errno));
        return -1;
    }
    size_t nids = 0;
    char **ids = list_ids(root, &nids);
    if (!ids) {
        snprintf(err, errsize, "content folder %s: cannot be listed", content);
        return -1;
    }
    int rc = -1;
    uint64_t held = 0;
    out->objects = calloc(nids + 1, sizeof *out->objects);
    out->invalid = calloc(nids + 1, sizeof *out->invalid);
    /* The content folder and the recordings folder (absent: none yet),
     * then each object's folder and recordings folder. */
    char rec_root[PATH_MAX];
    int have_rec = recordings && recordings[0] && realpath(recordings, rec_root);
    out->folders = calloc(2 * nids + 2, sizeof *out->folders);
    if (!out->objects || !out->invalid || !out->folders || !(out->folders[0] = strdup(root)) ||
        (have_rec && !(out->folders[1] = strdup(rec_root))))
        goto done;
    out->nfolders = 1 + (size_t)have_rec;
    for (size_t i = 0; i < nids; i++) {
        char joined[PATH_MAX], folder[PATH_MAX], rec[PATH_MAX];
        struct stat st;
        size_t rlen = strlen(root);
        if ((size_t)snprintf(joined, sizeof joined, "%s/%s", root, ids[i]) >= sizeof joined ||
            !realpath(joined, folder) || stat(folder, &st) != 0 || !S_ISDIR(st.st_mode))
            continue;  /* a plain file beside the objects: not an object */
        if (strncmp(folder, root, rlen) != 0 || folder[rlen] != '/') {
            struct w3dc_invalid *bad = &out->invalid[out->ninvalid++];
            snprintf(bad->id, sizeof bad->id, "%s", ids[i]);
            snprintf(bad->error, sizeof bad->error, "the object's folder leaves the content folder");
            continue;
        }
        if (!(out->folders[out->nfolders] = strdup(folder)))
            goto done;
        out->nfolders++;
        int have = have_rec && inside(rec_root, ids[i], rec);
        if (have && !(out->folders[out->nfolders] = strdup(rec)))
            goto done;
        out->nfolders += (size_t)have;
        struct w3dc_object *o = &out->objects[out->nobjects];
        struct w3dc_invalid *bad = &out->invalid[out->ninvalid];
        if (load_object(folder, have ? rec : NULL, ids[i], limits,
                        prev ? w3dc_catalog_find(prev, ids[i]) : NULL, prev ? prev->scanned : 0, o,
                        &held, bad->error, sizeof bad->error) == 0) {
            out->nobjects++;
        } else {
            snprintf(bad->id, sizeof bad->id, "%s", ids[i]);
            out->ninvalid++;
        }
    }
    rc = 0;
done:
    for (size_t i = 0; i < nids; i++)
        free(ids[i]);
    free(ids);
    if (rc) {
        snprintf(err, errsize, "out of memory");
        w3dc_catalog_free(out);
    }
    return rc;
}

void w3dc_catalog_free(struct w3dc_catalog *c)
{
    for (size_t i = 0; i < c->nobjects; i++)
        object_free(&c->objects[i]);
    free(c->objects);
    free(c->invalid);
    for (size_t i = 0; i < c->nfolders; i++)
        free(c->folders[i]);
    free(c->folders);
    memset(c, 0, sizeof *c);
}

const struct w3dc_object *w3dc_catalog_find(const struct w3dc_catalog *c, const char *id)
{
    size_t lo = 0, hi = c->nobjects;
    while (lo < hi) {  /* objects are sorted by id */
        size_t mid = lo + (hi - lo) / 2;
        int cmp = strcmp(c->objects[mid].id, id);
        if (cmp == 0)
            return &c->objects[mid];
        if (cmp < 0)
            lo = mid + 1;
        else
            hi = mid;
    }
    return NULL;
}

const struct w3dc_file *w3dc_object_file(const struct w3dc_object *obj, const char *name)
{
    for (size_t i = 0; i < obj->nfiles; i++)
        if (strcmp(obj->files[i].name, name) == 0)
            return &obj->files[i];
    return NULL;
}
