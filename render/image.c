/* The one home of stb_image and stb_image_write in the project. */
#include "image.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#include "render.h"
#include "scene.h"

/* stb_image_write's own deflate is several times slower than zlib's for a
 * larger file; posters are compressed with zlib at its default level (the
 * encoder's `quality` is not used). */
static unsigned char *zlib_compress(unsigned char *data, int size, int *out_size, int quality)
{
    uLongf bound = compressBound((uLong)size);
    unsigned char *out = malloc(bound);
    (void)quality;
    if (!out || compress2(out, &bound, data, (uLong)size, Z_DEFAULT_COMPRESSION) != Z_OK ||
        bound > INT32_MAX) {
        free(out);
        return NULL;
    }
    *out_size = (int)bound;
    return out;
}

/* Only the formats a browser shows and textures use; no stdio (images
 * arrive as bytes), no globals we would change (thread safety: neither
 * stbi_set_flip_vertically_on_load nor the PNG compression level is
 * touched). */
#define STBI_ONLY_PNG
#define STBI_ONLY_JPEG
#define STBI_ONLY_BMP
#define STBI_ONLY_GIF
#define STBI_NO_STDIO
#define STB_IMAGE_IMPLEMENTATION
#define STB_IMAGE_STATIC  /* stb's symbols stay in this file */
#define STBI_WRITE_NO_STDIO
#define STBIW_ZLIB_COMPRESS zlib_compress
#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STB_IMAGE_WRITE_STATIC
/* Static, stb declares functions it never defines here (warned about at
 * the end of the file): off for the whole file. */
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wsign-compare"
#include "stb_image.h"
#include "stb_image_write.h"
#pragma GCC diagnostic pop

struct sink {
    uint8_t *data;
    size_t size, cap;
    int failed;
};

static void sink_write(void *user, void *data, int size)
{
    struct sink *s = user;
    size_t n = (size_t)size;
    if (s->failed)
        return;
    if (s->size + n > s->cap) {
        size_t cap = s->cap ? s->cap : 4096;
        uint8_t *p;
        while (cap < s->size + n)
            cap *= 2;
        p = realloc(s->data, cap);
        if (!p) {
            s->failed = 1;
            return;
        }
        s->data = p;
        s->cap = cap;
    }
    memcpy(s->data + s->size, data, n);
    s->size += n;
}

int w3dc__png_encode(const uint8_t *pixels, uint32_t width, uint32_t height, int channels,
                     uint8_t **png, size_t *size)
{
    struct sink s = {NULL, 0, 0, 0};
    if (!stbi_write_png_to_func(sink_write, &s, (int)width, (int)height, channels, pixels,
                                (int)(width * (uint32_t)channels)) ||
        s.failed) {
        free(s.data);
        return -1;
    }
    *png = s.data;
    *size = s.size;
    return 0;
}

int w3dc__image_decode(const void *data, size_t size, int channels, uint32_t max_side,
                       uint8_t **pixels, uint32_t *width, uint32_t *height, char *msg,
                       size_t msg_size)
{
    int w, h, n;
    if (size > (size_t)INT32_MAX ||
        !stbi_info_from_memory(data, (int)size, &w, &h, &n)) {
        snprintf(msg, msg_size, "not a PNG, JPEG, BMP or GIF image");
        return -1;
    }
    if (w <= 0 || h <= 0 || (uint32_t)w > max_side || (uint32_t)h > max_side) {
        snprintf(msg, msg_size, "%dx%d image exceeds %u pixels a side", w, h, (unsigned)max_side);
        return -1;
    }
    *pixels = stbi_load_from_memory(data, (int)size, &w, &h, &n, channels);
    if (!*pixels) {
        snprintf(msg, msg_size, "image does not decode: %s", stbi_failure_reason());
        return -1;
    }
    *width = (uint32_t)w;
    *height = (uint32_t)h;
    return 0;
}

int w3dc_render_compare_png(const void *a, size_t a_size, const void *b, size_t b_size,
                            unsigned tolerance, struct w3dc_render_diff *diff,
                            uint8_t **diff_png, size_t *diff_size,
                            struct w3dc_render_error *err)
{
    uint8_t *pa = NULL, *pb = NULL, *pd = NULL;
    uint32_t wa, ha, wb, hb;
    uint64_t sum = 0;
    size_t n;
    char msg[160];
    int rc = 0;
    memset(diff, 0, sizeof *diff);
    if (diff_png) {
        *diff_png = NULL;
        *diff_size = 0;
    }
    if (w3dc__image_decode(a, a_size, 3, W3DC_RENDER_MAX_SIZE * 4, &pa, &wa, &ha, msg,
                           sizeof msg) != 0 ||
        w3dc__image_decode(b, b_size, 3, W3DC_RENDER_MAX_SIZE * 4, &pb, &wb, &hb, msg,
                           sizeof msg) != 0) {
        rc = w3dc__render_fail(err, W3DC_RENDER_BAD_IMAGE, "%s", msg);
        goto done;
    }
    diff->width = wa;
    diff->height = ha;
    if (wa != wb || ha != hb) {
        rc = w3dc__render_fail(err, W3DC_RENDER_BAD_SIZE, "sizes differ: %ux%u and %ux%u",
                               (unsigned)wa, (unsigned)ha, (unsigned)wb, (unsigned)hb);
        goto done;
    }
    n = (size_t)wa * ha;
    if (diff_png && !(pd = malloc(n * 3))) {
        rc = w3dc__render_fail(err, W3DC_RENDER_NO_MEMORY, "out of memory");
        goto done;
    }
    for (size_t i = 0; i < n; i++) {
        unsigned worst = 0;
        for (int c = 0; c < 3; c++) {
            int d = pa[3 * i + c] - pb[3 * i + c];
            unsigned ad = (unsigned)(d < 0 ? -d : d);
            sum += ad;
            worst = ad > worst ? ad : worst;
        }
        diff->max_delta = worst > diff->max_delta ? worst : diff->max_delta;
        diff->pixels_over += worst > tolerance;
        if (pd) {
            /* Over the tolerance: red; under it: grey, amplified 4x. */
            unsigned g = worst * 4 > 255 ? 255 : worst * 4;
            pd[3 * i + 0] = (uint8_t)(worst > tolerance ? 255 : g);
            pd[3 * i + 1] = (uint8_t)(worst > tolerance ? 0 : g);
            pd[3 * i + 2] = (uint8_t)(worst > tolerance ? 0 : g);
        }
    }
    diff->mean_delta = n ? (double)sum / (double)(n * 3) : 0;
    if (pd && w3dc__png_encode(pd, wa, ha, 3, diff_png, diff_size) != 0)
        rc = w3dc__render_fail(err, W3DC_RENDER_ENCODE_FAILED, "PNG encoding failed");
done:
    stbi_image_free(pa);
    stbi_image_free(pb);
    free(pd);
    return rc;
}
