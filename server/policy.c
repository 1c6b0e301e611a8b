#include "policy.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *w3dc_decision_name(enum w3dc_decision d)
{
    return d == W3DC_DECIDE_CLIENT ? "client" : d == W3DC_DECIDE_SERVER ? "server" : "poster";
}

/* Unknown names are ignored: a newer viewer may know more decoders. */
static void parse_decoders(const char *list, unsigned *out)
{
    static const struct { const char *name; unsigned bit; } known[] = {
        {"sc3dmc", W3DC_DECODER_SC3DMC}, {"anm", W3DC_DECODER_ANM}, {"bba", W3DC_DECODER_BBA}};
    *out = 0;
    for (const char *p = list; *p;) {
        size_t n = strcspn(p, ",");
        for (size_t i = 0; i < sizeof known / sizeof *known; i++)
            if (strlen(known[i].name) == n && strncmp(p, known[i].name, n) == 0)
                *out |= known[i].bit;
        p += n;
        if (*p == ',')
            p++;
    }
}

static int parse_number(const char *s, double lo, double hi, double *out)
{
    char *end;
    double v = strtod(s, &end);
    if (end == s || *end || !(v >= lo && v <= hi))
        return -1;
    *out = v;
    return 0;
}

int w3dc_profile_parse(const struct w3dc_request *req, struct w3dc_profile *p,
                       char *err, size_t errsize)
{
    memset(p, 0, sizeof *p);
    p->webgl = -1;
    const char *v;
    double d;
    if ((v = w3dc_request_arg(req, "decoders"))) {
        p->given = 1;
        parse_decoders(v, &p->decoders);
    }
    if ((v = w3dc_request_arg(req, "webgl"))) {
        p->given = 1;
        if (strcmp(v, "0") && strcmp(v, "1") && strcmp(v, "2")) {
            snprintf(err, errsize, "webgl: expected 0, 1 or 2");
            return -1;
        }
        p->webgl = v[0] - '0';
    }
    if ((v = w3dc_request_arg(req, "cores"))) {
        p->given = 1;
        /* Digits only: strtod would take "1e3", "0x10" and " 8". */
        if (!v[0] || strspn(v, "0123456789") != strlen(v) || parse_number(v, 1, 4096, &d)) {
            snprintf(err, errsize, "cores: expected an integer in 1..4096");
            return -1;
        }
        p->cores = (unsigned)d;
    }
    if ((v = w3dc_request_arg(req, "memory"))) {
        p->given = 1;
        if (parse_number(v, 0.125, 65536, &d)) {
            snprintf(err, errsize, "memory: expected gigabytes in 0.125..65536");
            return -1;
        }
        p->memory_gb = d;
    }
    if ((v = w3dc_request_arg(req, "engine"))) {
        p->given = 1;
        if (strcmp(v, "wasm") && strcmp(v, "js")) {
            snprintf(err, errsize, "engine: expected wasm or js");
            return -1;
        }
        p->engine = v[0] == 'w' ? W3DC_ENGINE_WASM : W3DC_ENGINE_JS;
    }
    if ((v = w3dc_request_arg(req, "downlink"))) {
        p->given = 1;
        if (parse_number(v, 0.01, 1e6, &p->downlink_mbps)) {
            snprintf(err, errsize, "downlink: expected Mbit/s in 0.01..1000000");
            return -1;
        }
    }
    if ((v = w3dc_request_arg(req, "save_data"))) {
        p->given = 1;
        if (strcmp(v, "0") && strcmp(v, "1")) {
            snprintf(err, errsize, "save_data: expected 0 or 1");
            return -1;
        }
        p->save_data = v[0] == '1';
    }
    return 0;
}

struct w3dc_policy_object w3dc_policy_object(const struct w3dc_object *o)
{
    struct w3dc_policy_object po = {W3DC_DECODER_SC3DMC, o->vertices, o->triangles, 0};
    for (size_t i = 0; i < o->nshapes; i++) {
        if (o->shapes[i].skeleton >= 0)
            po.needs |= W3DC_DECODER_ANM;
        if (o->shapes[i].nclips)
            po.needs |= W3DC_DECODER_BBA;
    }
    for (size_t i = 1; i < o->nfiles; i++)
        if (o->files[i].kind == W3DC_KIND_MESH)
            po.mesh_bytes += o->files[i].size;
    return po;
}

/* The fewest bytes decoded meshes can take: positions and normals as
 * f32x3 and the indices, u16 when they fit (docs/VBUF.md); texture
 * coordinates, skins and sampled clips only add to what decoded buffers
 * cost more than the streams. */
static double decoded_bytes_at_least(const struct w3dc_policy_object *o)
{
    double index = o->vertices > 65536 ? 4 : 2;
    return 24.0 * o->vertices + 3 * index * o->triangles;
}

/* "12.3 KB", "4.5 MB": sizes in reasons. */
static void format_bytes(char *out, size_t size, double bytes)
{
    if (bytes >= 1e6)
        snprintf(out, size, "%.1f MB", bytes / 1e6);
    else
        snprintf(out, size, "%.1f KB", bytes / 1e3);
}

enum w3dc_decision w3dc_policy_choose(const struct w3dc_config *cfg, const struct w3dc_profile *p,
                                      const struct w3dc_policy_object *o, char *reason,
                                      size_t size)
{
    if (p->webgl == 0) {
        snprintf(reason, size, "client has no WebGL");
        return W3DC_DECIDE_POSTER;
    }
    if (cfg->policy.mode == W3DC_POLICY_SERVER) {
        snprintf(reason, size, "policy: server decodes");
        return W3DC_DECIDE_SERVER;
    }
    if (cfg->policy.mode == W3DC_POLICY_CLIENT) {
        snprintf(reason, size, "policy: client decodes");
        return W3DC_DECIDE_CLIENT;
    }
    if (!p->given) {
        snprintf(reason, size, "no client profile; decoded buffers work everywhere");
        return W3DC_DECIDE_SERVER;
    }
    if ((p->decoders & o->needs) != o->needs) {
        snprintf(reason, size, "client lacks a decoder this object needs");
        return W3DC_DECIDE_SERVER;
    }
    double extra = decoded_bytes_at_least(o) - (double)o->mesh_bytes;
    char bytes[32];
    format_bytes(bytes, sizeof bytes, extra > 0 ? extra : 0);
    if (p->save_data) {
        snprintf(reason, size, "Save-Data: the compressed streams save at least %s", bytes);
        return W3DC_DECIDE_CLIENT;
    }
    int weak = (p->cores && p->cores <= cfg->policy.weak_cores) ||
               (p->memory_gb > 0 && p->memory_gb <= cfg->policy.weak_memory_gb);
    int wasm = p->engine == W3DC_ENGINE_WASM;
    double rate = wasm ? cfg->policy.wasm_triangles_per_s : cfg->policy.js_triangles_per_s;
    if (weak)
        rate /= cfg->policy.weak_slowdown;
    double decode_ms = 1e3 * o->triangles / rate;
    double mbps = p->downlink_mbps > 0 ? p->downlink_mbps : cfg->policy.downlink_mbps;
    double transfer_ms = extra > 0 ? 1e3 * extra * 8 / (mbps * 1e6) : 0;
    const char *engine = wasm ? "WebAssembly" : "JavaScript";
    /* A decode within one frame (60 Hz) never delays the first frame more
     * than any fetch does: such an object stays on the streams, whatever
     * the bytes (a tiny mesh's decoded form may even be smaller). */
    if (decode_ms > transfer_ms && decode_ms > 1000.0 / 60) {
        snprintf(reason, size, "decoding %u triangles in %s%s would take ~%.0f ms, the %s more of "
                 "decoded buffers ~%.0f ms at %g Mbit/s", o->triangles, engine,
                 weak ? " on a weak device" : "", decode_ms, bytes, transfer_ms, mbps);
        return W3DC_DECIDE_SERVER;
    }
    snprintf(reason, size, "decoding %u triangles in %s%s takes ~%.1f ms, the %s more of decoded "
             "buffers ~%.0f ms at %g Mbit/s", o->triangles, engine, weak ? " on a weak device" : "",
             decode_ms, bytes, transfer_ms, mbps);
    return W3DC_DECIDE_CLIENT;
}
