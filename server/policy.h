/* The capability choice (DESIGN.md §5): for a client profile and an
 * object, which representation the manifest sends.  Pure functions.
 *
 * The profile comes from the manifest's query (docs/HTTP.md):
 * decoders=sc3dmc,anm,bba  engine=wasm|js  webgl=2|1|0  cores=N
 * memory=GB  save_data=1  downlink=Mbit/s.
 *
 * Policy `auto` (the default) serves each client what gets its first
 * frame soonest:
 *   - no WebGL → the poster;
 *   - a decoder the object needs is missing (or the client sent no
 *     profile at all, so nothing is known) → decoded buffers;
 *   - Save-Data → the compressed streams: the user asked for fewer bytes;
 *   - otherwise the estimated time to decode on the client (triangles at
 *     the engine's rate, slower on a weak device) is weighed against the
 *     time the extra bytes of decoded buffers take at the client's
 *     downlink (or the configured one when the browser does not say):
 *     decoded buffers only when decoding would take longer.
 * `client` and `server` force the streams / the decoded buffers (the
 * poster still goes to clients without WebGL).  docs/SERVER.md gives the
 * rule with its defaults. */
#ifndef W3DC_POLICY_H
#define W3DC_POLICY_H

#include <stddef.h>
#include <stdint.h>

#include "catalog.h"
#include "config.h"
#include "http.h"

enum {
    W3DC_DECODER_SC3DMC = 1 << 0,
    W3DC_DECODER_ANM = 1 << 1,
    W3DC_DECODER_BBA = 1 << 2,
};

enum w3dc_engine { W3DC_ENGINE_UNKNOWN, W3DC_ENGINE_WASM, W3DC_ENGINE_JS };

struct w3dc_profile {
    int given;            /* any profile parameter present */
    unsigned decoders;    /* W3DC_DECODER_* bits */
    enum w3dc_engine engine;
    int webgl;            /* 0, 1, 2; -1 unknown */
    unsigned cores;       /* 0 unknown */
    double memory_gb;     /* 0 unknown */
    double downlink_mbps; /* 0 unknown */
    int save_data;
};

/* What the policy weighs of an object. */
struct w3dc_policy_object {
    unsigned needs;                   /* W3DC_DECODER_* its streams need */
    uint32_t vertices, triangles;
    uint64_t mesh_bytes;              /* its meshes as stored */
};

enum w3dc_decision { W3DC_DECIDE_CLIENT, W3DC_DECIDE_SERVER, W3DC_DECIDE_POSTER };

/* "client", "server" or "poster". */
const char *w3dc_decision_name(enum w3dc_decision d);
/* Reads the profile from the query.  Returns 0, or -1 with the offending
 * parameter and what it expects in err (the manifest answers 400). */
int w3dc_profile_parse(const struct w3dc_request *req, struct w3dc_profile *p,
                       char *err, size_t errsize);
/* The policy's view of a catalog object. */
struct w3dc_policy_object w3dc_policy_object(const struct w3dc_object *o);
/* The choice for object o; reason gets one sentence for the manifest. */
enum w3dc_decision w3dc_policy_choose(const struct w3dc_config *cfg, const struct w3dc_profile *p,
                                      const struct w3dc_policy_object *o, char *reason,
                                      size_t size);

#endif
