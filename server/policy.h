/* The capability choice (DESIGN.md §5): for a client profile and an
 * object, which representation the manifest sends.  Pure functions.
 *
 * The profile comes from the manifest's query (docs/HTTP.md):
 * decoders=sc3dmc,anm,bba  webgl=2|1|0  cores=N  memory=GB  save_data=1.
 *
 * Policy `auto` (the default) serves each client what costs it least:
 *   - no WebGL → the poster;
 *   - a decoder the object needs is missing (or the client sent no
 *     profile at all, so nothing is known) → decoded buffers;
 *   - a weak client (cores ≤ weak_cores or memory ≤ weak_memory_gb) with a
 *     large mesh (≥ large_triangles) → decoded buffers: decoding would
 *     stall its main thread longer than the extra bytes take;
 *   - otherwise the compressed streams, decoded by the client.  Save-Data
 *     keeps a weak client on the compressed streams: the user asked for
 *     fewer bytes, and the streams are several times smaller.
 * `client` and `server` force the streams / the decoded buffers (the
 * poster still goes to clients without WebGL). */
#ifndef W3DC_POLICY_H
#define W3DC_POLICY_H

#include <stddef.h>
#include <stdint.h>

#include "config.h"
#include "http.h"

enum {
    W3DC_DECODER_SC3DMC = 1 << 0,
    W3DC_DECODER_ANM = 1 << 1,
    W3DC_DECODER_BBA = 1 << 2,
};

struct w3dc_profile {
    int given;          /* any profile parameter present */
    unsigned decoders;  /* W3DC_DECODER_* bits */
    int webgl;          /* 0, 1, 2; -1 unknown */
    unsigned cores;     /* 0 unknown */
    double memory_gb;   /* 0 unknown */
    int save_data;
};

enum w3dc_decision { W3DC_DECIDE_CLIENT, W3DC_DECIDE_SERVER, W3DC_DECIDE_POSTER };

/* "client", "server" or "poster". */
const char *w3dc_decision_name(enum w3dc_decision d);
/* Reads the profile from the query.  Returns 0, or -1 with the offending
 * parameter and what it expects in err (the manifest answers 400). */
int w3dc_profile_parse(const struct w3dc_request *req, struct w3dc_profile *p,
                       char *err, size_t errsize);
/* The choice for an object that needs the decoders `needs` and has
 * `triangles` triangles; reason gets one sentence for the manifest. */
enum w3dc_decision w3dc_policy_choose(const struct w3dc_config *cfg,
                                      const struct w3dc_profile *p, unsigned needs,
                                      uint32_t triangles, char *reason, size_t size);

#endif
