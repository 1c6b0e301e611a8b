/* HTTP semantics of w3dc, apart from any socket code: the request and the
 * reply as plain structs, the request target parser, conditional requests,
 * byte ranges, content negotiation of the gzip variant, dates and the MIME
 * table.  The rules are those of nginx's static module (DESIGN.md §5):
 * strong ETags, If-None-Match before If-Modified-Since, one range or the
 * whole entity, 416 with `Content-Range: bytes * /size`.
 *
 * The loop (loop.c) fills a w3dc_request from libmicrohttpd and turns the
 * w3dc_reply into a response; everything here is pure and unit tested.
 * Every layer of the server that makes replies says what came of it with
 * the one enum w3dc_outcome; the HTTP status is the reply's.
 * Safe on untrusted input: every parser bounds its input and refuses what
 * it does not understand. */
#ifndef W3DC_HTTP_H
#define W3DC_HTTP_H

#include <stddef.h>
#include <stdint.h>
#include <time.h>

#include "buf.h"
#include "stream.h"

/* What making a reply came to, in every layer of the server. */
enum w3dc_outcome {
    W3DC_DONE,     /* the reply is made (its status is r->status) */
    W3DC_PENDING,  /* a waiter is registered: answer the request again when it wakes */
    W3DC_BODY,     /* the route takes a body of at most req->body_limit bytes: read
                    * it, then answer the request again */
    W3DC_FOUND,    /* a look-up found what it was asked for; no reply made */
    W3DC_ABSENT,   /* a look-up found nothing yet: a job has to make it; no reply made */
};

/* The methods, as bits so that a route can list the ones it takes. */
enum w3dc_method {
    W3DC_METHOD_GET = 1,
    W3DC_METHOD_HEAD = 2,
    W3DC_METHOD_OPTIONS = 4,
    W3DC_METHOD_POST = 8,
    W3DC_METHOD_DELETE = 16,
    W3DC_METHOD_OTHER = 32,
};
/* The method of its name (W3DC_METHOD_OTHER for any other). */
enum w3dc_method w3dc_http_method(const char *name);
/* "GET, HEAD, OPTIONS" for a set of methods, into out. */
void w3dc_http_methods(unsigned set, char *out, size_t size);

#define W3DC_HTTP_MAX_ARGS 16
#define W3DC_HTTP_MAX_PATH 1024 /* longer targets are refused with 414 */

/* A parsed request.  Strings point into `storage` or into the caller's
 * header strings; a header the client did not send is NULL. */
struct w3dc_request {
    enum w3dc_method method;
    const char *method_name;
    /* Why the loop refused the request's framing (no Host or two, a length
     * told twice, a transfer coding other than chunked, headers over the
     * limit...), or NULL: the site answers refusal_status with it, first
     * thing, and closes the connection. */
    const char *refusal;
    int refusal_status;
    size_t nargs;
    struct { char *name, *value; } args[W3DC_HTTP_MAX_ARGS];
    const char *if_none_match, *if_modified_since, *if_range;
    const char *range, *accept_encoding, *origin, *authorization;
    /* The body, which the loop reads only for a route that asked for it
     * (W3DC_BODY) and only up to the limit it gave. */
    int body_read;                /* 0 while only the headers are in */
    size_t body_limit;            /* set by the route with W3DC_BODY */
    int body_over;                /* the client sent more than body_limit */
    const unsigned char *body;
    size_t body_size;
    /* Last, so that a new request need not clear them: the parser writes
     * them whole. */
    char path[W3DC_HTTP_MAX_PATH];  /* percent-decoded, checked */
    char query[W3DC_HTTP_MAX_PATH]; /* decoded names and values, NUL-separated */
};

/* Why a request target is refused (then the reply is 400 or 414). */
#define W3DC_TARGET_RESULTS(X)                                  \
    X(OK, 200, "ok")                                            \
    X(TOO_LONG, 414, "request target too long")                 \
    X(NOT_ABSOLUTE, 400, "request target is not an absolute path") \
    X(BAD_ESCAPE, 400, "bad percent escape in the path")        \
    X(FORBIDDEN_CHAR, 400, "path has a NUL, a backslash or an escaped slash") \
    X(DOT_SEGMENT, 400, "path has a '.' or '..' segment or an empty segment") \
    X(TOO_MANY_ARGS, 400, "too many query arguments")

enum w3dc_target_result {
#define W3DC_TARGET__ENUM(name, status, msg) W3DC_TARGET_##name,
    W3DC_TARGET_RESULTS(W3DC_TARGET__ENUM)
#undef W3DC_TARGET__ENUM
};
const char *w3dc_target_strerror(enum w3dc_target_result r);
int w3dc_target_status(enum w3dc_target_result r);

/* Parses a raw request target ("/objects/a/b.s3d?repr=decoded") into
 * req->path and req->args.  The path is percent-decoded; an escaped '/',
 * '\\' or NUL, any backslash, and "." / ".." / empty segments are refused,
 * so a path that parses names at most one file under a folder.  A path
 * may end in '/' (a folder: "/", "/live/"). */
enum w3dc_target_result w3dc_http_parse_target(struct w3dc_request *req,
                                               const char *target);
/* The value of query argument name, or NULL. */
const char *w3dc_request_arg(const struct w3dc_request *req, const char *name);

/* What a reply's body is. */
enum w3dc_body { W3DC_BODY_NONE, W3DC_BODY_BUF, W3DC_BODY_FD, W3DC_BODY_PRODUCED };

#define W3DC_REPLY_MAX_HEADERS 16
#define W3DC_REPLY_HEADER_BYTES 1536

/* A reply: status, headers and a body that is a shared buffer slice, a
 * file slice (sent with sendfile) or made while it is sent (a producer).
 * The reply owns one reference of buf, the producer and the descriptor fd;
 * w3dc_reply_release gives them back. */
struct w3dc_reply {
    int status;
    enum w3dc_body body;
    struct w3dc_buf *buf;
    struct w3dc_producer producer;
    int fd;
    uint64_t offset, length;  /* the slice of buf or of the file; a produced
                               * body may be of W3DC_LENGTH_UNKNOWN */
    int push;  /* each part leaves as soon as it is made (a live stream) */
    size_t nheaders;
    struct { const char *name, *value; } headers[W3DC_REPLY_MAX_HEADERS];
    size_t used;
    char storage[W3DC_REPLY_HEADER_BYTES];
};

void w3dc_reply_init(struct w3dc_reply *r);
void w3dc_reply_release(struct w3dc_reply *r);
/* Adds a header (value formatted); returns -1 when the reply has no room
 * left, which a caller treats as an internal error. */
int w3dc_reply_header(struct w3dc_reply *r, const char *name, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* Adds "Cache-Control: no-store" (an answer of the moment): W3DC_DONE, or
 * a 500 reply when the reply has no room left. */
enum w3dc_outcome w3dc_reply_no_store(struct w3dc_reply *r);
/* The value of a header already added, or NULL. */
const char *w3dc_reply_get(const struct w3dc_reply *r, const char *name);
/* Sets status and a JSON error body {"error": {"status", "message"}},
 * replacing whatever the reply had.  The message is for the client: no
 * paths, no internals.  Returns W3DC_DONE. */
enum w3dc_outcome w3dc_reply_error(struct w3dc_reply *r, int status, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* Sets status and body to a whole buffer (one more reference taken). */
enum w3dc_outcome w3dc_reply_buf(struct w3dc_reply *r, int status, const char *type,
                                 struct w3dc_buf *b);
/* Sets status and a JSON body: doc's text (doc is freed; NULL or out of
 * memory is a 503). */
struct cJSON;
enum w3dc_outcome w3dc_reply_json(struct w3dc_reply *r, int status, struct cJSON *doc);
/* The unformatted text of doc and a newline as a buffer (doc is freed);
 * NULL when doc is NULL or memory is out. */
struct w3dc_buf *w3dc_json_buf(struct cJSON *doc);

/* An entity to serve: one representation with its validators.  Exactly one
 * of buf, stream and path is set (stream: its body is stream's buffer); gzip is the optional precompressed
 * variant of buf, with its own strong ETag (etag with "-gz" before the
 * closing quote).  A stream is a decoded form still being made: it has no
 * gzip variant yet, but will have (so it varies on Accept-Encoding). */
struct w3dc_entity {
    const char *type;
    const char *cache_control;
    char etag[64];            /* quoted strong ETag */
    time_t mtime;
    uint64_t size;
    struct w3dc_buf *buf, *gzip;
    struct w3dc_stream *stream;
    const char *path;         /* a file, opened per request */
    int fd;                   /* or an already open descriptor (-1: none) */
};

/* Serves an entity the way nginx's static module does: 304 for a matching
 * If-None-Match (or, without it, an If-Modified-Since not older than
 * mtime) with the validators and no body; the gzip variant when the
 * client accepts gzip and there is no Range (Vary: Accept-Encoding when a
 * variant exists); one satisfiable range → 206 with Content-Range, one
 * unsatisfiable → 416; several ranges, or an If-Range that does not
 * match → 200 with the whole entity.  Takes ownership of e->fd.  Returns
 * W3DC_DONE (the status is r->status). */
enum w3dc_outcome w3dc_http_serve(const struct w3dc_request *req, struct w3dc_entity *e,
                    struct w3dc_reply *r);

/* Range parsing: a single "bytes=a-b", "bytes=a-" or "bytes=-n" against
 * size.  Returns 1 and the slice when satisfiable, 0 when not (416), -1
 * when the header is absent, malformed or names several ranges (then the
 * whole entity is served, as nginx does). */
int w3dc_http_parse_range(const char *header, uint64_t size, uint64_t *first,
                          uint64_t *length);
/* True when an If-None-Match list ("*", or quoted ETags, W/ allowed as the
 * weak comparison of RFC 9110 §13.1.2) matches etag. */
int w3dc_http_etag_match(const char *header, const char *etag);
/* True when given equals secret (not empty), in a time that depends on
 * given's length only, neither on where they differ nor on the secret's
 * length (a bearer token). */
int w3dc_http_secret_equal(const char *given, const char *secret);
/* True when Accept-Encoding admits gzip (a q=0 refuses it). */
int w3dc_http_accepts_gzip(const char *header);
/* IMF-fixdate (RFC 9110 §5.6.7) of t into out (30 bytes at least). */
void w3dc_http_date(time_t t, char *out, size_t size);
/* Parses an IMF-fixdate; returns -1 when it is not one (or names a time
 * after 9999). */
time_t w3dc_http_parse_date(const char *s);
/* Content type of a file name by its extension, from the one table;
 * "application/octet-stream" for anything else. */
const char *w3dc_http_mime(const char *name);
/* Whether a file name carries its content hash, NAME.<16 hex digits>.EXT
 * (as make names the WebAssembly decoders): such a file never changes, a
 * new build is a new name, so it is served with W3DC_HTTP_IMMUTABLE. */
#define W3DC_HTTP_NAME_HASH 16
#define W3DC_HTTP_IMMUTABLE "public, max-age=31536000, immutable"
int w3dc_http_content_named(const char *path);
/* The quoted strong ETag of a content hash and a variant tag ("" for the
 * stored bytes, "d1" for a decoded form of version 1...). */
void w3dc_http_etag(char *out, size_t size, uint64_t hash, uint64_t length,
                    const char *variant);

#endif
