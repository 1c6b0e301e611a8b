#include "http.h"

#include <cjson/cJSON.h>
#include <ctype.h>
#include <inttypes.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

const char *w3dc_target_strerror(enum w3dc_target_result r)
{
    static const char *const messages[] = {
#define W3DC_TARGET__MSG(name, status, msg) msg,
        W3DC_TARGET_RESULTS(W3DC_TARGET__MSG)
#undef W3DC_TARGET__MSG
    };
    return (unsigned)r < sizeof messages / sizeof *messages ? messages[r] : "bad target";
}

int w3dc_target_status(enum w3dc_target_result r)
{
    static const int statuses[] = {
#define W3DC_TARGET__STATUS(name, status, msg) status,
        W3DC_TARGET_RESULTS(W3DC_TARGET__STATUS)
#undef W3DC_TARGET__STATUS
    };
    return (unsigned)r < sizeof statuses / sizeof *statuses ? statuses[r] : 400;
}

static int hex_value(int c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    c = tolower(c);
    return c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
}

/* Decodes [s, end) into out (NUL-terminated, room checked by the caller:
 * decoding never grows).  In a path an escaped '/' is refused so that one
 * segment can never become two; in a query '+' is a space. */
static enum w3dc_target_result decode(const char *s, const char *end, char *out,
                                      int in_path)
{
    for (; s < end; s++) {
        int c = (unsigned char)*s;
        int escaped = 0;
        if (c == '%') {
            int hi = end - s > 2 ? hex_value(s[1]) : -1;
            int lo = hi >= 0 ? hex_value(s[2]) : -1;
            if (lo < 0)
                return W3DC_TARGET_BAD_ESCAPE;
            c = hi << 4 | lo;
            s += 2;
            escaped = 1;
        } else if (c == '+' && !in_path) {
            c = ' ';
        }
        if (c < 0x20 || c == 0x7f || c == '\\' || (in_path && escaped && c == '/'))
            return W3DC_TARGET_FORBIDDEN_CHAR;
        *out++ = (char)c;
    }
    *out = '\0';
    return W3DC_TARGET_OK;
}

static enum w3dc_target_result check_segments(const char *path)
{
    for (const char *p = path; *p == '/';) {
        const char *seg = p + 1, *next = strchr(seg, '/');
        size_t n = next ? (size_t)(next - seg) : strlen(seg);
        /* An empty segment is a folder's trailing slash ("/live/") when it
         * is the last, else it is refused. */
        if ((n == 0 && next) || (n == 1 && seg[0] == '.') ||
            (n == 2 && seg[0] == '.' && seg[1] == '.'))
            return W3DC_TARGET_DOT_SEGMENT;
        p = seg + n;
    }
    return W3DC_TARGET_OK;
}

enum w3dc_target_result w3dc_http_parse_target(struct w3dc_request *req,
                                               const char *target)
{
    size_t len = strlen(target);
    if (len >= W3DC_HTTP_MAX_PATH)
        return W3DC_TARGET_TOO_LONG;
    if (target[0] != '/')
        return W3DC_TARGET_NOT_ABSOLUTE;
    const char *q = strchr(target, '?');
    const char *path_end = q ? q : target + len;
    enum w3dc_target_result r = decode(target, path_end, req->path, 1);
    if (r == W3DC_TARGET_OK)
        r = check_segments(req->path);
    if (r != W3DC_TARGET_OK)
        return r;

    req->nargs = 0;
    char *out = req->query;
    for (const char *p = q ? q + 1 : path_end; q && *p;) {
        const char *amp = strchr(p, '&');
        const char *stop = amp ? amp : p + strlen(p);
        if (stop > p) {
            if (req->nargs == W3DC_HTTP_MAX_ARGS)
                return W3DC_TARGET_TOO_MANY_ARGS;
            /* A name and a value take at most the argument's bytes and two
             * NULs (decoding only shrinks): an argument without '=' gains a
             * byte, so many of them could outgrow the buffer. */
            if ((size_t)(req->query + sizeof req->query - out) < (size_t)(stop - p) + 2)
                return W3DC_TARGET_TOO_LONG;
            const char *eq = memchr(p, '=', (size_t)(stop - p));
            char *name = out;
            if ((r = decode(p, eq ? eq : stop, name, 0)) != W3DC_TARGET_OK)
                return r;
            out += strlen(name) + 1;
            char *value = out;
            if ((r = decode(eq ? eq + 1 : stop, stop, value, 0)) != W3DC_TARGET_OK)
                return r;
            out += strlen(value) + 1;
            req->args[req->nargs].name = name;
            req->args[req->nargs].value = value;
            req->nargs++;
        }
        p = amp ? amp + 1 : stop;
    }
    return W3DC_TARGET_OK;
}

const char *w3dc_request_arg(const struct w3dc_request *req, const char *name)
{
    for (size_t i = 0; i < req->nargs; i++)
        if (strcmp(req->args[i].name, name) == 0)
            return req->args[i].value;
    return NULL;
}

/* The methods in the order Allow lists them. */
static const struct { const char *name; enum w3dc_method m; } methods[] = {
    {"GET", W3DC_METHOD_GET},       {"HEAD", W3DC_METHOD_HEAD},
    {"POST", W3DC_METHOD_POST},     {"DELETE", W3DC_METHOD_DELETE},
    {"OPTIONS", W3DC_METHOD_OPTIONS},
};

enum w3dc_method w3dc_http_method(const char *name)
{
    for (size_t i = 0; i < sizeof methods / sizeof *methods; i++)
        if (strcmp(name, methods[i].name) == 0)
            return methods[i].m;
    return W3DC_METHOD_OTHER;
}

void w3dc_http_methods(unsigned set, char *out, size_t size)
{
    size_t n = 0;
    out[0] = '\0';
    for (size_t i = 0; i < sizeof methods / sizeof *methods; i++)
        if (set & methods[i].m && n < size)
            n += (size_t)snprintf(out + n, size - n, "%s%s", n ? ", " : "", methods[i].name);
}

void w3dc_reply_init(struct w3dc_reply *r)
{
    memset(r, 0, offsetof(struct w3dc_reply, storage));
    r->fd = -1;
}

void w3dc_reply_release(struct w3dc_reply *r)
{
    w3dc_buf_unref(r->buf);
    r->buf = NULL;
    if (r->producer.free)
        r->producer.free(r->producer.arg);
    r->producer = (struct w3dc_producer){0};
    if (r->fd >= 0)
        close(r->fd);
    r->fd = -1;
    r->body = W3DC_BODY_NONE;
}

/* The value of fmt when it is a constant or "%s", else NULL: most headers
 * are one of these, which a copy formats in a tenth of vsnprintf's time. */
static const char *verbatim(const char *fmt, va_list ap)
{
    if (strcmp(fmt, "%s") == 0)
        return va_arg(ap, const char *);
    return strchr(fmt, '%') ? NULL : fmt;
}

int w3dc_reply_header(struct w3dc_reply *r, const char *name, const char *fmt, ...)
{
    if (r->nheaders == W3DC_REPLY_MAX_HEADERS)
        return -1;
    size_t room = sizeof r->storage - r->used;
    va_list ap;
    va_start(ap, fmt);
    const char *value = verbatim(fmt, ap);
    va_end(ap);
    int n = -1;
    if (value && strlen(value) < room) {
        n = (int)strlen(value);
        memcpy(r->storage + r->used, value, (size_t)n + 1);
    } else if (!value) {
        va_start(ap, fmt);
        n = vsnprintf(r->storage + r->used, room, fmt, ap);
        va_end(ap);
    }
    if (n < 0 || (size_t)n >= room)
        return -1;
    r->headers[r->nheaders].name = name;
    r->headers[r->nheaders].value = r->storage + r->used;
    r->nheaders++;
    r->used += (size_t)n + 1;
    return 0;
}

enum w3dc_outcome w3dc_reply_no_store(struct w3dc_reply *r)
{
    if (w3dc_reply_header(r, "Cache-Control", "no-store"))
        return w3dc_reply_error(r, 500, "internal error (reply headers)");
    return W3DC_DONE;
}

const char *w3dc_reply_get(const struct w3dc_reply *r, const char *name)
{
    for (size_t i = 0; i < r->nheaders; i++)
        if (strcasecmp(r->headers[i].name, name) == 0)
            return r->headers[i].value;
    return NULL;
}

enum w3dc_outcome w3dc_reply_buf(struct w3dc_reply *r, int status, const char *type,
                                 struct w3dc_buf *b)
{
    w3dc_reply_release(r);
    r->status = status;
    r->body = W3DC_BODY_BUF;
    r->buf = w3dc_buf_ref(b);
    r->offset = 0;
    r->length = b->size;
    if (type)
        w3dc_reply_header(r, "Content-Type", "%s", type);
    return W3DC_DONE;
}

/* The length of the well-formed UTF-8 sequence at s (RFC 3629 §4: no
 * overlong forms, no surrogates, nothing past U+10FFFF), or 0. */
static size_t utf8_length(const unsigned char *s)
{
    unsigned char c = s[0];
    size_t n = c < 0x80 ? 1 : c >= 0xc2 && c <= 0xdf ? 2 : c >= 0xe0 && c <= 0xef ? 3
             : c >= 0xf0 && c <= 0xf4 ? 4 : 0;
    unsigned char lo = c == 0xe0 ? 0xa0 : c == 0xf0 ? 0x90 : 0x80;
    unsigned char hi = c == 0xed ? 0x9f : c == 0xf4 ? 0x8f : 0xbf;
    for (size_t i = 1; i < n; i++, lo = 0x80, hi = 0xbf)
        if (s[i] < lo || s[i] > hi)
            return 0;  /* also stops at the NUL */
    return n;
}

/* s with each byte that is not part of well-formed UTF-8 (a client's
 * target echoed in a message, a message cut mid-sequence) replaced by
 * U+FFFD, so that a JSON body made of it is always valid (RFC 8259 §8.1). */
static void utf8_sanitize(char *out, size_t room, const char *s)
{
    size_t n = 0;
    while (*s && n + 4 < room) {
        size_t len = utf8_length((const unsigned char *)s);
        if (len) {
            memcpy(out + n, s, len);
            s += len;
            n += len;
        } else {
            memcpy(out + n, "\xef\xbf\xbd", 3);
            s++;
            n += 3;
        }
    }
    out[n] = '\0';
}

int w3dc_http_secret_equal(const char *given, const char *secret)
{
    /* Time depends on the given length only: every given byte is compared
     * (with the secret's bytes repeated), and a length mismatch is one
     * more difference, not an early return. */
    size_t n = strlen(secret), k = strlen(given);
    unsigned diff = (unsigned)(k != n) | (unsigned)(n == 0);
    for (size_t i = 0; i < k; i++)
        diff |= (unsigned char)given[i] ^ (unsigned char)secret[n ? i % n : 0];
    return diff == 0;
}

struct w3dc_buf *w3dc_json_buf(cJSON *doc)
{
    char *text = doc ? cJSON_PrintUnformatted(doc) : NULL;
    cJSON_Delete(doc);
    if (!text)
        return NULL;
    size_t n = strlen(text);
    text[n] = '\n';  /* replaces the NUL: the buffer is not a C string */
    struct w3dc_buf *b = w3dc_buf_copy(text, n + 1);
    free(text);
    return b;
}

/* The reply made anew: no body, no header. */
static void reply_reset(struct w3dc_reply *r, int status)
{
    w3dc_reply_release(r);
    r->nheaders = r->used = 0;
    r->push = 0;
    r->status = status;
}

enum w3dc_outcome w3dc_reply_json(struct w3dc_reply *r, int status, cJSON *doc)
{
    struct w3dc_buf *b = w3dc_json_buf(doc);
    if (!b)
        return w3dc_reply_error(r, 503, "server out of memory");
    reply_reset(r, status);
    w3dc_reply_buf(r, status, "application/json", b);
    w3dc_buf_unref(b);
    return W3DC_DONE;
}

enum w3dc_outcome w3dc_reply_error(struct w3dc_reply *r, int status, const char *fmt, ...)
{
    char raw[512], message[3 * sizeof raw];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(raw, sizeof raw, fmt, ap);
    va_end(ap);
    utf8_sanitize(message, sizeof message, raw);
    cJSON *doc = cJSON_CreateObject(), *error = cJSON_AddObjectToObject(doc, "error");
    cJSON_AddNumberToObject(error, "status", status);
    cJSON_AddStringToObject(error, "message", message);
    struct w3dc_buf *b = error ? w3dc_json_buf(doc) : (cJSON_Delete(doc), NULL);
    reply_reset(r, status);  /* an error replaces whatever was begun */
    if (b) {  /* out of memory: the status alone */
        w3dc_reply_buf(r, status, "application/json", b);
        w3dc_buf_unref(b);
    }
    return W3DC_DONE;
}

int w3dc_http_parse_range(const char *header, uint64_t size, uint64_t *first,
                          uint64_t *length)
{
    if (!header || strncasecmp(header, "bytes=", 6) != 0)
        return -1;
    const char *p = header + 6;
    while (*p == ' ')
        p++;
    if (strchr(p, ','))
        return -1;  /* several ranges: nginx serves the whole entity */
    int suffix = *p == '-';
    uint64_t a = 0, b = UINT64_MAX;
    char *end;
    if (!suffix) {
        if (!isdigit((unsigned char)*p))
            return -1;
        a = strtoull(p, &end, 10);
        if (*end != '-')
            return -1;
        p = end;
    }
    p++;
    if (isdigit((unsigned char)*p)) {
        b = strtoull(p, &end, 10);
        p = end;
    } else if (suffix) {
        return -1;
    }
    while (*p == ' ')
        p++;
    if (*p)
        return -1;
    if (suffix) {  /* the last b bytes */
        if (b == 0 || size == 0)
            return 0;
        *first = b >= size ? 0 : size - b;
        *length = size - *first;
        return 1;
    }
    if (b < a)
        return -1;
    if (a >= size)
        return 0;
    if (b >= size)
        b = size - 1;
    *first = a;
    *length = b - a + 1;
    return 1;
}

int w3dc_http_etag_match(const char *header, const char *etag)
{
    if (!header)
        return 0;
    /* etag is quoted; compare the opaque part, ignoring W/ (weak match). */
    size_t n = strlen(etag);
    for (const char *p = header; *p;) {
        while (*p == ' ' || *p == ',')
            p++;
        if (*p == '*')
            return 1;
        if (strncmp(p, "W/", 2) == 0)
            p += 2;
        if (strncmp(p, etag, n) == 0 && (p[n] == '\0' || p[n] == ',' || p[n] == ' '))
            return 1;
        while (*p && *p != ',')
            p++;
    }
    return 0;
}

int w3dc_http_accepts_gzip(const char *header)
{
    for (const char *p = header; p && *p;) {
        while (*p == ' ' || *p == ',')
            p++;
        size_t n = strcspn(p, ",;");
        int is_gzip = (n == 4 && strncasecmp(p, "gzip", 4) == 0) ||
                      (n == 6 && strncasecmp(p, "x-gzip", 6) == 0);
        const char *params = p + n, *stop = params + strcspn(params, ",");
        if (is_gzip) {
            const char *qv = strstr(params, "q=");
            /* q=0, q=0.0, q=0.000 refuse it. */
            if (qv && qv < stop && strtod(qv + 2, NULL) <= 0.0)
                return 0;
            return 1;
        }
        p = stop;
    }
    return 0;
}

void w3dc_http_date(time_t t, char *out, size_t size)
{
    /* Each thread's last date: a file's Last-Modified, asked per request,
     * costs a copy instead of gmtime_r and strftime. */
    static _Thread_local time_t last = (time_t)-1;
    static _Thread_local char text[40];
    if (t != last) {
        struct tm tm;
        gmtime_r(&t, &tm);
        strftime(text, sizeof text, "%a, %d %b %Y %H:%M:%S GMT", &tm);
        last = t;
    }
    size_t n = strlen(text) < size ? strlen(text) : size - 1;
    memcpy(out, text, n);
    out[n] = '\0';
}

/* The last second an IMF-fixdate can name: its year has four digits. */
#define LAST_HTTP_DATE ((time_t)253402300799)  /* 9999-12-31 23:59:59 UTC */

time_t w3dc_http_parse_date(const char *s)
{
    struct tm tm = {0};
    const char *end = s ? strptime(s, "%a, %d %b %Y %H:%M:%S GMT", &tm) : NULL;
    time_t t;
    if (!end || *end)
        return (time_t)-1;
    /* A leap second (":60": IMF-fixdate is RFC 5322 §3.3's) is the next
     * second, which after the last one is no date at all. */
    t = timegm(&tm);
    return t > LAST_HTTP_DATE ? (time_t)-1 : t;
}

const char *w3dc_http_mime(const char *name)
{
    static const struct { const char *ext, *type; } table[] = {
        {"html", "text/html; charset=utf-8"},
        {"js", "text/javascript; charset=utf-8"},
        {"mjs", "text/javascript; charset=utf-8"},
        {"css", "text/css; charset=utf-8"},
        {"json", "application/json"},
        {"txt", "text/plain; charset=utf-8"},
        {"md", "text/plain; charset=utf-8"},
        {"png", "image/png"},
        {"jpg", "image/jpeg"},
        {"jpeg", "image/jpeg"},
        {"gif", "image/gif"},
        {"webp", "image/webp"},
        {"svg", "image/svg+xml"},
        {"ico", "image/x-icon"},
        {"wasm", "application/wasm"},
        /* Our streams have no registered type; octet-stream is what nginx's
         * mime.types gives them too. */
        {"s3d", "application/octet-stream"},
        {"anm", "application/octet-stream"},
        {"bba", "application/octet-stream"},
    };
    const char *dot = strrchr(name, '.');
    if (dot && !strchr(dot, '/'))
        for (size_t i = 0; i < sizeof table / sizeof *table; i++)
            if (strcasecmp(dot + 1, table[i].ext) == 0)
                return table[i].type;
    return "application/octet-stream";
}

int w3dc_http_content_named(const char *path)
{
    const char *base = strrchr(path, '/'), *ext = strrchr(path, '.');
    base = base ? base + 1 : path;
    if (!ext || ext - base < 1 + W3DC_HTTP_NAME_HASH + 1 || ext[-W3DC_HTTP_NAME_HASH - 1] != '.')
        return 0;
    for (const char *h = ext - W3DC_HTTP_NAME_HASH; h < ext; h++)
        if (!isxdigit((unsigned char)*h))
            return 0;
    return 1;
}

void w3dc_http_etag(char *out, size_t size, uint64_t hash, uint64_t length,
                    const char *variant)
{
    snprintf(out, size, "\"%016" PRIx64 "-%" PRIx64 "%s%s\"", hash, length,
             *variant ? "-" : "", variant);
}

/* The gzip variant's ETag: the identity's with "-gz" before the quote. */
static void gzip_etag(char *out, size_t size, const char *etag)
{
    snprintf(out, size, "%.*s-gz\"", (int)strlen(etag) - 1, etag);
}

/* Opens e->path when the body needs it and checks that the file is still
 * the one the catalog described (a replaced file is served only after the
 * catalog has seen it, so that the ETag never lies). */
static int open_entity(struct w3dc_entity *e)
{
    if (e->fd >= 0 || !e->path)
        return 0;
    struct stat st;
    int fd = w3dc_open_regular(e->path, &st);
    if (fd < 0 || (uint64_t)st.st_size != e->size || st.st_mtime != e->mtime) {
        if (fd >= 0)
            close(fd);
        return -1;
    }
    e->fd = fd;
    return 0;
}

enum w3dc_outcome w3dc_http_serve(const struct w3dc_request *req, struct w3dc_entity *e,
                                  struct w3dc_reply *r)
{
    char etag_gz[sizeof e->etag + 4];
    int gz = e->gzip && !req->range && w3dc_http_accepts_gzip(req->accept_encoding);
    const char *etag = e->etag;
    if (gz) {
        gzip_etag(etag_gz, sizeof etag_gz, e->etag);
        etag = etag_gz;
    }
    uint64_t size = gz ? e->gzip->size : e->size;

    int status = 200;
    uint64_t first = 0, length = size;
    if (req->if_none_match) {
        if (w3dc_http_etag_match(req->if_none_match, etag))
            status = 304;
    } else if (req->if_modified_since) {
        time_t since = w3dc_http_parse_date(req->if_modified_since);
        if (since != (time_t)-1 && e->mtime <= since)
            status = 304;
    }
    /* If-Range: the range applies only while the client's validator is
     * current (an ETag, strong comparison, or the exact date). */
    int range_applies = status == 200 && req->range &&
                        (!req->if_range ||
                         (req->if_range[0] == '"' ? strcmp(req->if_range, etag) == 0
                                                  : w3dc_http_parse_date(req->if_range) == e->mtime));
    if (range_applies) {
        int rc = w3dc_http_parse_range(req->range, size, &first, &length);
        if (rc == 0) {
            if (e->fd >= 0)
                close(e->fd);
            e->fd = -1;
            w3dc_reply_error(r, 416, "range not satisfiable (the entity has %" PRIu64 " bytes)", size);
            w3dc_reply_header(r, "Content-Range", "bytes */%" PRIu64, size);
            return W3DC_DONE;
        }
        if (rc == 1)
            status = 206;
    }
    if (status != 304 && open_entity(e) != 0)
        return w3dc_reply_error(r, 503, "the file is being replaced; retry");

    char date[40];
    w3dc_http_date(e->mtime, date, sizeof date);
    reply_reset(r, status);  /* the reply is made here from scratch */
    int bad = w3dc_reply_header(r, "Content-Type", "%s", e->type) |
              w3dc_reply_header(r, "ETag", "%s", etag) |
              w3dc_reply_header(r, "Last-Modified", "%s", date);
    if (e->cache_control)
        bad |= w3dc_reply_header(r, "Cache-Control", "%s", e->cache_control);
    if (e->gzip || e->stream)
        bad |= w3dc_reply_header(r, "Vary", "Accept-Encoding");
    if (gz)
        bad |= w3dc_reply_header(r, "Content-Encoding", "gzip");
    bad |= w3dc_reply_header(r, "Accept-Ranges", "bytes");
    if (status == 206)
        bad |= w3dc_reply_header(r, "Content-Range", "bytes %" PRIu64 "-%" PRIu64 "/%" PRIu64,
                                 first, first + length - 1, size);
    if (!bad && status == 304) {
        r->body = W3DC_BODY_NONE;
    } else if (!bad && e->fd >= 0) {
        r->body = W3DC_BODY_FD;
        r->fd = e->fd;
        e->fd = -1;
    } else if (!bad && e->stream) {
        r->body = W3DC_BODY_PRODUCED;
        bad = w3dc_stream_producer(e->stream, first, &r->producer);
    } else if (!bad) {
        r->body = W3DC_BODY_BUF;
        r->buf = w3dc_buf_ref(gz ? e->gzip : e->buf);
    }
    if (e->fd >= 0)  /* a 304's, or the headers failed */
        close(e->fd);
    e->fd = -1;
    if (bad)
        return w3dc_reply_error(r, 500, "internal error (reply headers)");
    r->offset = first;
    r->length = length;
    return W3DC_DONE;
}
