/* The renderer's GL context on Mesa's OSMesa (software rasteriser, llvmpipe):
 * a compatibility-profile context drawing into memory we own. */
#include "context.h"

#include <GL/osmesa.h>
#include <stdio.h>
#include <stdlib.h>

struct w3dc__gl {
    OSMesaContext osmesa;
    uint8_t *buffer;  /* RGBA8, width * height * 4 */
    uint32_t width, height;
    uint32_t max_side;
};

struct w3dc__gl *w3dc__gl_create(char *msg, size_t msg_size)
{
    /* A compatibility profile: the background and the GLSL 1.20 shaders
     * use client-side arrays, which core profiles dropped. */
    static const int attribs[] = {
        OSMESA_FORMAT, OSMESA_RGBA,
        OSMESA_DEPTH_BITS, 24,
        OSMESA_STENCIL_BITS, 0,
        OSMESA_ACCUM_BITS, 0,
        OSMESA_PROFILE, OSMESA_COMPAT_PROFILE,
        OSMESA_CONTEXT_MAJOR_VERSION, 2,
        OSMESA_CONTEXT_MINOR_VERSION, 1,
        0,
    };
    struct w3dc__gl *gl = calloc(1, sizeof *gl);
    int max_w = 0, max_h = 0;
    if (!gl) {
        snprintf(msg, msg_size, "out of memory");
        return NULL;
    }
    gl->osmesa = OSMesaCreateContextAttribs(attribs, NULL);
    if (!gl->osmesa) {
        snprintf(msg, msg_size, "OSMesaCreateContextAttribs failed (GL 2.1 compatibility)");
        free(gl);
        return NULL;
    }
    OSMesaGetIntegerv(OSMESA_MAX_WIDTH, &max_w);
    OSMesaGetIntegerv(OSMESA_MAX_HEIGHT, &max_h);
    /* Mesa 22 answers 16384 (llvmpipe's largest texture), context or not. */
    gl->max_side = (uint32_t)(max_w < max_h ? max_w : max_h);
    return gl;
}

int w3dc__gl_bind(struct w3dc__gl *gl, uint32_t width, uint32_t height,
                  char *msg, size_t msg_size)
{
    if (width != gl->width || height != gl->height) {
        /* width, height <= max_side (16384 at most): no overflow in size_t. */
        uint8_t *buffer = malloc((size_t)width * height * 4);
        if (!buffer) {
            snprintf(msg, msg_size, "out of memory for a %ux%u framebuffer",
                     (unsigned)width, (unsigned)height);
            return -1;
        }
        free(gl->buffer);
        gl->buffer = buffer;
        gl->width = width;
        gl->height = height;
    }
    if (!OSMesaMakeCurrent(gl->osmesa, gl->buffer, GL_UNSIGNED_BYTE, (GLsizei)width,
                           (GLsizei)height)) {
        snprintf(msg, msg_size, "OSMesaMakeCurrent failed for %ux%u", (unsigned)width,
                 (unsigned)height);
        return -1;
    }
    return 0;
}

void w3dc__gl_unbind(struct w3dc__gl *gl)
{
    (void)gl;
    OSMesaMakeCurrent(NULL, NULL, GL_UNSIGNED_BYTE, 0, 0);
}

uint32_t w3dc__gl_max_side(const struct w3dc__gl *gl)
{
    return gl->max_side;
}

void w3dc__gl_destroy(struct w3dc__gl *gl)
{
    if (!gl)
        return;
    OSMesaDestroyContext(gl->osmesa);
    free(gl->buffer);
    free(gl);
}
