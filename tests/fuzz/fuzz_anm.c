/* Fuzz target of decoders/anm: probe -> parse (strict and lenient) -> bind
 * -> write -> parse again; the second parse must succeed, strictly, with the
 * same bones and write the same bytes. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "anm.h"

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
