/* Image codecs of the renderer (stb_image, stb_image_write).  Internal to
 * render/. */
#ifndef W3DC_RENDER_IMAGE_H
#define W3DC_RENDER_IMAGE_H

#include <stddef.h>
#include <stdint.h>

/* Encodes width x height pixels of `channels` (3 or 4) bytes, rows top to
 * bottom, as a malloc'd PNG.  Returns 0 or -1. */
int w3dc__png_encode(const uint8_t *pixels, uint32_t width, uint32_t height, int channels,
                     uint8_t **png, size_t *size);

/* Decodes a PNG/JPEG/... in memory to malloc'd pixels of `channels` bytes
 * (rows top to bottom).  The header is read first, and an image with a side
 * over max_side is refused before its pixels are decoded.  Returns 0, or -1
 * with a message. */
int w3dc__image_decode(const void *data, size_t size, int channels, uint32_t max_side,
                       uint8_t **pixels, uint32_t *width, uint32_t *height, char *msg,
                       size_t msg_size);

#endif
