/* w3dc pack: textures.  A material's texture reference becomes one file of
 * the package that a browser can show: PNG, JPEG, GIF and BMP are copied as
 * they are; anything else stb_image reads (TGA, PSD, PNM, HDR, ...) and
 * embedded raw pixels are written as PNG.  Every image is decoded once, so
 * a truncated or mislabelled file is an error here rather than a broken
 * texture in the viewer.
 *
 * stb_image and stb_image_write are compiled here with every format and
 * static linkage: render/image.c has its own copy, limited to the formats a
 * browser shows, and the two must not clash.  Static stb leaves functions
 * we do not call (and a few it declares without defining), which GCC
 * reports at the end of the file, hence the file-wide -Wunused-function. */
#include "pack.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

#include "cli.h"

#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#define STBI_NO_STDIO
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#include <stb_image.h>
#define STBI_WRITE_NO_STDIO
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb_image_write.h>
#pragma GCC diagnostic pop

/* The largest side WebGL implementations commonly accept (MAX_TEXTURE_SIZE). */
#define MAX_TEXTURE_SIDE 16384

enum kind { KIND_OTHER, KIND_PNG, KIND_JPEG, KIND_GIF, KIND_BMP };

static enum kind sniff(const unsigned char *d, size_t n)
{
    if (n >= 8 && memcmp(d, "\x89PNG\r\n\x1a\n", 8) == 0)
        return KIND_PNG;
    if (n >= 3 && d[0] == 0xFF && d[1] == 0xD8 && d[2] == 0xFF)
        return KIND_JPEG;
    if (n >= 6 && (memcmp(d, "GIF87a", 6) == 0 || memcmp(d, "GIF89a", 6) == 0))
        return KIND_GIF;
    if (n >= 2 && d[0] == 'B' && d[1] == 'M')
        return KIND_BMP;
    return KIND_OTHER;
}

static const char *const kind_ext[] = {".png", ".png", ".jpg", ".gif", ".bmp"};

struct growbuf {
    unsigned char *data;
    size_t size, cap;
    int failed;
};

static void grow_write(void *user, void *data, int size)
{
    struct growbuf *b = user;
    if (b->failed || size <= 0)
        return;
    if (b->size + (size_t)size > b->cap) {
        size_t cap = b->cap ? b->cap : 4096;
        while (cap < b->size + (size_t)size)
            cap *= 2;
        unsigned char *d = realloc(b->data, cap);
        if (!d) {
            b->failed = 1;
            return;
        }
        b->data = d;
        b->cap = cap;
    }
    memcpy(b->data + b->size, data, (size_t)size);
    b->size += (size_t)size;
}

static int png_encode(const unsigned char *pixels, int w, int h, int comp,
                      struct w3dc_pack_texture *t)
{
    struct growbuf b = {0};
    if (!stbi_write_png_to_func(grow_write, &b, w, h, comp, pixels, w * comp) || b.failed) {
        free(b.data);
        return -1;
    }
    t->data = b.data;
    t->size = b.size;
    t->converted = 1;
    return 0;
}

/* Checks (by decoding) and, for formats a browser may not show, converts.
 * Takes ownership of data. */
static int texture_fill(struct w3dc_pack_texture *t, unsigned char *data, size_t size,
                        struct w3dc_pack_log *log)
{
    int w, h, comp;
    unsigned char *pixels;
    if (size > INT32_MAX) {
        w3dc_pack_error(log, "texture %s: larger than 2 GiB", t->source);
        free(data);
        return -1;
    }
    if (!stbi_info_from_memory(data, (int)size, &w, &h, &comp) || w <= 0 || h <= 0) {
        w3dc_pack_error(log, "texture %s: not an image stb_image can read (%s)", t->source,
                        stbi_failure_reason() ? stbi_failure_reason() : "unknown format");
        free(data);
        return -1;
    }
    if (w > MAX_TEXTURE_SIDE || h > MAX_TEXTURE_SIDE) {
        w3dc_pack_error(log, "texture %s: %dx%d, larger than %d on a side", t->source, w, h,
                        MAX_TEXTURE_SIDE);
        free(data);
        return -1;
    }
    pixels = stbi_load_from_memory(data, (int)size, &w, &h, &comp, 0);
    if (!pixels) {
        w3dc_pack_error(log, "texture %s: cannot decode it (%s)", t->source, stbi_failure_reason());
        free(data);
        return -1;
    }
    t->width = w;
    t->height = h;
    if (sniff(data, size) != KIND_OTHER) {
        t->data = data;
        t->size = size;
        stbi_image_free(pixels);
        return 0;
    }
    free(data);
    int rc = png_encode(pixels, w, h, comp, t);
    stbi_image_free(pixels);
    if (rc < 0)
        w3dc_pack_error(log, "texture %s: out of memory converting it to PNG", t->source);
    return rc;
}

/* A file name safe in a URL and a folder: the reference's base name with
 * anything but [A-Za-z0-9._-] replaced, the extension of what is written. */
static char *package_name(const struct w3dc_pack_scene *sc, const char *base, const char *ext)
{
    char stem[128];
    size_t n = 0;
    const char *dot = strrchr(base, '.');
    size_t len = dot && dot != base ? (size_t)(dot - base) : strlen(base);
    for (size_t i = 0; i < len && n + 1 < sizeof stem; i++) {
        unsigned char c = (unsigned char)base[i];
        stem[n++] = isalnum(c) || c == '-' || c == '_' ? (char)c : '_';
    }
    stem[n] = 0;
    if (n == 0)
        snprintf(stem, sizeof stem, "texture");
    char *name = malloc(sizeof stem + 32);
    if (!name)
        return NULL;
    for (unsigned k = 0;; k++) {
        if (k == 0)
            snprintf(name, sizeof stem + 32, "%s%s", stem, ext);
        else
            snprintf(name, sizeof stem + 32, "%s_%u%s", stem, k, ext);
        uint32_t i = 0;
        while (i < sc->ntextures && strcmp(sc->textures[i].name, name) != 0)
            i++;
        if (i == sc->ntextures)
            return name;
    }
}

static int is_file(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

/* The texture file: the path as given (exporters write Windows separators,
 * absolute paths of the artist's machine, or the wrong case), else its base
 * name in the model's folder, compared without case. */
static char *resolve(const char *dir, const char *ref)
{
    size_t n = strlen(ref);
    char *rel = w3dc_pack_strdup(ref), *path = NULL;
    if (!rel)
        return NULL;
    for (size_t i = 0; i < n; i++)
        if (rel[i] == '\\')
            rel[i] = '/';
    const char *r = strncmp(rel, "file://", 7) == 0 ? rel + 7 : rel;
    const char *base = strrchr(r, '/') ? strrchr(r, '/') + 1 : r;
    size_t cap = strlen(dir) + n + 2;
    path = malloc(cap);
    if (!path)
        goto out;
    if (r[0] == '/' && is_file(r)) {
        snprintf(path, cap, "%s", r);
        goto out;
    }
    snprintf(path, cap, "%s/%s", dir, r);
    if (is_file(path))
        goto out;
    snprintf(path, cap, "%s/%s", dir, base);
    if (is_file(path))
        goto out;
    DIR *d = opendir(dir);
    struct dirent *e = NULL;
    while (d && (e = readdir(d)) != NULL)
        if (strcasecmp(e->d_name, base) == 0) {
            snprintf(path, cap, "%s/%s", dir, e->d_name);
            if (is_file(path))
                break;
        }
    if (d)
        closedir(d);
    if (!e) {
        free(path);
        path = NULL;
    }
out:
    free(rel);
    return path;
}

int w3dc_pack_texture_add(struct w3dc_pack_scene *sc, const char *model_dir, const char *ref,
                          const struct w3dc_pack_embedded *emb, struct w3dc_pack_log *log)
{
    char key[64];
    char *source = NULL;
    unsigned char *data = NULL;
    size_t size = 0;
    const char *base;
    if (emb) {
        snprintf(key, sizeof key, "embedded %p", (const void *)emb->data);
        source = w3dc_pack_strdup(key);
    } else {
        source = resolve(model_dir, ref);
        if (!source) {
            w3dc_pack_error(log, "texture '%s': not found (looked in %s)", ref, model_dir);
            return -1;
        }
    }
    if (!source) {
        w3dc_pack_error(log, "out of memory");
        return -1;
    }
    for (uint32_t i = 0; i < sc->ntextures; i++)
        if (strcmp(sc->textures[i].source, source) == 0) {
            free(source);
            return (int)i;
        }
    struct w3dc_pack_texture *grown = realloc(sc->textures, (sc->ntextures + 1) * sizeof *grown);
    if (!grown) {
        free(source);
        w3dc_pack_error(log, "out of memory");
        return -1;
    }
    sc->textures = grown;
    struct w3dc_pack_texture *t = &sc->textures[sc->ntextures];
    memset(t, 0, sizeof *t);
    t->source = source;
    if (emb && emb->size == 0) {
        /* Raw texels (aiTexel: b, g, r, a) -> RGBA PNG. */
        size_t npix = (size_t)emb->width * (size_t)emb->height;
        if (emb->width > MAX_TEXTURE_SIDE || emb->height > MAX_TEXTURE_SIDE) {
            w3dc_pack_error(log, "embedded texture '%s': %dx%d is too large", ref, emb->width,
                            emb->height);
            goto fail;
        }
        unsigned char *rgba = w3dc_pack_calloc(npix, 4);
        if (!rgba)
            goto no_memory;
        for (size_t i = 0; i < npix; i++) {
            rgba[4 * i] = emb->data[4 * i + 2];
            rgba[4 * i + 1] = emb->data[4 * i + 1];
            rgba[4 * i + 2] = emb->data[4 * i];
            rgba[4 * i + 3] = emb->data[4 * i + 3];
        }
        t->width = emb->width;
        t->height = emb->height;
        int rc = png_encode(rgba, emb->width, emb->height, 4, t);
        free(rgba);
        if (rc < 0)
            goto no_memory;
    } else {
        if (emb) {
            data = malloc(emb->size ? emb->size : 1);
            if (!data)
                goto no_memory;
            memcpy(data, emb->data, emb->size);
            size = emb->size;
        } else if (w3dc_cli_read_file(source, &data, &size) < 0) {
            log->errors++;  /* the message is w3dc_cli_read_file's */
            goto fail;
        }
        if (texture_fill(t, data, size, log) < 0)
            goto fail;
    }
    base = emb ? (emb->hint && emb->hint[0] && strchr(emb->hint, '.') ? emb->hint : "texture")
               : source;
    if (strrchr(base, '/'))
        base = strrchr(base, '/') + 1;
    t->name = package_name(sc, base, kind_ext[sniff(t->data, t->size)]);
    if (!t->name)
        goto no_memory;
    return (int)sc->ntextures++;
no_memory:
    w3dc_pack_error(log, "out of memory");
fail:
    free(t->data);
    free(t->source);
    memset(t, 0, sizeof *t);
    return -1;
}
