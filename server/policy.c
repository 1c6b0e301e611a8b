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

enum w3dc_decision w3dc_policy_choose(const struct w3dc_config *cfg,
                                      const struct w3dc_profile *p, unsigned needs,
                                      uint32_t triangles, char *reason, size_t size)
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
    if ((p->decoders & needs) != needs) {
        snprintf(reason, size, "client lacks a decoder this object needs");
        return W3DC_DECIDE_SERVER;
    }
    int weak = (p->cores && p->cores <= cfg->policy.weak_cores) ||
               (p->memory_gb > 0 && p->memory_gb <= cfg->policy.weak_memory_gb);
    int large = triangles >= cfg->policy.large_triangles;
    if (weak && large && !p->save_data) {
        snprintf(reason, size, "weak client (cores %u, memory %g GB) and a large mesh of %u triangles",
                 p->cores, p->memory_gb, triangles);
        return W3DC_DECIDE_SERVER;
    }
    snprintf(reason, size, "%s; mesh of %u triangles",
             weak && large ? "Save-Data: the compressed streams are smaller"
                           : "client has the decoders",
             triangles);
    return W3DC_DECIDE_CLIENT;
}
