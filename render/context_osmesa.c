/* The renderer's GL context on Mesa's OSMesa (software rasteriser, llvmpipe):
 * a compatibility-profile context. */
#include "context.h"

#include <GL/osmesa.h>
#include <stdio.h>
#include <stdlib.h>

/* OSMesa needs a colour buffer to make a context current.  One fixed size
 * for every bind: Mesa 22 keeps an internal record per framebuffer size for
 * the life of the process, so binding buffers of the requested poster sizes
 * would let clients grow the server's memory; the renderer draws into its
 * own framebuffer objects instead. */
#define BIND_SIDE 16

struct w3dc__gl {
    OSMesaContext osmesa;
    uint8_t buffer[BIND_SIDE * BIND_SIDE * 4];
};

struct w3dc__gl *w3dc__gl_create(char *msg, size_t msg_size)
{
    /* A compatibility profile: the shaders are GLSL 1.20 and the arrays are
     * client-side, which core profiles dropped. */
    static const int attribs[] = {
        OSMESA_FORMAT, OSMESA_RGBA,
        OSMESA_DEPTH_BITS, 0,
        OSMESA_STENCIL_BITS, 0,
        OSMESA_ACCUM_BITS, 0,
        OSMESA_PROFILE, OSMESA_COMPAT_PROFILE,
        OSMESA_CONTEXT_MAJOR_VERSION, 2,
        OSMESA_CONTEXT_MINOR_VERSION, 1,
        0,
    };
    struct w3dc__gl *gl = calloc(1, sizeof *gl);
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
    return gl;
}

int w3dc__gl_bind(struct w3dc__gl *gl, char *msg, size_t msg_size)
{
    if (!OSMesaMakeCurrent(gl->osmesa, gl->buffer, GL_UNSIGNED_BYTE, BIND_SIDE, BIND_SIDE)) {
        snprintf(msg, msg_size, "OSMesaMakeCurrent failed");
        return -1;
    }
    return 0;
}

void w3dc__gl_unbind(struct w3dc__gl *gl)
{
    (void)gl;
    OSMesaMakeCurrent(NULL, NULL, GL_UNSIGNED_BYTE, 0, 0);
}

void w3dc__gl_destroy(struct w3dc__gl *gl)
{
    if (!gl)
        return;
    OSMesaDestroyContext(gl->osmesa);
    free(gl);
}
