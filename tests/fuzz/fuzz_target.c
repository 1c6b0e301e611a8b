/* Fuzz target of the request-target parser (server/http.h) and of the URL
 * rules of packages (decoders/package.h): the two gates between a string
 * from the network or from a package and a file name.
 *
 * Properties, on any input:
 * - a target that parses gives a path that starts with '/', has no empty
 *   segment but a trailing slash, no "." or ".." segment, no backslash and
 *   no control character, and whose decoded query (names and values,
 *   NUL-separated) fits req->query;
 * - w3dc_package_resolve refuses exactly the URLs that
 *   w3dc_package_url_problem refuses, and joins the others as "dir/url";
 * - a URL the rules accept is also a path the target parser accepts as
 *   "/dir/url", to the same bytes: what a package may name, the server
 *   can serve. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "http.h"
#include "package.h"

/* Empty segments but the last (a folder's trailing slash, "/live/"), "."
 * and "..". */
static int has_bad_segment(const char *path)
{
    for (const char *p = path; *p;) {
        const char *seg = p + 1, *next = strchr(seg, '/');
        size_t n = next ? (size_t)(next - seg) : strlen(seg);
        if ((n == 0 && next) || (n == 1 && seg[0] == '.') || (n == 2 && memcmp(seg, "..", 2) == 0))
            return 1;
        p = seg + n;
    }
    return 0;
}

static void check_target(const char *target)
{
    /* The parser writes into the struct it is given: poison it so that a
     * field the parse forgets to set shows up. */
    static struct w3dc_request req;
    memset(&req, 0xa5, sizeof req);
    if (w3dc_http_parse_target(&req, target) != W3DC_TARGET_OK)
        return;
    size_t len = strnlen(req.path, sizeof req.path);
    if (len == sizeof req.path || req.path[0] != '/' || has_bad_segment(req.path))
        abort();
    for (size_t i = 0; i < len; i++)
        if ((unsigned char)req.path[i] < 0x20 || req.path[i] == 0x7f || req.path[i] == '\\')
            abort();
    if (req.nargs > W3DC_HTTP_MAX_ARGS)
        abort();
    /* Every argument lies inside req.query, its NUL included: a decoded
     * query that outgrows the array has written over the fields after it. */
    const char *lo = req.query, *hi = req.query + sizeof req.query;
    for (size_t i = 0; i < req.nargs; i++) {
        const char *s[2] = {req.args[i].name, req.args[i].value};
        for (int k = 0; k < 2; k++)
            if (s[k] < lo || s[k] >= hi || !memchr(s[k], 0, (size_t)(hi - s[k])))
                abort();
    }
}

static void check_url(const char *url)
{
    char out[W3DC_HTTP_MAX_PATH + 8];
    const char *why = w3dc_package_url_problem(url);
    int rc = w3dc_package_resolve("dir", url, out, sizeof out);
    if ((why != NULL) != (rc == W3DC_PACKAGE_BAD_URL))
        abort();
    if (rc != W3DC_PACKAGE_OK)
        return;
    if (strncmp(out, "dir/", 4) != 0 || strcmp(out + 4, url) != 0)
        abort();
    /* Accepted URLs have no '%', '?', '#' nor dot segments, so the target
     * "/dir/url" decodes to itself. */
    static struct w3dc_request req;
    char target[sizeof out + 1];
    target[0] = '/';
    memcpy(target + 1, out, strlen(out) + 1);
    if (strlen(target) < W3DC_HTTP_MAX_PATH &&
        (w3dc_http_parse_target(&req, target) != W3DC_TARGET_OK || strcmp(req.path, target) != 0))
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    /* Twice the target limit: long inputs must meet the 414 refusal. */
    char text[2 * W3DC_HTTP_MAX_PATH];
    if (size >= sizeof text)
        return 0;
    memcpy(text, data, size);
    text[size] = '\0';
    check_target(text);
    check_url(text);
    return 0;
}
