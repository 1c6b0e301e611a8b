/* Fuzz target of decoders/anm: probe -> parse (strict and lenient) -> bind
 * -> hierarchy -> write -> parse again; the order must put parents first,
 * and the second parse must succeed, strictly, with the same bones and
 * write the same bytes. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "anm.h"

/* The hierarchy order lists every bone once, each after its parent. */
static int parents_first(const struct w3dc_anm *anm)
{
    int32_t parent[W3DC_ANM_MAX_BONES];
    uint32_t order[W3DC_ANM_MAX_BONES];
    size_t position[W3DC_ANM_MAX_BONES];
    if (w3dc_anm_hierarchy(anm, parent, order, NULL))
        return 0;
    for (size_t i = 0; i < anm->bone_count; i++)
        position[i] = W3DC_ANM_MAX_BONES;
    for (size_t k = 0; k < anm->bone_count; k++) {
        if (order[k] >= anm->bone_count || position[order[k]] != W3DC_ANM_MAX_BONES)
            return 0;
        position[order[k]] = k;
    }
    for (size_t i = 0; i < anm->bone_count; i++)
        if (parent[i] >= 0 && position[parent[i]] >= position[i])
            return 0;
    return 1;
}

static void round_trip(const uint8_t *data, size_t size, int lenient)
{
    struct w3dc_anm_options opt = {0, lenient};
    struct w3dc_anm anm, again;
    struct w3dc_anm_bone *bones = NULL, *bones2 = NULL;
    w3dc_mat4 *mats = NULL;
    unsigned char *out = NULL, *out2 = NULL;
    size_t count, n, n2;
    if (w3dc_anm_probe(data, size, &opt, &count, NULL))
        return;
    bones = malloc(count * sizeof *bones);
    bones2 = malloc(count * sizeof *bones2);
    mats = malloc(3 * count * sizeof *mats);
    if (!bones || !bones2 || !mats)
        goto done;
    if (w3dc_anm_parse(data, size, &opt, bones, count, &anm, NULL))
        goto done;
    /* A singular bind pose is a legal outcome; anything else is checked. */
    (void)w3dc_anm_bind(&anm, mats, mats + count, mats + 2 * count, NULL);
    if (!parents_first(&anm))
        abort();
    n = w3dc_anm_write_size(&anm);
    out = malloc(n);
    out2 = malloc(n);
    if (!out || !out2)
        goto done;
    if (w3dc_anm_write(&anm, out, n, &n, NULL) ||
        w3dc_anm_parse(out, n, NULL, bones2, count, &again, NULL) ||
        again.bone_count != anm.bone_count || again.skeleton_count != anm.skeleton_count ||
        again.local_coordinates != anm.local_coordinates ||
        memcmp(bones, bones2, count * sizeof *bones) != 0 ||
        w3dc_anm_write(&again, out2, n, &n2, NULL) || n2 != n || memcmp(out, out2, n) != 0)
        abort();
done:
    free(out2);
    free(out);
    free(mats);
    free(bones2);
    free(bones);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    round_trip(data, size, 0);
    round_trip(data, size, 1);
    return 0;
}
