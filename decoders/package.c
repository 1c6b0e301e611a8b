/* The JSON package (web3dcoding-seed.txt §3): cJSON tree -> structs with
 * every problem reported by JSON path, value checks, and a writer. */
#include "package.h"

#include <assert.h>
#include <cJSON.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const messages[] = {
#define W3DC_PACKAGE__MSG(name, msg) msg,
    W3DC_PACKAGE_RESULTS(W3DC_PACKAGE__MSG)
#undef W3DC_PACKAGE__MSG
};

const char *w3dc_package_strerror(int result)
{
    if (result < 0 || result >= W3DC_PACKAGE_RESULT_COUNT)
        return "unknown result";
    return messages[result];
}

/* True when `outer` is `path` or one of its ancestors ("" is the root). */
static int covers(const char *outer, const char *path)
{
    size_t n = strlen(outer);
    return strncmp(outer, path, n) == 0 &&
           (path[n] == 0 || n == 0 || path[n] == '.' || path[n] == '[');
}

/* Adds a problem unless its path or an ancestor already has one: a field
 * with the wrong type keeps its default, and the fields of an object that
 * is missing are missing too; neither is worth a second line. */
__attribute__((format(printf, 3, 4)))
static void problem(struct w3dc_package_report *r, const char *path, const char *fmt, ...)
{
    size_t stored = r->count < W3DC_PACKAGE_MAX_PROBLEMS ? r->count : W3DC_PACKAGE_MAX_PROBLEMS;
    va_list ap;
    for (size_t i = 0; i < stored; i++)
        if (covers(r->items[i].path, path))
            return;
    if (stored < W3DC_PACKAGE_MAX_PROBLEMS) {
        struct w3dc_package_problem *p = &r->items[stored];
        snprintf(p->path, sizeof p->path, "%s", path);
        va_start(ap, fmt);
        vsnprintf(p->message, sizeof p->message, fmt, ap);
        va_end(ap);
    }
    r->count++;
}

/* JSON paths: "object.shapes[2].transform". */
struct path {
    char s[96];
};

/* Appends text, cut at the buffer's end (a long path stays readable). */
static void path_append(struct path *p, const char *text)
{
    size_t n = strlen(p->s), k = strlen(text);
    if (k > sizeof p->s - 1 - n)
        k = sizeof p->s - 1 - n;
    memcpy(p->s + n, text, k);
    p->s[n + k] = 0;
}

static struct path path_key(const struct path *parent, const char *key)
{
    struct path p = *parent;
    if (p.s[0])
        path_append(&p, ".");
    path_append(&p, key);
    return p;
}

static struct path path_index(const struct path *parent, size_t i)
{
    struct path p = *parent;
    char index[24];
    snprintf(index, sizeof index, "[%zu]", i);
    path_append(&p, index);
    return p;
}

struct w3dc_package_material w3dc_package_material_default(void)
{
    /* Seed §3.4, the VRML97 Material defaults. */
    struct w3dc_package_material m = {
        .diffuse = {0.8, 0.8, 0.8},
        .ambient = 0.2,
        .shininess = 0.2,
    };
    return m;
}

/* ---- reading the tree ---- */

struct parser {
    struct w3dc_package_report *report;
    struct w3dc_package_options opt;
    int no_memory;
};

static const char *const root_keys[] = {"object", NULL};
static const char *const object_keys[] = {"name", "shapes", NULL};
static const char *const shape_keys[] = {"filename", "transform", "materials", "animation", NULL};
static const char *const material_keys[] = {"texture", "diffuse", "emissive", "specular",
                                            "ambient", "shininess", "transparency", NULL};
static const char *const animation_keys[] = {"anm_filename", "bba_streams", NULL};
static const char *const stream_keys[] = {"name", "fileName", NULL};

static int is_known(const char *const *keys, const char *key)
{
    for (; *keys; keys++)
        if (strcmp(*keys, key) == 0)
            return 1;
    return 0;
}

/* Checks that json is an object, reports its known fields given twice, and
 * copies its unknown fields into *unknown.  Returns 0 when json is no object.
 * Linear in the members (one pass per known key), whatever the input. */
static int read_object(struct parser *p, const cJSON *json, const struct path *at,
                       const char *const *keys, cJSON **unknown)
{
    const cJSON *item;
    if (!cJSON_IsObject(json)) {
        problem(p->report, at->s, "expected an object");
        return 0;
    }
    for (const char *const *key = keys; *key; key++) {
        size_t seen = 0;
        cJSON_ArrayForEach(item, json)
            seen += strcmp(item->string, *key) == 0;
        if (seen > 1) {
            struct path f = path_key(at, *key);
            problem(p->report, f.s, "given %zu times", seen);
        }
    }
    cJSON_ArrayForEach(item, json) {
        if (!is_known(keys, item->string)) {
            cJSON *copy = cJSON_Duplicate(item, 1);
            if (!*unknown)
                *unknown = cJSON_CreateObject();
            if (!copy || !*unknown || !cJSON_AddItemToObject(*unknown, item->string, copy)) {
                cJSON_Delete(copy);
                p->no_memory = 1;
            }
        }
    }
    return 1;
}

static const cJSON *field(const cJSON *json, const char *key)
{
    return cJSON_GetObjectItemCaseSensitive(json, key);
}

/* A string field: NULL when absent (optional fields also when null). */
static void read_string(struct parser *p, const cJSON *json, const char *key,
                        const struct path *at, int optional, char **out)
{
    const cJSON *v = field(json, key);
    if (!v || (optional && cJSON_IsNull(v)))
        return;
    if (!cJSON_IsString(v)) {
        struct path f = path_key(at, key);
        problem(p->report, f.s, "expected a string");
        return;
    }
    if (!(*out = strdup(v->valuestring)))
        p->no_memory = 1;
}

static void read_number(struct parser *p, const cJSON *json, const char *key,
                        const struct path *at, double *out)
{
    const cJSON *v = field(json, key);
    struct path f = path_key(at, key);
    if (!v)
        return;
    if (!cJSON_IsNumber(v))
        problem(p->report, f.s, "expected a number");
    else
        *out = v->valuedouble;
}

/* An array of exactly n numbers; *out keeps its default unless all are. */
static void read_numbers(struct parser *p, const cJSON *json, const char *key,
                         const struct path *at, double *out, int n)
{
    const cJSON *v = field(json, key);
    struct path f = path_key(at, key);
    double values[16];
    int ok = 1;
    assert(n <= 16);
    if (!v)
        return;
    if (!cJSON_IsArray(v) || cJSON_GetArraySize(v) != n) {
        problem(p->report, f.s, "expected an array of %d numbers", n);
        return;
    }
    for (int i = 0; i < n; i++) {
        const cJSON *x = cJSON_GetArrayItem(v, i);
        if (cJSON_IsNumber(x)) {
            values[i] = x->valuedouble;
        } else {
            struct path e = path_index(&f, (size_t)i);
            problem(p->report, e.s, "expected a number");
            ok = 0;
        }
    }
    if (ok)
        memcpy(out, values, (size_t)n * sizeof *out);
}

/* An array field of at most `max` items: *count items of `size` bytes in
 * *items (calloc'd).  Absent: 0 items. */
static const cJSON *read_array(struct parser *p, const cJSON *json, const char *key,
                               const struct path *at, size_t max, size_t size, void **items,
                               size_t *count)
{
    const cJSON *v = field(json, key);
    struct path f = path_key(at, key);
    size_t n;
    if (!v)
        return NULL;
    if (!cJSON_IsArray(v)) {
        problem(p->report, f.s, "expected an array");
        return NULL;
    }
    n = (size_t)cJSON_GetArraySize(v);
    if (n > max) {
        problem(p->report, f.s, "%zu items, over the limit of %zu", n, max);
        return NULL;
    }
    if (n && !(*items = calloc(n, size))) {
        p->no_memory = 1;
        return NULL;
    }
    *count = n;
    return v;
}

static void read_material(struct parser *p, const cJSON *json, const struct path *at,
                          struct w3dc_package_material *m)
{
    const cJSON *tex = field(json, "texture");
    *m = w3dc_package_material_default();
    if (!read_object(p, json, at, material_keys, &m->unknown))
        return;
    /* Seed §2: one texture layer per mesh, so one URL, not a list. */
    if (cJSON_IsArray(tex)) {
        struct path f = path_key(at, "texture");
        problem(p->report, f.s, "expected one texture URL (the seed allows one texture "
                                "per material), got an array");
    }
    read_string(p, json, "texture", at, 1, &m->texture);
    /* The seed's template writes "texture": "" for a material without one. */
    if (m->texture && !m->texture[0]) {
        free(m->texture);
        m->texture = NULL;
    }
    read_numbers(p, json, "diffuse", at, m->diffuse, 3);
    read_numbers(p, json, "emissive", at, m->emissive, 3);
    read_numbers(p, json, "specular", at, m->specular, 3);
    read_number(p, json, "ambient", at, &m->ambient);
    read_number(p, json, "shininess", at, &m->shininess);
    read_number(p, json, "transparency", at, &m->transparency);
}

static void read_stream(struct parser *p, const cJSON *json, const struct path *at,
                        struct w3dc_package_stream *s)
{
    if (!read_object(p, json, at, stream_keys, &s->unknown))
        return;
    read_string(p, json, "name", at, 0, &s->name);
    read_string(p, json, "fileName", at, 0, &s->file_name);
    if (!s->file_name && field(json, "filename")) {
        struct path f = path_key(at, "fileName");
        problem(p->report, f.s, "missing (the seed spells it \"fileName\", not \"filename\")");
    }
}

static void read_animation(struct parser *p, const cJSON *json, const struct path *at,
                           struct w3dc_package_animation *a)
{
    const cJSON *list, *item;
    struct path f = path_key(at, "bba_streams");
    size_t i = 0;
    if (!read_object(p, json, at, animation_keys, &a->unknown))
        return;
    read_string(p, json, "anm_filename", at, 0, &a->anm_filename);
    list = read_array(p, json, "bba_streams", at, p->opt.max_streams, sizeof *a->streams,
                      (void **)&a->streams, &a->stream_count);
    if (!list && !field(json, "bba_streams"))
        problem(p->report, f.s, "missing (expected an array)");
    cJSON_ArrayForEach(item, list) {
        struct path e = path_index(&f, i);
        read_stream(p, item, &e, &a->streams[i++]);
    }
}

static void read_shape(struct parser *p, const cJSON *json, const struct path *at,
                       struct w3dc_package_shape *s)
{
    static const double identity[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    const cJSON *list, *item, *anim;
    struct path f = path_key(at, "materials");
    size_t i = 0;
    memcpy(s->transform, identity, sizeof identity);
    if (!read_object(p, json, at, shape_keys, &s->unknown))
        return;
    read_string(p, json, "filename", at, 0, &s->filename);
    if (!field(json, "transform")) {
        struct path t = path_key(at, "transform");
        problem(p->report, t.s, "missing (expected an array of 16 numbers)");
    }
    read_numbers(p, json, "transform", at, s->transform, 16);
    list = read_array(p, json, "materials", at, p->opt.max_materials, sizeof *s->materials,
                      (void **)&s->materials, &s->material_count);
    cJSON_ArrayForEach(item, list) {
        struct path e = path_index(&f, i);
        read_material(p, item, &e, &s->materials[i++]);
    }
    anim = field(json, "animation");
    if (anim && !cJSON_IsNull(anim)) {
        struct path a = path_key(at, "animation");
        if (!(s->animation = calloc(1, sizeof *s->animation)))
            p->no_memory = 1;
        else
            read_animation(p, anim, &a, s->animation);
    }
}

static void read_root(struct parser *p, const cJSON *root, struct w3dc_package *pkg)
{
    struct path top = {""}, at = {"object"}, f = {"object.shapes"};
    const cJSON *obj, *list, *item;
    size_t i = 0;
    if (!read_object(p, root, &top, root_keys, &pkg->root_unknown))
        return;
    obj = field(root, "object");
    if (!obj) {
        problem(p->report, at.s, "missing (expected an object)");
        return;
    }
    if (!read_object(p, obj, &at, object_keys, &pkg->unknown))
        return;
    read_string(p, obj, "name", &at, 0, &pkg->name);
    list = read_array(p, obj, "shapes", &at, p->opt.max_shapes, sizeof *pkg->shapes,
                      (void **)&pkg->shapes, &pkg->shape_count);
    cJSON_ArrayForEach(item, list) {
        struct path e = path_index(&f, i);
        read_shape(p, item, &e, &pkg->shapes[i++]);
    }
}

static struct w3dc_package_options resolve_options(const struct w3dc_package_options *opt)
{
    struct w3dc_package_options o = {0};
    if (opt)
        o = *opt;
    if (!o.max_bytes)
        o.max_bytes = (size_t)1 << 20;
    if (!o.max_shapes)
        o.max_shapes = 256;
    if (!o.max_materials)
        o.max_materials = 256;
    if (!o.max_streams)
        o.max_streams = 64;
    return o;
}

/* "line L, column C" of text + offset, for JSON syntax errors. */
static void syntax_problem(struct w3dc_package_report *r, const char *text, size_t offset,
                           const char *what)
{
    size_t line = 1, column = 1;
    for (size_t i = 0; i < offset; i++) {
        if (text[i] == '\n')
            line++, column = 1;
        else
            column++;
    }
    problem(r, "", "%s at line %zu, column %zu", what, line, column);
}

int w3dc_package_parse(const char *text, size_t size, const struct w3dc_package_options *opt,
                       struct w3dc_package *pkg, struct w3dc_package_report *report)
{
    struct w3dc_package_report local;
    struct parser p = {report ? report : &local, resolve_options(opt), 0};
    const char *end = NULL;
    cJSON *root;
    int rc;
    p.report->count = 0;
    memset(pkg, 0, sizeof *pkg);
    if (size > p.opt.max_bytes) {
        problem(p.report, "", "%zu bytes, over the limit of %zu", size, p.opt.max_bytes);
        return W3DC_PACKAGE_TOO_LARGE;
    }
    /* RFC 8259 §8.1: a parser may ignore a byte order mark; some editors
     * on Windows write one. */
    if (size >= 3 && memcmp(text, "\xEF\xBB\xBF", 3) == 0)
        text += 3, size -= 3;
    root = cJSON_ParseWithLengthOpts(text, size, &end, 0);
    if (!root) {
        size_t at = end && end >= text && end <= text + size ? (size_t)(end - text) : 0;
        syntax_problem(p.report, text, at, "JSON syntax error");
        return W3DC_PACKAGE_BAD_JSON;
    }
    /* cJSON stops after the first value; only white space may follow. */
    while (end < text + size && (*end == ' ' || *end == '\t' || *end == '\n' || *end == '\r'))
        end++;
    if (end != text + size) {
        syntax_problem(p.report, text, (size_t)(end - text), "text after the JSON value");
        cJSON_Delete(root);
        return W3DC_PACKAGE_BAD_JSON;
    }
    read_root(&p, root, pkg);
    cJSON_Delete(root);
    if (p.no_memory) {
        w3dc_package_free(pkg);
        return W3DC_PACKAGE_NO_MEMORY;
    }
    rc = w3dc_package_validate(pkg, &p.opt, p.report);
    return p.report->count ? W3DC_PACKAGE_INVALID : rc;
}

/* ---- value checks ---- */

const char *w3dc_package_url_problem(const char *url)
{
    const char *seg = url;
    if (!url || !*url)
        return "is empty";
    if (url[0] == '/')
        return "is absolute (URLs are relative to the package)";
    for (const char *c = url; *c; c++) {
        unsigned char ch = (unsigned char)*c;
        if (ch < 0x20 || ch == 0x7F)
            return "has a control character";
        if (ch == ':')
            return "has a ':' (a scheme or a drive; URLs are relative to the package)";
        if (ch == '\\')
            return "has a backslash (the separator is '/')";
        if (ch == '%' || ch == '?' || ch == '#')
            return "has a '%', '?' or '#' (the URL must be the file name itself)";
    }
    for (;;) {
        size_t len = strcspn(seg, "/");
        if (len == 0)
            return "has an empty segment";
        if (len == 1 && seg[0] == '.')
            return "has a '.' segment";
        if (len == 2 && seg[0] == '.' && seg[1] == '.')
            return "has a '..' segment (it would leave the package folder)";
        if (!seg[len])
            return NULL;
        seg += len + 1;
    }
}

int w3dc_package_resolve(const char *dir, const char *url, char *out, size_t size)
{
    int n;
    if (w3dc_package_url_problem(url))
        return W3DC_PACKAGE_BAD_URL;
    if (dir && *dir)
        n = snprintf(out, size, "%s%s%s", dir, dir[strlen(dir) - 1] == '/' ? "" : "/", url);
    else
        n = snprintf(out, size, "%s", url);
    return n < 0 || (size_t)n >= size ? W3DC_PACKAGE_TOO_LONG : W3DC_PACKAGE_OK;
}

static void check_url(struct w3dc_package_report *r, const struct path *parent, const char *key,
                      const char *url)
{
    struct path f = path_key(parent, key);
    const char *why;
    if (!url)
        problem(r, f.s, "missing (expected a string)");
    else if ((why = w3dc_package_url_problem(url)))
        problem(r, f.s, "the URL %s", why);
}

/* VRML97 §6.27: colours and intensities are in 0..1. */
static void check_unit(struct w3dc_package_report *r, const struct path *parent,
                       const char *key, const double *v, int n)
{
    struct path f = path_key(parent, key);
    for (int i = 0; i < n; i++) {
        struct path e = n > 1 ? path_index(&f, (size_t)i) : f;
        if (!(v[i] >= 0 && v[i] <= 1))
            problem(r, e.s, "expected a number in 0..1, got %g", v[i]);
    }
}

static void check_material(struct w3dc_package_report *r, const struct path *at,
                           const struct w3dc_package_material *m)
{
    if (m->texture)
        check_url(r, at, "texture", m->texture);
    check_unit(r, at, "diffuse", m->diffuse, 3);
    check_unit(r, at, "emissive", m->emissive, 3);
    check_unit(r, at, "specular", m->specular, 3);
    check_unit(r, at, "ambient", &m->ambient, 1);
    check_unit(r, at, "shininess", &m->shininess, 1);
    check_unit(r, at, "transparency", &m->transparency, 1);
}

static void check_animation(struct w3dc_package_report *r, const struct path *at,
                            const struct w3dc_package_animation *a, int strict)
{
    struct path f = path_key(at, "bba_streams");
    check_url(r, at, "anm_filename", a->anm_filename);
    for (size_t i = 0; i < a->stream_count; i++) {
        struct path e = path_index(&f, i), n = path_key(&e, "name");
        if (!a->streams[i].name)
            problem(r, n.s, "missing (expected a string)");
        check_url(r, &e, "fileName", a->streams[i].file_name);
    }
    /* Seed §2: "Only one animation stream per file is supported." */
    if (strict && a->stream_count > 1)
        problem(r, f.s, "%zu streams: a strict package has one animation stream",
                a->stream_count);
}

int w3dc_package_validate(const struct w3dc_package *pkg, const struct w3dc_package_options *opt,
                          struct w3dc_package_report *report)
{
    struct w3dc_package_report local = {0};
    struct w3dc_package_report *r = report ? report : &local;
    struct path shapes = {"object.shapes"}, name = {"object.name"};
    size_t before = r->count, animated = 0;
    int strict = opt && opt->strict;
    if (!pkg->name)
        problem(r, name.s, "missing (expected a string)");
    if (pkg->shape_count == 0)
        problem(r, shapes.s, "expected at least one shape");
    for (size_t i = 0; i < pkg->shape_count; i++) {
        const struct w3dc_package_shape *s = &pkg->shapes[i];
        struct path sp = path_index(&shapes, i), t = path_key(&sp, "transform"),
                    m = path_key(&sp, "materials"), a = path_key(&sp, "animation");
        check_url(r, &sp, "filename", s->filename);
        for (size_t k = 0; k < 16; k++)
            if (!isfinite(s->transform[k])) {
                struct path e = path_index(&t, k);
                problem(r, e.s, "expected a finite number");
            }
        if (s->material_count == 0)
            problem(r, m.s, "expected at least one material");
        for (size_t k = 0; k < s->material_count; k++) {
            struct path e = path_index(&m, k);
            check_material(r, &e, &s->materials[k]);
        }
        if (!s->animation)
            continue;
        /* Seed §2: "Only one bone-based animated mesh per file is supported." */
        if (animated)
            problem(r, a.s, "a second animated shape: a package has one bone-animated mesh "
                            "(object.shapes[%zu] is the first)", animated - 1);
        else
            animated = i + 1;
        check_animation(r, &a, s->animation, strict);
    }
    return r->count > before ? W3DC_PACKAGE_INVALID : W3DC_PACKAGE_OK;
}

/* ---- writer ---- */

struct out {
    char *s;
    size_t n, cap;
    int no_memory;
};

static void put(struct out *o, const char *text, size_t len)
{
    if (o->no_memory)
        return;
    if (o->cap - o->n <= len) {
        size_t cap = o->cap ? o->cap : 1024;
        char *s;
        while (cap - o->n <= len)
            cap *= 2;
        if (!(s = realloc(o->s, cap))) {
            o->no_memory = 1;
            return;
        }
        o->s = s, o->cap = cap;
    }
    memcpy(o->s + o->n, text, len);
    o->n += len;
    o->s[o->n] = 0;
}

static void put_text(struct out *o, const char *text) { put(o, text, strlen(text)); }

static void put_indent(struct out *o, int depth)
{
    static const char spaces[] = "                                ";
    put(o, "\n", 1);
    put(o, spaces, (size_t)(2 * depth) < sizeof spaces - 1 ? (size_t)(2 * depth) : sizeof spaces - 1);
}

static void put_string(struct out *o, const char *s)
{
    put(o, "\"", 1);
    for (; *s; s++) {
        unsigned char c = (unsigned char)*s;
        char esc[8];
        if (c == '"' || c == '\\') {
            esc[0] = '\\', esc[1] = (char)c;
            put(o, esc, 2);
        } else if (c < 0x20) {
            snprintf(esc, sizeof esc, "\\u%04x", c);
            put(o, esc, 6);
        } else {
            put(o, s, 1);
        }
    }
    put(o, "\"", 1);
}

/* The shortest of %.15g and %.17g that reads back as the same double. */
static void put_number(struct out *o, double v)
{
    char buf[32];
    if (!isfinite(v)) {
        put_text(o, "null");
        return;
    }
    snprintf(buf, sizeof buf, "%.15g", v);
    if (strtod(buf, NULL) != v)
        snprintf(buf, sizeof buf, "%.17g", v);
    put_text(o, buf);
}

/* Members of a JSON object: put_key writes the separator, the indent and
 * "key": ; end_object closes what put_key opened. */
static void put_key(struct out *o, int depth, int *count, const char *key)
{
    if ((*count)++)
        put(o, ",", 1);
    put_indent(o, depth);
    put_string(o, key);
    put(o, ": ", 2);
}

static void put_unknown(struct out *o, int depth, int *count, const cJSON *unknown)
{
    const cJSON *item;
    cJSON_ArrayForEach(item, unknown) {
        char *text = cJSON_PrintUnformatted(item);
        put_key(o, depth, count, item->string);
        if (!text) {
            o->no_memory = 1;
            return;
        }
        put_text(o, text);
        cJSON_free(text);
    }
}

static void end_object(struct out *o, int depth, int count)
{
    if (count)
        put_indent(o, depth);
    put(o, "}", 1);
}

static void put_numbers(struct out *o, const double *v, int n, int depth, int per_line)
{
    put(o, "[", 1);
    for (int i = 0; i < n; i++) {
        if (i)
            put_text(o, i % per_line ? ", " : ",");
        if (per_line < n && i % per_line == 0)
            put_indent(o, depth + 1);
        put_number(o, v[i]);
    }
    if (per_line < n)
        put_indent(o, depth);
    put(o, "]", 1);
}

static void put_opt_string(struct out *o, int depth, int *count, const char *key, const char *v)
{
    if (!v)
        return;
    put_key(o, depth, count, key);
    put_string(o, v);
}

/* "[", each item through put_item at depth + 1, "]". */
#define PUT_LIST(o, depth, items, n, put_item)         \
    do {                                               \
        put(o, "[", 1);                                \
        for (size_t i_ = 0; i_ < (n); i_++) {          \
            if (i_)                                    \
                put(o, ",", 1);                        \
            put_indent(o, (depth) + 1);                \
            put_item(o, (depth) + 1, &(items)[i_]);    \
        }                                              \
        if (n)                                         \
            put_indent(o, depth);                      \
        put(o, "]", 1);                                \
    } while (0)

static void put_material(struct out *o, int depth, const struct w3dc_package_material *m)
{
    int count = 0;
    put(o, "{", 1);
    put_opt_string(o, depth + 1, &count, "texture", m->texture);
    put_key(o, depth + 1, &count, "diffuse");
    put_numbers(o, m->diffuse, 3, depth + 1, 3);
    put_key(o, depth + 1, &count, "emissive");
    put_numbers(o, m->emissive, 3, depth + 1, 3);
    put_key(o, depth + 1, &count, "specular");
    put_numbers(o, m->specular, 3, depth + 1, 3);
    put_key(o, depth + 1, &count, "ambient");
    put_number(o, m->ambient);
    put_key(o, depth + 1, &count, "shininess");
    put_number(o, m->shininess);
    put_key(o, depth + 1, &count, "transparency");
    put_number(o, m->transparency);
    put_unknown(o, depth + 1, &count, m->unknown);
    end_object(o, depth, count);
}

static void put_stream(struct out *o, int depth, const struct w3dc_package_stream *s)
{
    int count = 0;
    put(o, "{", 1);
    put_opt_string(o, depth + 1, &count, "name", s->name);
    put_opt_string(o, depth + 1, &count, "fileName", s->file_name);
    put_unknown(o, depth + 1, &count, s->unknown);
    end_object(o, depth, count);
}

static void put_animation(struct out *o, int depth, const struct w3dc_package_animation *a)
{
    int count = 0;
    put(o, "{", 1);
    put_opt_string(o, depth + 1, &count, "anm_filename", a->anm_filename);
    put_key(o, depth + 1, &count, "bba_streams");
    PUT_LIST(o, depth + 1, a->streams, a->stream_count, put_stream);
    put_unknown(o, depth + 1, &count, a->unknown);
    end_object(o, depth, count);
}

static void put_shape(struct out *o, int depth, const struct w3dc_package_shape *s)
{
    int count = 0;
    put(o, "{", 1);
    put_opt_string(o, depth + 1, &count, "filename", s->filename);
    put_key(o, depth + 1, &count, "transform");
    put_numbers(o, s->transform, 16, depth + 1, 4);
    put_key(o, depth + 1, &count, "materials");
    PUT_LIST(o, depth + 1, s->materials, s->material_count, put_material);
    if (s->animation) {
        put_key(o, depth + 1, &count, "animation");
        put_animation(o, depth + 1, s->animation);
    }
    put_unknown(o, depth + 1, &count, s->unknown);
    end_object(o, depth, count);
}

int w3dc_package_write(const struct w3dc_package *pkg, char **text, size_t *size)
{
    struct out o = {0};
    int root = 0, object = 0;
    put(&o, "{", 1);
    put_key(&o, 1, &root, "object");
    put(&o, "{", 1);
    put_opt_string(&o, 2, &object, "name", pkg->name);
    put_key(&o, 2, &object, "shapes");
    PUT_LIST(&o, 2, pkg->shapes, pkg->shape_count, put_shape);
    put_unknown(&o, 2, &object, pkg->unknown);
    end_object(&o, 1, object);
    put_unknown(&o, 1, &root, pkg->root_unknown);
    end_object(&o, 0, root);
    put(&o, "\n", 1);
    if (o.no_memory) {
        free(o.s);
        *text = NULL;
        return W3DC_PACKAGE_NO_MEMORY;
    }
    *text = o.s;
    if (size)
        *size = o.n;
    return W3DC_PACKAGE_OK;
}

void w3dc_package_free(struct w3dc_package *pkg)
{
    for (size_t i = 0; i < pkg->shape_count; i++) {
        struct w3dc_package_shape *s = &pkg->shapes[i];
        for (size_t k = 0; k < s->material_count; k++) {
            free(s->materials[k].texture);
            cJSON_Delete(s->materials[k].unknown);
        }
        free(s->materials);
        if (s->animation) {
            for (size_t k = 0; k < s->animation->stream_count; k++) {
                free(s->animation->streams[k].name);
                free(s->animation->streams[k].file_name);
                cJSON_Delete(s->animation->streams[k].unknown);
            }
            free(s->animation->streams);
            free(s->animation->anm_filename);
            cJSON_Delete(s->animation->unknown);
            free(s->animation);
        }
        free(s->filename);
        cJSON_Delete(s->unknown);
    }
    free(pkg->shapes);
    free(pkg->name);
    cJSON_Delete(pkg->unknown);
    cJSON_Delete(pkg->root_unknown);
    memset(pkg, 0, sizeof *pkg);
}
