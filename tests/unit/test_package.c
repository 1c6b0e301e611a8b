/* Unit tests of decoders/package: the seed's Figure 2, round trips with
 * unknown fields, the writer's layout, malformed packages with their exact
 * problems, URL refusals and limits. */
#include <stdlib.h>

#include "package.h"
#include "test.h"

/* web3dcoding-seed.txt §3.1, Figure 2, with the document's line breaks
 * taken out. */
static const char figure2[] =
    "{\"object\" : {\n"
    "  \"name\": \"rabbit\",\n"
    "  \"shapes\":[\n"
    "    {\n"
    "      \"filename\": \"rabbit_0.s3d\",\n"
    "      \"transform\": [1.00000, 0.00000, 0.00000, 0.00000,\n"
    "                    0.00000, 1.00000, 0.00000, 0.00000,\n"
    "                    0.00000, 0.00000, 1.00000, 0.00000,\n"
    "                    0.00000, 0.00000, 0.00000, 1.00000],\n"
    "      \"materials\":[\n"
    "        {\n"
    "          \"texture\": \"rabbit_0_0.jpg\"\n"
    "        }\n"
    "      ]\n"
    "      ,\"animation\":{\n"
    "        \"anm_filename\": \"rabbit_0.anm\",\n"
    "        \"bba_streams\": [\n"
    "          {\n"
    "            \"name\": \"rabbit_0_0.bba\",\n"
    "            \"fileName\": \"rabbit_0_0.bba\"\n"
    "          }\n"
    "        ]\n"
    "      }\n"
    "    }\n"
    "  ]\n"
    "}}\n";

static int parse(const char *json, const struct w3dc_package_options *opt,
                 struct w3dc_package *pkg, struct w3dc_package_report *report)
{
    /* An exact-size copy without a NUL: parse must respect the size. */
    size_t n = strlen(json);
    char *copy = malloc(n ? n : 1);
    int rc;
    memcpy(copy, json, n);
    rc = w3dc_package_parse(copy, n, opt, pkg, report);
    free(copy);
    return rc;
}

TEST(package_figure2_validates)
{
    static struct w3dc_package_report report;
    struct w3dc_package pkg;
    const struct w3dc_package_shape *s;
    const struct w3dc_package_material *m;
    ASSERT_EQ_INT(parse(figure2, NULL, &pkg, &report), W3DC_PACKAGE_OK);
    ASSERT_EQ_INT(report.count, 0);
    ASSERT_EQ_STR(pkg.name, "rabbit");
    ASSERT_EQ_INT(pkg.shape_count, 1);
    s = &pkg.shapes[0];
    ASSERT_EQ_STR(s->filename, "rabbit_0.s3d");
    for (int i = 0; i < 16; i++)
        ASSERT_NEAR(s->transform[i], i % 5 == 0 ? 1 : 0, 0);
    ASSERT_EQ_INT(s->material_count, 1);
    m = &s->materials[0];
    ASSERT_EQ_STR(m->texture, "rabbit_0_0.jpg");
    /* The seed's defaults for the fields Figure 2 leaves out (§3.4). */
    ASSERT_NEAR(m->diffuse[0], 0.8, 0);
    ASSERT_NEAR(m->diffuse[2], 0.8, 0);
    ASSERT_NEAR(m->emissive[1], 0, 0);
    ASSERT_NEAR(m->specular[2], 0, 0);
    ASSERT_NEAR(m->ambient, 0.2, 0);
    ASSERT_NEAR(m->shininess, 0.2, 0);
    ASSERT_NEAR(m->transparency, 0, 0);
    ASSERT(m->unknown == NULL);
    ASSERT(s->animation != NULL);
    ASSERT_EQ_STR(s->animation->anm_filename, "rabbit_0.anm");
    ASSERT_EQ_INT(s->animation->stream_count, 1);
    ASSERT_EQ_STR(s->animation->streams[0].name, "rabbit_0_0.bba");
    ASSERT_EQ_STR(s->animation->streams[0].file_name, "rabbit_0_0.bba");
    w3dc_package_free(&pkg);
    ASSERT(pkg.shapes == NULL);
    /* With a UTF-8 byte order mark in front. */
    {
        static char bom[sizeof figure2 + 3] = "\xEF\xBB\xBF";
        memcpy(bom + 3, figure2, sizeof figure2);
        ASSERT_EQ_INT(parse(bom, NULL, &pkg, &report), W3DC_PACKAGE_OK);
        ASSERT_EQ_STR(pkg.name, "rabbit");
        w3dc_package_free(&pkg);
    }
    /* One stream: valid under strict too. */
    ASSERT_EQ_INT(parse(figure2, &(struct w3dc_package_options){.strict = 1}, &pkg, &report),
                  W3DC_PACKAGE_OK);
    w3dc_package_free(&pkg);
}

/* The writer's layout, exactly: seed fields in the seed's order, material
 * defaults written out, then the unknown fields in their order. */
TEST(package_write_layout)
{
    static const char in[] =
        "{\"x-tool\": \"w3dc\", \"object\": {\"shapes\": [{\"materials\": [{\"ambient\": 0.5,"
        " \"roughness\": [1, 2]}], \"transform\": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0.1,2,3,1],"
        " \"filename\": \"a/b.s3d\", \"lod\": {\"n\": 1}}], \"name\": \"q\\\"\\u0001\"}}";
    static const char expect[] =
        "{\n"
        "  \"object\": {\n"
        "    \"name\": \"q\\\"\\u0001\",\n"
        "    \"shapes\": [\n"
        "      {\n"
        "        \"filename\": \"a/b.s3d\",\n"
        "        \"transform\": [\n"
        "          1, 0, 0, 0,\n"
        "          0, 1, 0, 0,\n"
        "          0, 0, 1, 0,\n"
        "          0.1, 2, 3, 1\n"
        "        ],\n"
        "        \"materials\": [\n"
        "          {\n"
        "            \"diffuse\": [0.8, 0.8, 0.8],\n"
        "            \"emissive\": [0, 0, 0],\n"
        "            \"specular\": [0, 0, 0],\n"
        "            \"ambient\": 0.5,\n"
        "            \"shininess\": 0.2,\n"
        "            \"transparency\": 0,\n"
        "            \"roughness\": [1,2]\n"
        "          }\n"
        "        ],\n"
        "        \"lod\": {\"n\":1}\n"
        "      }\n"
        "    ]\n"
        "  },\n"
        "  \"x-tool\": \"w3dc\"\n"
        "}\n";
    struct w3dc_package pkg;
    char *text = NULL;
    size_t size = 0;
    ASSERT_EQ_INT(parse(in, NULL, &pkg, NULL), W3DC_PACKAGE_OK);
    ASSERT_EQ_INT(w3dc_package_write(&pkg, &text, &size), W3DC_PACKAGE_OK);
    w3dc_package_free(&pkg);
    ASSERT_EQ_INT(size, strlen(text));
    if (strcmp(text, expect) != 0)
        printf("%s", text);
    ASSERT_EQ_STR(text, expect);
    free(text);
}

/* parse -> write -> parse -> write gives the same text, and the second
 * parse the same values. */
TEST(package_round_trip)
{
    static const char *const inputs[] = {
        figure2,
        "{\"object\": {\"name\": \"\", \"shapes\": [{\"filename\": \"m.s3d\", \"transform\":"
        " [0.1,0.2,0.30000000000000004,0, 0,1,0,0, 0,0,1,0, 1e-300,-2.5,3,1], \"materials\":"
        " [{\"texture\": null, \"diffuse\": [0.1, 0.2, 0.3], \"emissive\": [1, 1, 1],"
        " \"specular\": [0.5, 0.25, 0.125], \"ambient\": 1, \"shininess\": 0,"
        " \"transparency\": 0.75, \"extra\": null}, {}], \"animation\": {\"anm_filename\":"
        " \"s/k.anm\", \"bba_streams\": [{\"name\": \"walk\", \"fileName\": \"w.bba\","
        " \"loop\": true}, {\"name\": \"run\", \"fileName\": \"r.bba\"}], \"fps\": 30}},"
        " {\"filename\": \"n.s3d\", \"transform\": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1],"
        " \"materials\": [{\"texture\": \"t\\u00e9.png\"}, {\"texture\": \"\"}]}],"
        " \"author\": {\"x\": [1, {}]}},"
        " \"v\": 2}",
    };
    for (size_t k = 0; k < sizeof inputs / sizeof *inputs; k++) {
        struct w3dc_package a, b;
        char *t1 = NULL, *t2 = NULL;
        ASSERT_EQ_INT(parse(inputs[k], NULL, &a, NULL), W3DC_PACKAGE_OK);
        ASSERT_EQ_INT(w3dc_package_write(&a, &t1, NULL), W3DC_PACKAGE_OK);
        ASSERT_EQ_INT(parse(t1, NULL, &b, NULL), W3DC_PACKAGE_OK);
        ASSERT_EQ_INT(w3dc_package_write(&b, &t2, NULL), W3DC_PACKAGE_OK);
        ASSERT_EQ_STR(t2, t1);
        ASSERT_EQ_INT(b.shape_count, a.shape_count);
        for (size_t i = 0; i < a.shape_count; i++) {
            ASSERT_MEM_EQ(b.shapes[i].transform, a.shapes[i].transform,
                          sizeof a.shapes[i].transform);
            ASSERT_EQ_INT(b.shapes[i].material_count, a.shapes[i].material_count);
        }
        if (k == 1) {
            ASSERT_NEAR(b.shapes[0].transform[2], 0.30000000000000004, 0);
            ASSERT_NEAR(b.shapes[0].transform[12], 1e-300, 0);
            ASSERT_EQ_INT(b.shapes[0].animation->stream_count, 2);
            ASSERT(b.shapes[0].materials[0].texture == NULL);
            ASSERT_EQ_STR(b.shapes[1].materials[0].texture, "t\xc3\xa9.png");
            /* An empty texture is no texture, as in the seed's template. */
            ASSERT(b.shapes[1].materials[1].texture == NULL);
            ASSERT(strstr(t1, "\"loop\": true") && strstr(t1, "\"fps\": 30") &&
                   strstr(t1, "\"v\": 2") && strstr(t1, "\"author\": {\"x\":[1,{}]}"));
        }
        free(t1);
        free(t2);
        w3dc_package_free(&a);
        w3dc_package_free(&b);
    }
}

/* ---- malformed packages: the first problem, exactly ---- */

#define GOOD_SHAPE                                                                   \
    "\"filename\": \"a.s3d\", \"transform\": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1],"     \
    " \"materials\": [{}]"
#define PKG(shapes) "{\"object\": {\"name\": \"n\", \"shapes\": [" shapes "]}}"
#define SHAPE(fields) "{" GOOD_SHAPE ", " fields "}"
#define ANIM(fields) SHAPE("\"animation\": {\"anm_filename\": \"s.anm\", " fields "}")
/* A shape whose materials are replaced: JSON keeps the first "materials", so
 * these build the shape from scratch. */
#define SHAPE_MAT(mat)                                                                  \
    "{\"filename\": \"a.s3d\", \"transform\": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1],"      \
    " \"materials\": [" mat "]}"

struct bad_case {
    const char *json;
    int strict;
    int result;
    const char *path;
    const char *message;
};

static const struct bad_case bad_cases[] = {
    {"[]", 0, W3DC_PACKAGE_INVALID, "", "expected an object"},
    {"{}", 0, W3DC_PACKAGE_INVALID, "object", "missing (expected an object)"},
    {"{\"object\": 3}", 0, W3DC_PACKAGE_INVALID, "object", "expected an object"},
    {"{\"object\": {\"shapes\": [{" GOOD_SHAPE "}]}}", 0, W3DC_PACKAGE_INVALID, "object.name",
     "missing (expected a string)"},
    {"{\"object\": {\"name\": 5, \"shapes\": [{" GOOD_SHAPE "}]}}", 0, W3DC_PACKAGE_INVALID,
     "object.name", "expected a string"},
    {"{\"object\": {\"name\": \"a\", \"name\": \"b\", \"shapes\": [{" GOOD_SHAPE "}]}}", 0,
     W3DC_PACKAGE_INVALID, "object.name", "given 2 times"},
    {"{\"object\": {\"name\": \"n\"}}", 0, W3DC_PACKAGE_INVALID, "object.shapes",
     "expected at least one shape"},
    {"{\"object\": {\"name\": \"n\", \"shapes\": {}}}", 0, W3DC_PACKAGE_INVALID,
     "object.shapes", "expected an array"},
    {PKG(""), 0, W3DC_PACKAGE_INVALID, "object.shapes", "expected at least one shape"},
    {PKG("1"), 0, W3DC_PACKAGE_INVALID, "object.shapes[0]", "expected an object"},
    {PKG("{\"transform\": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1], \"materials\": [{}]}"), 0,
     W3DC_PACKAGE_INVALID, "object.shapes[0].filename", "missing (expected a string)"},
    {PKG("{\"filename\": 7, \"transform\": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1], \"materials\": [{}]}"),
     0, W3DC_PACKAGE_INVALID, "object.shapes[0].filename", "expected a string"},
    {PKG("{\"filename\": \"a.s3d\", \"materials\": [{}]}"), 0, W3DC_PACKAGE_INVALID,
     "object.shapes[0].transform", "missing (expected an array of 16 numbers)"},
    {PKG("{\"filename\": \"a.s3d\", \"transform\": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0], \"materials\": [{}]}"),
     0, W3DC_PACKAGE_INVALID, "object.shapes[0].transform", "expected an array of 16 numbers"},
    {PKG("{\"filename\": \"a.s3d\", \"transform\": [1,0,0,\"x\",0,1,0,0,0,0,1,0,0,0,0,1], \"materials\": [{}]}"),
     0, W3DC_PACKAGE_INVALID, "object.shapes[0].transform[3]", "expected a number"},
    {PKG("{\"filename\": \"a.s3d\", \"transform\": [1,0,0,0,0,1,0,0,0,0,1,0,1e999,0,0,1], \"materials\": [{}]}"),
     0, W3DC_PACKAGE_INVALID, "object.shapes[0].transform[12]", "expected a finite number"},
    {PKG("{\"filename\": \"a.s3d\", \"transform\": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]}"), 0,
     W3DC_PACKAGE_INVALID, "object.shapes[0].materials", "expected at least one material"},
    {PKG(SHAPE_MAT("")), 0, W3DC_PACKAGE_INVALID, "object.shapes[0].materials",
     "expected at least one material"},
    {PKG(SHAPE_MAT("3")), 0, W3DC_PACKAGE_INVALID, "object.shapes[0].materials[0]",
     "expected an object"},
    {PKG(SHAPE_MAT("{\"texture\": [\"a.png\", \"b.png\"]}")), 0, W3DC_PACKAGE_INVALID,
     "object.shapes[0].materials[0].texture",
     "expected one texture URL (the seed allows one texture per material), got an array"},
    {PKG(SHAPE_MAT("{\"texture\": 5}")), 0, W3DC_PACKAGE_INVALID,
     "object.shapes[0].materials[0].texture", "expected a string"},
    {PKG(SHAPE_MAT("{\"diffuse\": [1, 2]}")), 0, W3DC_PACKAGE_INVALID,
     "object.shapes[0].materials[0].diffuse", "expected an array of 3 numbers"},
    {PKG(SHAPE_MAT("{\"diffuse\": [0.5, 1.5, 0]}")), 0, W3DC_PACKAGE_INVALID,
     "object.shapes[0].materials[0].diffuse[1]", "expected a number in 0..1, got 1.5"},
    {PKG(SHAPE_MAT("{\"ambient\": \"x\"}")), 0, W3DC_PACKAGE_INVALID,
     "object.shapes[0].materials[0].ambient", "expected a number"},
    {PKG(SHAPE_MAT("{\"transparency\": -0.1}")), 0, W3DC_PACKAGE_INVALID,
     "object.shapes[0].materials[0].transparency", "expected a number in 0..1, got -0.1"},
    {PKG(SHAPE_MAT("{\"texture\": \"a\\u0001.png\"}")), 0, W3DC_PACKAGE_INVALID,
     "object.shapes[0].materials[0].texture", "the URL has a control character"},
    {PKG(SHAPE("\"animation\": 3")), 0, W3DC_PACKAGE_INVALID, "object.shapes[0].animation",
     "expected an object"},
    {PKG(SHAPE("\"animation\": {\"bba_streams\": []}")), 0, W3DC_PACKAGE_INVALID,
     "object.shapes[0].animation.anm_filename", "missing (expected a string)"},
    {PKG(ANIM("\"x\": 1")), 0, W3DC_PACKAGE_INVALID, "object.shapes[0].animation.bba_streams",
     "missing (expected an array)"},
    {PKG(ANIM("\"bba_streams\": \"w.bba\"")), 0, W3DC_PACKAGE_INVALID,
     "object.shapes[0].animation.bba_streams", "expected an array"},
    {PKG(ANIM("\"bba_streams\": [{\"fileName\": \"w.bba\"}]")), 0, W3DC_PACKAGE_INVALID,
     "object.shapes[0].animation.bba_streams[0].name", "missing (expected a string)"},
    {PKG(ANIM("\"bba_streams\": [{\"name\": \"w\", \"filename\": \"w.bba\"}]")), 0,
     W3DC_PACKAGE_INVALID, "object.shapes[0].animation.bba_streams[0].fileName",
     "missing (the seed spells it \"fileName\", not \"filename\")"},
    {PKG(ANIM("\"bba_streams\": [{\"name\": \"w\", \"fileName\": \"w.bba\"}, {\"name\": \"r\", "
              "\"fileName\": \"r.bba\"}]")),
     1, W3DC_PACKAGE_INVALID, "object.shapes[0].animation.bba_streams",
     "2 streams: a strict package has one animation stream"},
    {PKG(ANIM("\"bba_streams\": []") ", " ANIM("\"bba_streams\": []")), 0, W3DC_PACKAGE_INVALID,
     "object.shapes[1].animation",
     "a second animated shape: a package has one bone-animated mesh (object.shapes[0] is the first)"},
    {PKG("{\"filename\": \"../a.s3d\", \"transform\": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1], \"materials\": [{}]}"),
     0, W3DC_PACKAGE_INVALID, "object.shapes[0].filename",
     "the URL has a '..' segment (it would leave the package folder)"},
    {PKG("{\"filename\": \"http://e.org/a.s3d\", \"transform\": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1], \"materials\": [{}]}"),
     0, W3DC_PACKAGE_INVALID, "object.shapes[0].filename",
     "the URL has a ':' (a scheme or a drive; URLs are relative to the package)"},
    {PKG("{\"filename\": \"\", \"transform\": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1], \"materials\": [{}]}"),
     0, W3DC_PACKAGE_INVALID, "object.shapes[0].filename", "the URL is empty"},
    {"{\"object\": ", 0, W3DC_PACKAGE_BAD_JSON, "", "JSON syntax error at line 1, column 11"},
    {"{\"object\": {}}\n{}", 0, W3DC_PACKAGE_BAD_JSON, "",
     "text after the JSON value at line 2, column 1"},
    {"{\"a\": [1,]}", 0, W3DC_PACKAGE_BAD_JSON, "", "JSON syntax error at line 1, column 10"},
};

TEST(package_malformed)
{
    static struct w3dc_package_report report;
    for (size_t i = 0; i < sizeof bad_cases / sizeof *bad_cases; i++) {
        const struct bad_case *c = &bad_cases[i];
        struct w3dc_package_options opt = {.strict = c->strict};
        struct w3dc_package pkg;
        int rc = parse(c->json, &opt, &pkg, &report);
        w3dc_package_free(&pkg);
        if (rc != c->result || report.count < 1 || strcmp(report.items[0].path, c->path) ||
            strcmp(report.items[0].message, c->message)) {
            test__fail(__FILE__, __LINE__, "case %zu %s: got %d, %zu problems, \"%s\": \"%s\"",
                       i, c->json, rc, report.count, report.count ? report.items[0].path : "",
                       report.count ? report.items[0].message : "");
            return;
        }
    }
    ASSERT(sizeof bad_cases / sizeof *bad_cases >= 25);
}

/* Every problem is reported, once per path, none below a failed object. */
TEST(package_all_problems)
{
    static struct w3dc_package_report report;
    static const char json[] =
        "{\"object\": {\"shapes\": ["
        "{\"transform\": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1], \"materials\": [{\"ambient\": 2}]},"
        "{\"filename\": \"b.s3d\", \"transform\": 5, \"materials\": [{}, 7]},"
        "\"x\","
        "{\"filename\": \"c\\\\d.s3d\", \"transform\": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1], "
        "\"materials\": [{\"diffuse\": [2, 2, 2]}]}]}}";
    static const char *const expect[][2] = {
        {"object.shapes[1].transform", "expected an array of 16 numbers"},
        {"object.shapes[1].materials[1]", "expected an object"},
        {"object.shapes[2]", "expected an object"},
        {"object.name", "missing (expected a string)"},
        {"object.shapes[0].filename", "missing (expected a string)"},
        {"object.shapes[0].materials[0].ambient", "expected a number in 0..1, got 2"},
        {"object.shapes[3].filename", "the URL has a backslash (the separator is '/')"},
        {"object.shapes[3].materials[0].diffuse[0]", "expected a number in 0..1, got 2"},
        {"object.shapes[3].materials[0].diffuse[1]", "expected a number in 0..1, got 2"},
        {"object.shapes[3].materials[0].diffuse[2]", "expected a number in 0..1, got 2"},
    };
    struct w3dc_package pkg;
    ASSERT_EQ_INT(parse(json, NULL, &pkg, &report), W3DC_PACKAGE_INVALID);
    /* The package is filled as far as it goes. */
    ASSERT_EQ_INT(pkg.shape_count, 4);
    ASSERT_EQ_STR(pkg.shapes[1].filename, "b.s3d");
    w3dc_package_free(&pkg);
    for (size_t i = 0; i < report.count && i < sizeof expect / sizeof *expect; i++) {
        ASSERT_EQ_STR(report.items[i].path, expect[i][0]);
        ASSERT_EQ_STR(report.items[i].message, expect[i][1]);
    }
    ASSERT_EQ_INT(report.count, sizeof expect / sizeof *expect);
}

TEST(package_url_refusals)
{
    static const char *const cases[][2] = {
        {"a.s3d", NULL},
        {"sub/dir/a b.s3d", NULL},
        {"t\xc3\xa9.png", NULL},
        {"..a/b..", NULL},
        {"", "is empty"},
        {"/etc/passwd", "is absolute (URLs are relative to the package)"},
        {"//host/a.s3d", "is absolute (URLs are relative to the package)"},
        {"https://e.org/a.s3d", "has a ':' (a scheme or a drive; URLs are relative to the package)"},
        {"C:a.s3d", "has a ':' (a scheme or a drive; URLs are relative to the package)"},
        {"a\\b.s3d", "has a backslash (the separator is '/')"},
        {"a\tb", "has a control character"},
        {"a\x7f", "has a control character"},
        {"a%2e.s3d", "has a '%', '?' or '#' (the URL must be the file name itself)"},
        {"a.s3d?x=1", "has a '%', '?' or '#' (the URL must be the file name itself)"},
        {"a.s3d#f", "has a '%', '?' or '#' (the URL must be the file name itself)"},
        {"..", "has a '..' segment (it would leave the package folder)"},
        {"a/../../b", "has a '..' segment (it would leave the package folder)"},
        {"./a", "has a '.' segment"},
        {"a//b", "has an empty segment"},
        {"a/", "has an empty segment"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
        const char *got = w3dc_package_url_problem(cases[i][0]);
        if (cases[i][1])
            ASSERT_EQ_STR(got, cases[i][1]);
        else if (got)
            test__fail(__FILE__, __LINE__, "\"%s\" refused: %s", cases[i][0], got);
    }
    ASSERT_EQ_STR(w3dc_package_url_problem(NULL), "is empty");
}

TEST(package_resolve)
{
    char out[16];
    ASSERT_EQ_INT(w3dc_package_resolve("dir", "a/b.s3d", out, sizeof out), W3DC_PACKAGE_OK);
    ASSERT_EQ_STR(out, "dir/a/b.s3d");
    ASSERT_EQ_INT(w3dc_package_resolve("dir/", "b.s3d", out, sizeof out), W3DC_PACKAGE_OK);
    ASSERT_EQ_STR(out, "dir/b.s3d");
    ASSERT_EQ_INT(w3dc_package_resolve("", "b.s3d", out, sizeof out), W3DC_PACKAGE_OK);
    ASSERT_EQ_STR(out, "b.s3d");
    ASSERT_EQ_INT(w3dc_package_resolve(NULL, "b.s3d", out, sizeof out), W3DC_PACKAGE_OK);
    ASSERT_EQ_INT(w3dc_package_resolve("dir", "../b.s3d", out, sizeof out), W3DC_PACKAGE_BAD_URL);
    /* 11 + 1 + 4 = 16 characters do not fit in 16 bytes with the NUL. */
    ASSERT_EQ_INT(w3dc_package_resolve("dir/subdir1", "b.s3", out, sizeof out),
                  W3DC_PACKAGE_TOO_LONG);
    ASSERT_EQ_INT(w3dc_package_resolve("dir/subdir1", "b.s", out, sizeof out), W3DC_PACKAGE_OK);
    ASSERT_EQ_STR(w3dc_package_strerror(W3DC_PACKAGE_BAD_URL),
                  "the URL is not a plain relative file name");
    ASSERT_EQ_STR(w3dc_package_strerror(-1), "unknown result");
}

TEST(package_limits)
{
    static struct w3dc_package_report report;
    struct w3dc_package_options opt = {.max_bytes = 100};
    struct w3dc_package pkg;
    ASSERT_EQ_INT(parse(figure2, &opt, &pkg, &report), W3DC_PACKAGE_TOO_LARGE);
    ASSERT_EQ_INT(pkg.shape_count, 0);
    ASSERT_EQ_STR(report.items[0].message, "618 bytes, over the limit of 100");
    opt = (struct w3dc_package_options){.max_shapes = 1};
    ASSERT_EQ_INT(parse(PKG("{" GOOD_SHAPE "}, {" GOOD_SHAPE "}"), &opt, &pkg, &report),
                  W3DC_PACKAGE_INVALID);
    ASSERT_EQ_INT(pkg.shape_count, 0);
    ASSERT_EQ_INT(report.count, 1);
    ASSERT_EQ_STR(report.items[0].path, "object.shapes");
    ASSERT_EQ_STR(report.items[0].message, "2 items, over the limit of 1");
    w3dc_package_free(&pkg);
    /* More problems than the report holds: all are counted. */
    {
        static char json[8192];
        size_t n = (size_t)snprintf(json, sizeof json, "{\"object\": {\"name\": \"n\", \"shapes\": [");
        for (int i = 0; i < 40; i++)
            n += (size_t)snprintf(json + n, sizeof json - n, "%s1", i ? "," : "");
        snprintf(json + n, sizeof json - n, "]}}");
        ASSERT_EQ_INT(parse(json, NULL, &pkg, &report), W3DC_PACKAGE_INVALID);
        w3dc_package_free(&pkg);
        ASSERT(report.count >= 40);
        ASSERT_EQ_STR(report.items[W3DC_PACKAGE_MAX_PROBLEMS - 1].path, "object.shapes[31]");
    }
}

/* A package built in memory (as `w3dc pack` does) validates and writes. */
TEST(package_validate_built)
{
    static struct w3dc_package_report report;
    struct w3dc_package_material mat = w3dc_package_material_default();
    struct w3dc_package_stream streams[2] = {{"walk", "w.bba", NULL}, {"run", "r/../r.bba", NULL}};
    struct w3dc_package_animation anim = {"s.anm", streams, 2, NULL};
    struct w3dc_package_shape shape = {"m.s3d", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1},
                                       &mat, 1, &anim, NULL};
    struct w3dc_package pkg = {"built", &shape, 1, NULL, NULL};
    struct w3dc_package back;
    char *text;
    report.count = 0;
    ASSERT_EQ_INT(w3dc_package_validate(&pkg, NULL, &report), W3DC_PACKAGE_INVALID);
    ASSERT_EQ_INT(report.count, 1);
    ASSERT_EQ_STR(report.items[0].path, "object.shapes[0].animation.bba_streams[1].fileName");
    streams[1].file_name = "r.bba";
    report.count = 0;
    ASSERT_EQ_INT(w3dc_package_validate(&pkg, NULL, &report), W3DC_PACKAGE_OK);
    ASSERT_EQ_INT(w3dc_package_validate(&pkg, &(struct w3dc_package_options){.strict = 1}, NULL),
                  W3DC_PACKAGE_INVALID);
    ASSERT_EQ_INT(w3dc_package_write(&pkg, &text, NULL), W3DC_PACKAGE_OK);
    ASSERT_EQ_INT(parse(text, NULL, &back, &report), W3DC_PACKAGE_OK);
    free(text);
    ASSERT_EQ_STR(back.shapes[0].animation->streams[1].name, "run");
    ASSERT_NEAR(back.shapes[0].materials[0].diffuse[1], 0.8, 0);
    w3dc_package_free(&back);
}
