/* The loaded scene as the renderer reads it.  Internal to render/: scene.c
 * builds it (the only code that parses packages and decodes streams),
 * render.c draws it and never writes to it. */
#ifndef W3DC_RENDER_SCENE_H
#define W3DC_RENDER_SCENE_H

#include <stdint.h>

#include "render.h"
#include "vbuf.h"
#include "xform.h"

/* A VRML Material (ISO/IEC 14772-1 §6.27) with its texture. */
struct w3dc__material {
    float diffuse[3], emissive[3], specular[3];
    float ambient, shininess, transparency;
    int texture;  /* index into scene->textures, or -1 */
};

struct w3dc__texture {
    uint32_t width, height;
    uint8_t *rgba;  /* width * height * 4, first row = top of the image */
};

struct w3dc__skin;  /* skeleton + first clip, scene.c */

/* One shape: its decoded mesh as the W3DV container the server sends
 * (vbuf.h: Table 1 read, triangles grouped by sub-mesh), drawn from views
 * into that container. */
struct w3dc__shape {
    unsigned char *vbuf;         /* the W3DV bytes the views point into */
    struct w3dc_vbuf_mesh mesh;  /* mesh.normals is never NULL: computed
                                    into `normals` when the stream has none */
    float *normals;              /* owned, or NULL */
    struct w3dc__material *materials;  /* nmaterials; every sub-mesh's
                                          material index is < nmaterials */
    uint32_t nmaterials;
    w3dc_mat4 transform;         /* shape placement, column-major */
    struct w3dc__skin *skin;     /* NULL when static */
};

/* Caps of the loader, so that the renderer may keep per-texture state on
 * the stack. */
#define W3DC__MAX_TEXTURES 64

struct w3dc_render_scene {
    /* Unique in the process (never reused, unlike the address), so that a
     * context can keep the textures of the scene it drew last. */
    uint64_t serial;
    uint32_t nshapes, ntextures;
    struct w3dc__shape *shapes;
    struct w3dc__texture *textures;
};

/* Bytes of scratch memory w3dc__skin_apply needs for a skinned shape. */
size_t w3dc__skin_scratch(const struct w3dc__skin *skin);

/* The skinned shape's positions and normals at `time` seconds of its first
 * clip (looped) into pos and nrm (3 floats a vertex each): pose.h's
 * sampling, matrices and linear blend skinning. */
void w3dc__skin_apply(const struct w3dc__shape *shape, double time, void *scratch, float *pos,
                      float *nrm);

/* Fills err (may be NULL) with result and a formatted message; returns
 * result.  Shared by the files of render/. */
int w3dc__render_fail(struct w3dc_render_error *err, int result, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

#endif
