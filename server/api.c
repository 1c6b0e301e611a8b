/* The API documents: the catalog listing and the manifests (api.h). */
#include "api.h"

#include <stdio.h>
#include <string.h>

#include "repr.h"

/* Adds key: "/objects/ID/NAME" + suffix, NAME percent-encoded (a package
 * may name "my texture.png"; the target parser decodes it back). */
static void add_url(cJSON *obj, const char *key, const char *id, const char *name,
                    const char *suffix)
{
    char url[4 * W3DC_CATALOG_NAME_MAX];
    size_t n = (size_t)snprintf(url, sizeof url, "/objects/%s/", id);
    for (const unsigned char *p = (const unsigned char *)name; *p && n + 4 < sizeof url; p++) {
        if ((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') ||
            strchr("-._~/", *p))
            url[n++] = (char)*p;
        else
            n += (size_t)snprintf(url + n, sizeof url - n, "%%%02X", *p);
    }
    snprintf(url + n, sizeof url - n, "%s", suffix);
    cJSON_AddStringToObject(obj, key, url);
}

/* Sum of the decoded sizes of obj's decodable files, or -1 while one is
 * not known yet. */
static double decoded_bytes(const struct w3dc_api_sources *s, const struct w3dc_object *obj)
{
    double total = 0;
    for (size_t i = 1; i < obj->nfiles; i++) {
        const struct w3dc_file *f = &obj->files[i];
        uint64_t size = f->size;  /* what is served as stored either way */
        if (w3dc_repr_available(f->kind) && w3dc_forms_decoded_size(s->forms, obj, f, &size) != 0)
            return -1;
        total += (double)size;
    }
    return total;
}

static void add_live_name(void *array, const char *clip)
{
    cJSON_AddItemToArray(array, cJSON_CreateString(clip));
}

/* "live": the clips of object o being published now (docs/HTTP.md
 * "Streaming"), played from /live/{id}/{clip}. */
static void add_live(const struct w3dc_api_sources *s, cJSON *j, const struct w3dc_object *o)
{
    cJSON *names = cJSON_AddArrayToObject(j, "live");
    w3dc_live_clips(s->live, o->id, add_live_name, names);
}

struct w3dc_buf *w3dc_api_catalog(const struct w3dc_api_sources *s, int all)
{
    cJSON *doc = cJSON_CreateObject(), *list = cJSON_AddArrayToObject(doc, "objects");
    for (size_t i = 0; i < s->catalog->nobjects; i++) {
        const struct w3dc_object *o = &s->catalog->objects[i];
        cJSON *j = cJSON_CreateObject();
        cJSON_AddItemToArray(list, j);
        cJSON_AddStringToObject(j, "id", o->id);
        cJSON_AddStringToObject(j, "name", o->name);
        add_url(j, "package", o->id, o->files[0].name, "");
        add_url(j, "poster", o->id, "poster.png", "");
        cJSON_AddNumberToObject(j, "shapes", (double)o->nshapes);
        cJSON_AddNumberToObject(j, "vertices", o->vertices);
        cJSON_AddNumberToObject(j, "triangles", o->triangles);
        cJSON_AddNumberToObject(j, "bones", o->bones);
        cJSON *clips = cJSON_AddArrayToObject(j, "clips");
        for (size_t k = 0; k < o->nshapes; k++)
            for (size_t m = 0; m < o->shapes[k].nclips; m++)
                cJSON_AddItemToArray(clips, cJSON_CreateString(o->shapes[k].clips[m].name));
        add_live(s, j, o);
        cJSON_AddNumberToObject(j, "raw_bytes", (double)o->raw_bytes);
        double d = decoded_bytes(s, o);
        if (d < 0)
            cJSON_AddNullToObject(j, "decoded_bytes");  /* not decoded yet */
        else
            cJSON_AddNumberToObject(j, "decoded_bytes", d);
    }
    if (all) {
        cJSON *bad = cJSON_AddArrayToObject(doc, "invalid");
        for (size_t i = 0; i < s->catalog->ninvalid; i++) {
            cJSON *j = cJSON_CreateObject();
            cJSON_AddItemToArray(bad, j);
            cJSON_AddStringToObject(j, "id", s->catalog->invalid[i].id);
            cJSON_AddStringToObject(j, "error", s->catalog->invalid[i].error);
        }
    }
    return w3dc_json_buf(doc);
}

/* A resource of the manifest: {format, url, bytes, etag}, raw or decoded:
 * W3DC_FOUND, or W3DC_ABSENT when its decoded size is not known yet. */
static enum w3dc_outcome add_resource(const struct w3dc_api_sources *s, cJSON *parent,
                                      const char *key, const struct w3dc_object *o, int file,
                                      int decoded, double *total)
{
    static const char *const raw_formats[] = {"json", "sc3dmc", "anm", "bba", NULL};
    const struct w3dc_file *f = &o->files[file];
    decoded = decoded && w3dc_repr_available(f->kind);
    uint64_t bytes = f->size;
    char etag[48];
    snprintf(etag, sizeof etag, "%s", f->etag);
    if (decoded) {
        if (w3dc_forms_decoded_size(s->forms, o, f, &bytes) != 0)
            return W3DC_ABSENT;
        w3dc_http_etag(etag, sizeof etag, w3dc_forms_decoded_hash(o, f), bytes,
                       w3dc_repr_tag(f->kind));
    }
    cJSON *j = key ? cJSON_AddObjectToObject(parent, key) : cJSON_CreateObject();
    if (!key)
        cJSON_AddItemToArray(parent, j);
    if (f->kind != W3DC_KIND_TEXTURE)
        cJSON_AddStringToObject(j, "format", decoded ? w3dc_repr_format(f->kind) : raw_formats[f->kind]);
    add_url(j, "url", o->id, f->name, decoded ? "?repr=decoded" : "");
    cJSON_AddNumberToObject(j, "bytes", (double)bytes);
    cJSON_AddStringToObject(j, "etag", etag);
    *total += (double)bytes;
    return W3DC_FOUND;
}

static void add_floats(cJSON *j, const char *key, const float *v, int n)
{
    cJSON *a = cJSON_AddArrayToObject(j, key);
    for (int i = 0; i < n; i++)
        cJSON_AddItemToArray(a, cJSON_CreateNumber(v[i]));
}

cJSON *w3dc_api_manifest(const struct w3dc_api_sources *s, const struct w3dc_object *o,
                         enum w3dc_decision d, const char *reason, int *missing)
{
    cJSON *doc = cJSON_CreateObject();
    double total = 0;
    int decoded = d == W3DC_DECIDE_SERVER;
    cJSON_AddStringToObject(doc, "id", o->id);
    cJSON_AddStringToObject(doc, "name", o->name);
    cJSON_AddStringToObject(doc, "decode", w3dc_decision_name(d));
    cJSON_AddStringToObject(doc, "reason", reason);
    add_live(s, doc, o);
    cJSON *poster = cJSON_AddObjectToObject(doc, "poster");
    add_url(poster, "url", o->id, "poster.png", "?w=512&h=512");
    cJSON_AddStringToObject(poster, "type", "image/png");
    cJSON *shapes = cJSON_AddArrayToObject(doc, "shapes");
    *missing = -1;
    for (size_t i = 0; i < o->nshapes && *missing < 0; i++) {
        const struct w3dc_shape *sh = &o->shapes[i];
        cJSON *js = cJSON_CreateObject();
        cJSON_AddItemToArray(shapes, js);
        add_floats(js, "transform", sh->transform, 16);
        cJSON *mats = cJSON_AddArrayToObject(js, "materials");
        for (size_t m = 0; m < sh->nmaterials; m++) {
            const struct w3dc_material *mat = &sh->materials[m];
            cJSON *jm = cJSON_CreateObject();
            cJSON_AddItemToArray(mats, jm);
            if (mat->texture < 0)
                cJSON_AddNullToObject(jm, "texture");
            else
                add_resource(s, jm, "texture", o, mat->texture, 0, &total);
            add_floats(jm, "diffuse", mat->diffuse, 3);
            add_floats(jm, "emissive", mat->emissive, 3);
            add_floats(jm, "specular", mat->specular, 3);
            cJSON_AddNumberToObject(jm, "ambient", mat->ambient);
            cJSON_AddNumberToObject(jm, "shininess", mat->shininess);
            cJSON_AddNumberToObject(jm, "transparency", mat->transparency);
        }
        if (add_resource(s, js, "mesh", o, sh->mesh, decoded, &total) == W3DC_ABSENT) {
            *missing = sh->mesh;
            break;
        }
        if (sh->skeleton >= 0 &&
            add_resource(s, js, "skeleton", o, sh->skeleton, decoded, &total) == W3DC_ABSENT) {
            *missing = sh->skeleton;
            break;
        }
        cJSON *clips = cJSON_AddArrayToObject(js, "clips");
        for (size_t k = 0; k < sh->nclips; k++) {
            size_t before = (size_t)cJSON_GetArraySize(clips);
            if (add_resource(s, clips, NULL, o, sh->clips[k].file, decoded, &total) ==
                W3DC_ABSENT) {
                *missing = sh->clips[k].file;
                break;
            }
            cJSON *jc = cJSON_GetArrayItem(clips, (int)before);
            cJSON_AddStringToObject(jc, "name", sh->clips[k].name);
        }
    }
    if (*missing >= 0) {
        cJSON_Delete(doc);
        return NULL;
    }
    cJSON_AddNumberToObject(doc, "total_bytes", total);
    return doc;
}
