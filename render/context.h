/* The GL context behind the renderer: the only interface render.c has to
 * the windowing layer, so that OSMesa (context_osmesa.c) can be replaced by
 * EGL surfaceless with one file.  The renderer draws into framebuffer
 * objects of its own, so a context needs no window-system framebuffer of
 * any particular size.  Internal to render/. */
#ifndef W3DC_RENDER_CONTEXT_H
#define W3DC_RENDER_CONTEXT_H

#include <stddef.h>

struct w3dc__gl;

/* Creates a context able to run GLSL 1.20 and framebuffer objects (GL 2.1
 * compatibility or later with ARB_framebuffer_object).  Returns NULL with a
 * message in msg on failure. */
struct w3dc__gl *w3dc__gl_create(char *msg, size_t msg_size);

/* Makes the context current on the calling thread.  Returns 0, or -1 with a
 * message. */
int w3dc__gl_bind(struct w3dc__gl *gl, char *msg, size_t msg_size);

/* Releases the context from the calling thread, so that another thread may
 * bind it later. */
void w3dc__gl_unbind(struct w3dc__gl *gl);

void w3dc__gl_destroy(struct w3dc__gl *gl);

#endif
