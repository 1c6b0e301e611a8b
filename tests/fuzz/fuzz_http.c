/* Fuzz target of the header parsers of conditional and range requests
 * (server/http.h): Range, If-None-Match and the HTTP dates of
 * If-Modified-Since / If-Range.  The input is split at its first '\n'
 * into a header value and an argument (the entity's ETag; its first 8
 * bytes as the entity's size).
 *
 * Properties:
 * - a satisfiable range is a non-empty slice inside the entity, and the
 *   canonical "bytes=first-last" of that slice parses to the same slice;
 * - an ETag matches a list that is exactly itself, its weak form, or a
 *   list that names it after the header's own entries;
 * - a date that parses formats back to a text that parses to the same
 *   time, and every time our formatter writes parses back to itself;
 * - an error reply whose message is the header value (a client's bytes
 *   echoed) is JSON and well-formed UTF-8 (iconv is the judge). */
#include <cjson/cJSON.h>
#include <iconv.h>
#include <inttypes.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "http.h"

static void check_range(const char *header, uint64_t size)
{
    uint64_t first = 0, length = 0, f2 = 0, l2 = 0;
    int rc = w3dc_http_parse_range(header, size, &first, &length);
    if (rc < -1 || rc > 1)
        abort();
    if (rc != 1)
        return;
    if (length == 0 || first >= size || length > size - first)
        abort();
    char canon[64];
    snprintf(canon, sizeof canon, "bytes=%" PRIu64 "-%" PRIu64, first, first + length - 1);
    if (w3dc_http_parse_range(canon, size, &f2, &l2) != 1 || f2 != first || l2 != length)
        abort();
}

static void check_etag(const char *header, const char *etag)
{
    size_t n = strlen(etag);
    /* An ETag as the server makes it: quoted, no separator inside. */
    if (n < 2 || n > 64 || etag[0] != '"' || etag[n - 1] != '"' || strpbrk(etag + 1, "\", ") != etag + n - 1)
        return;
    char list[1200]; /* "W/" or a header under 128 bytes, ", ", an ETag of 64 */
    if (!w3dc_http_etag_match(etag, etag))
        abort();
    snprintf(list, sizeof list, "W/%s", etag);
    if (!w3dc_http_etag_match(list, etag))
        abort();
    if (strlen(header) < 128 && !strchr(header, '"')) {
        /* Unquoted junk before the ETag must not hide it. */
        snprintf(list, sizeof list, "%s, %s", header, etag);
        if (!w3dc_http_etag_match(list, etag))
            abort();
    }
    (void)w3dc_http_etag_match(header, etag);
}

static void check_date(const char *s, uint64_t bits)
{
    char text[64];
    time_t t = w3dc_http_parse_date(s);
    if (t != (time_t)-1) {
        w3dc_http_date(t, text, sizeof text);
        if (w3dc_http_parse_date(text) != t)
            abort();
    }
    /* Any time from 1970 to 9999 (IMF-fixdate has four year digits). */
    t = (time_t)(bits % UINT64_C(253402300800));
    w3dc_http_date(t, text, sizeof text);
    if (w3dc_http_parse_date(text) != t)
        abort();
}

static void check_error_json(const char *message)
{
    struct w3dc_reply r;
    w3dc_reply_init(&r);
    w3dc_reply_error(&r, 400, "%s", message);
    if (!r.buf)
        abort();
    char copy[4096], out[4096], *in = copy, *o = out;
    size_t left = r.length, room = sizeof out;
    if (left > sizeof copy)
        abort();
    memcpy(copy, r.buf->data, left);
    iconv_t cd = iconv_open("UTF-8", "UTF-8");
    if (cd == (iconv_t)-1 || iconv(cd, &in, &left, &o, &room) == (size_t)-1)
        abort();
    iconv_close(cd);
    cJSON *doc = cJSON_ParseWithLength((const char *)r.buf->data, r.length);
    if (!cJSON_IsString(cJSON_GetObjectItem(cJSON_GetObjectItem(doc, "error"), "message")))
        abort();
    cJSON_Delete(doc);
    w3dc_reply_release(&r);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char text[1024];
    if (size >= sizeof text)
        return 0;
    memcpy(text, data, size);
    text[size] = '\0';
    char *arg = strchr(text, '\n');
    if (arg)
        *arg++ = '\0';
    else
        arg = text + strlen(text);
    uint64_t bits = 0;
    memcpy(&bits, arg, strnlen(arg, sizeof bits));
    check_range(text, bits);
    check_etag(text, arg);
    check_date(text, bits);
    check_error_json(text);
    return 0;
}
