/* The GL context behind the renderer: the only interface render.c has to
 * the windowing layer, so that OSMesa (context_osmesa.c) can be replaced by
 * EGL surfaceless with one file.  Internal to render/. */
#ifndef W3DC_RENDER_CONTEXT_H
#define W3DC_RENDER_CONTEXT_H

#include <stddef.h>
#include <stdint.h>

struct w3dc__gl;

/* Creates a context able to run GLSL 1.20 (GL 2.1 compatibility or later).
 * Returns NULL with a message in msg on failure. */
struct w3dc__gl *w3dc__gl_create(char *msg, size_t msg_size);

/* Makes the context current on the calling thread with an RGBA8 colour and
 * a 24-bit depth framebuffer of width x height (kept while the size stays).
 * Returns 0, or -1 with a message. */
int w3dc__gl_bind(struct w3dc__gl *gl, uint32_t width, uint32_t height,
                  char *msg, size_t msg_size);

/* Releases the context from the calling thread (after a render, so that
 * another thread may bind it later). */
void w3dc__gl_unbind(struct w3dc__gl *gl);

/* The largest framebuffer side the context supports. */
uint32_t w3dc__gl_max_side(const struct w3dc__gl *gl);

void w3dc__gl_destroy(struct w3dc__gl *gl);

#endif
