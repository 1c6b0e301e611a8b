/* Internals of the BBA codec shared by its files, bba.c and bba_anim.c
 * (not a public API): the component tables and classes of BBA.md §5.3. */
#ifndef W3DC_BBA_INTERNAL_H
#define W3DC_BBA_INTERNAL_H

#include <stdint.h>

#include "bba.h"

#define W3DC__BBA_PI 3.14159265358979323846

/* Canonical order tx ty tz r1 r2 r3 sx sy sz sox soy soz soa cx cy cz and
 * classes T,T,T,R,R,R,S,S,S,SOA,SOA,SOA,SOR,C,C,C (BBA.md §5.3). */
static const uint8_t w3dc__bba_component_class[W3DC_BBA_NUM_COMPONENTS] = {
    0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3, 4, 5, 5, 5};
static const uint8_t w3dc__bba_component_axis[W3DC_BBA_NUM_COMPONENTS] = {
    0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 0, 1, 2};

/* First-level mask groups T, R, S, SO, C: [first, end) components (§5.3). */
static const uint8_t w3dc__bba_group_first[6] = {0, 3, 6, 9, 13, 16};

/* Mask bits of the components of each class (the table above, inverted). */
static const uint16_t w3dc__bba_class_mask[W3DC_BBA_NUM_CLASSES] = {
    0x0007, 0x0038, 0x01C0, 0x0E00, 0x1000, 0xE000};

/* Rotation angles: values wrap at 2 pi. */
static inline int w3dc__bba_periodic(unsigned c)
{
    return c == W3DC_BBA_CLASS_R || c == W3DC_BBA_CLASS_SOR;
}

/* Linear classes with a per-axis range in the header (§5.2). */
static inline int w3dc__bba_has_range(unsigned c)
{
    return c == W3DC_BBA_CLASS_T || c == W3DC_BBA_CLASS_S || c == W3DC_BBA_CLASS_C;
}

static inline unsigned w3dc__bba_popcount16(uint16_t m)
{
    unsigned n = 0;
    for (; m; m &= (uint16_t)(m - 1))
        n++;
    return n;
}

#endif
