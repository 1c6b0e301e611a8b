/* Live streams: publishers, the per-stream frame window, viewers (live.h). */
#include "live.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <inttypes.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "bba.h"
#include "http.h"
#include "log.h"

#define NAME_MAX_LEN 64  /* an id or clip name, with its NUL */

/* One frame as published: stored once, shared by the window and the
 * viewers sending it. */
struct frame {
    size_t refs;
    uint64_t seq;
    size_t size;
    unsigned char data[];
};

struct stream;

/* A viewer: the producer of one GET's body (stream.h). */
struct viewer {
    struct stream *st;
    struct viewer *prev, *next;
    size_t header_sent;
    struct frame *cur;   /* the frame being sent, or NULL between frames */
    size_t off;          /* bytes of cur sent */
    uint64_t next_seq;   /* the frame after cur */
    int need_i;          /* waits for an I-frame at or after next_seq */
    void *waiter;        /* the arg of the waiter it gave the stream, or NULL */
};

struct stream {
    size_t refs;         /* the table's, and one per viewer */
    struct w3dc_live *lv;
    char id[NAME_MAX_LEN], clip[NAME_MAX_LEN];
    unsigned char *header;
    size_t header_size;
    struct w3dc_bba_decoder dec;  /* checks the publisher's frames */
    struct frame **ring;          /* window: frames [first_seq, next_seq) */
    uint64_t first_seq, next_seq, last_i;
    int have_i, ended;
    int lost;                     /* resync failed (memory): frames refused */
    struct viewer *viewers;
    unsigned nviewers;
    struct w3dc_waiters waiting;  /* viewers that have sent all there is */
    FILE *rec;                    /* the recording, or NULL when it failed */
    char rec_tmp[PATH_MAX], rec_path[PATH_MAX];
    time_t rate_second;
    unsigned rate_count;
    struct timespec heard;        /* the publisher's last request (CLOCK_MONOTONIC) */
};

/* A POST body's least limit: a publisher may batch frames (1 MiB). */
#define BODY_BYTES ((size_t)1 << 20)

struct w3dc_live {
    char content[PATH_MAX];
    char token[256];
    struct w3dc_live_config lim;
    size_t body_bytes;            /* one POST body */
    struct stream **streams;      /* lim.streams slots */
    unsigned nstreams;
    unsigned viewers;
    uint64_t frames, drops, joins, refused;
    uint64_t changes;             /* streams started and ended */
    /* GET /live/'s body, made again after any change it shows (a stream,
     * a viewer or a frame more or less) */
    struct w3dc_buf *listing;
};

/* What GET /live/ shows changed. */
static void listing_stale(struct w3dc_live *lv)
{
    w3dc_buf_unref(lv->listing);
    lv->listing = NULL;
}

/* ---- frames and streams ------------------------------------------------------ */

static struct frame *frame_ref(struct frame *f)
{
    f->refs++;
    return f;
}

static void frame_unref(struct frame *f)
{
    if (f && --f->refs == 0)
        free(f);
}

static struct stream *stream_ref(struct stream *st)
{
    st->refs++;
    return st;
}

static void stream_unref(struct stream *st)
{
    if (--st->refs)
        return;
    for (uint64_t q = st->first_seq; q < st->next_seq; q++)
        frame_unref(st->ring[q % st->lv->lim.window]);
    w3dc_bba_decoder_free(&st->dec);
    free(st->waiting.list);
    free(st->ring);
    free(st->header);
    free(st);
}

static struct frame *window_at(const struct stream *st, uint64_t seq)
{
    return st->ring[seq % st->lv->lim.window];
}

static struct stream *find(const struct w3dc_live *lv, const char *id, const char *clip)
{
    for (unsigned i = 0; i < lv->nstreams; i++)
        if (strcmp(lv->streams[i]->id, id) == 0 && strcmp(lv->streams[i]->clip, clip) == 0)
            return lv->streams[i];
    return NULL;
}

static const struct w3dc_bba_limits *decoder_limits(const struct w3dc_live *lv,
                                                    struct w3dc_bba_limits *l)
{
    *l = (struct w3dc_bba_limits)W3DC_BBA_LIMITS_DEFAULT;
    l->max_frame_bytes = lv->lim.frame_bytes - 4;
    return l;
}

/* Rebuilds the decoder after it refused a frame (its state is then lost):
 * the header, then the frames from the latest I-frame, all of which it
 * accepted before.  When that I-frame has left the window the decoder
 * starts afresh, and refuses P-frames until the next I-frame. */
static void resync(struct stream *st)
{
    struct w3dc_bba_limits l;
    size_t used;
    struct w3dc_bba_frame fr;
    w3dc_bba_decoder_free(&st->dec);
    int rc = w3dc_bba_decoder_init(&st->dec, st->header, st->header_size,
                                   decoder_limits(st->lv, &l), &used);
    if (rc == W3DC_BBA_OK && st->have_i && st->last_i >= st->first_seq)
        for (uint64_t q = st->last_i; q < st->next_seq && rc == W3DC_BBA_OK; q++)
            rc = w3dc_bba_decode_frame(&st->dec, window_at(st, q)->data, window_at(st, q)->size,
                                       &used, &fr);
    st->lost = rc != W3DC_BBA_OK;  /* it took these bytes before: memory is out */
    if (st->lost)
        w3dc_log(W3DC_LOG_ERROR, "live %s/%s: resync: %s (frames are refused until DELETE)",
                 st->id, st->clip, w3dc_bba_strerror(rc));
}

static void record_fail(struct stream *st, const char *what)
{
    w3dc_log(W3DC_LOG_ERROR, "live %s/%s: recording: %s: %s (the stream goes on unrecorded)",
             st->id, st->clip, what, strerror(errno));
    fclose(st->rec);
    unlink(st->rec_tmp);
    st->rec = NULL;
}

/* Appends one checked frame to the window, the recording and the viewers. */
static int publish(struct stream *st, const unsigned char *data, size_t size)
{
    struct w3dc_live *lv = st->lv;
    struct frame *f = malloc(sizeof *f + size);
    if (!f)
        return -1;
    f->refs = 1;  /* the window's */
    f->seq = st->next_seq++;
    f->size = size;
    memcpy(f->data, data, size);
    if (st->next_seq - st->first_seq > lv->lim.window)
        frame_unref(window_at(st, st->first_seq++));
    st->ring[f->seq % lv->lim.window] = f;
    if (data[4] == W3DC_BBA_FRAME_I) {  /* frameType follows frameSize, BBA.md §5.3 */
        st->last_i = f->seq;
        st->have_i = 1;
    }
    if (st->rec && fwrite(data, 1, size, st->rec) != size)
        record_fail(st, "write");
    lv->frames++;
    listing_stale(lv);
    w3dc_waiters_wake(&st->waiting);
    return 0;
}

/* Ends a stream: out of the table, the recording renamed into place, the
 * viewers' responses finished after what they have not sent yet. */
static void end_stream(struct stream *st)
{
    struct w3dc_live *lv = st->lv;
    for (unsigned i = 0; i < lv->nstreams; i++)
        if (lv->streams[i] == st) {
            lv->streams[i] = lv->streams[--lv->nstreams];
            break;
        }
    st->ended = 1;
    lv->changes++;
    listing_stale(lv);
    if (st->rec) {
        int bad = fflush(st->rec) != 0 || fsync(fileno(st->rec)) != 0;
        bad |= fclose(st->rec) != 0;
        /* No frame: not a BBA stream (BBA.md §5.2 wants one at least). */
        if (bad || st->next_seq == 0 || rename(st->rec_tmp, st->rec_path) != 0) {
            if (bad || st->next_seq)
                w3dc_log(W3DC_LOG_ERROR, "live %s/%s: recording: %s", st->id, st->clip,
                         strerror(errno));
            unlink(st->rec_tmp);
            st->rec_path[0] = '\0';
        }
        st->rec = NULL;
    } else {
        st->rec_path[0] = '\0';
    }
    w3dc_waiters_wake(&st->waiting);
    stream_unref(st);
}

/* ---- viewers ------------------------------------------------------------------- */

/* The frame a viewer sends next, or NULL when it must wait.  A viewer
 * whose next frame left the window skips to the latest I-frame. */
static struct frame *next_for(struct viewer *v)
{
    struct stream *st = v->st;
    if (!v->need_i && v->next_seq < st->first_seq) {
        v->need_i = 1;
        st->lv->drops++;
    }
    if (v->need_i) {
        if (!st->have_i || st->last_i < st->first_seq || st->last_i < v->next_seq)
            return NULL;
        v->next_seq = st->last_i;
        v->need_i = 0;
    }
    return v->next_seq < st->next_seq ? window_at(st, v->next_seq) : NULL;
}

static long viewer_read(void *arg, uint64_t at, void *out, size_t max,
                        const struct w3dc_waiter *w)
{
    (void)at;  /* a viewer's body is read once, in order */
    struct viewer *v = arg;
    struct stream *st = v->st;
    unsigned char *buf = out;
    size_t n = 0;
    if (v->header_sent < st->header_size) {
        n = st->header_size - v->header_sent < max ? st->header_size - v->header_sent : max;
        memcpy(buf, st->header + v->header_sent, n);
        v->header_sent += n;
    }
    while (n < max) {
        if (!v->cur) {
            struct frame *f = next_for(v);
            if (!f)
                break;
            v->cur = frame_ref(f);
            v->off = 0;
            v->next_seq = f->seq + 1;
        }
        size_t k = v->cur->size - v->off < max - n ? v->cur->size - v->off : max - n;
        memcpy(buf + n, v->cur->data + v->off, k);
        n += k;
        v->off += k;
        if (v->off == v->cur->size) {
            frame_unref(v->cur);
            v->cur = NULL;
        }
    }
    if (n)
        return (long)n;
    if (st->ended)
        return W3DC_PRODUCED_END;
    /* Nothing to send: publish() or the end wakes w. */
    if (w3dc_waiters_add(&st->waiting, w) != 0)
        return W3DC_PRODUCED_FAILED;
    v->waiter = w->arg;
    return 0;
}

static void viewer_free(void *arg)
{
    struct viewer *v = arg;
    struct stream *st = v->st;
    w3dc_waiters_cancel(&st->waiting, v->waiter);
    if (v->prev)
        v->prev->next = v->next;
    else
        st->viewers = v->next;
    if (v->next)
        v->next->prev = v->prev;
    st->nviewers--;
    st->lv->viewers--;
    listing_stale(st->lv);
    frame_unref(v->cur);
    stream_unref(st);
    free(v);
}

/* ---- replies --------------------------------------------------------------------- */

static enum w3dc_outcome fail(struct w3dc_reply *r, int status, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* An error answer (the JSON of w3dc_reply_error), not stored; a 401 says
 * which scheme is wanted (RFC 9110 §11.6.1). */
static enum w3dc_outcome fail(struct w3dc_reply *r, int status, const char *fmt, ...)
{
    char message[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(message, sizeof message, fmt, ap);
    va_end(ap);
    w3dc_reply_error(r, status, "%s", message);
    if (status == 401 && w3dc_reply_header(r, "WWW-Authenticate", "Bearer realm=\"w3dc-live\""))
        return w3dc_reply_error(r, 500, "internal error (reply headers)");
    return w3dc_reply_no_store(r);
}

static enum w3dc_outcome answer_json(struct w3dc_reply *r, int status, cJSON *doc)
{
    w3dc_reply_json(r, status, doc);
    return w3dc_reply_no_store(r);
}

/* An id or clip: 1..63 of [A-Za-z0-9_.-], not starting with '.' (no
 * hidden file, no dot segment, nothing to escape in a path). */
static int take_name(const char **p, char out[NAME_MAX_LEN])
{
    size_t n = strspn(*p, "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_.-");
    if (n == 0 || n >= NAME_MAX_LEN || **p == '.')
        return -1;
    memcpy(out, *p, n);
    out[n] = '\0';
    *p += n;
    return 0;
}

/* The token of "Bearer <token>", or NULL. */
static const char *bearer(const char *h)
{
    return h && strncmp(h, "Bearer ", 7) == 0 ? h + 7 : NULL;
}

/* ---- handlers ----------------------------------------------------------------------- */

static struct w3dc_buf *listing(const struct w3dc_live *lv)
{
    cJSON *doc = cJSON_CreateObject(), *list = cJSON_AddArrayToObject(doc, "streams");
    char url[sizeof "/live//" + 2 * NAME_MAX_LEN];
    for (unsigned i = 0; list && i < lv->nstreams; i++) {
        const struct stream *st = lv->streams[i];
        cJSON *j = cJSON_CreateObject();
        cJSON_AddItemToArray(list, j);
        snprintf(url, sizeof url, "/live/%s/%s", st->id, st->clip);
        cJSON_AddStringToObject(j, "id", st->id);
        cJSON_AddStringToObject(j, "clip", st->clip);
        cJSON_AddStringToObject(j, "url", url);
        cJSON_AddNumberToObject(j, "viewers", st->nviewers);
        cJSON_AddNumberToObject(j, "frames", (double)st->next_seq);
    }
    return w3dc_json_buf(doc);
}

enum w3dc_outcome w3dc_live_list(struct w3dc_live *lv, struct w3dc_reply *r)
{
    if (!lv->listing && !(lv->listing = listing(lv)))
        return fail(r, 503, "server out of memory");
    w3dc_reply_buf(r, 200, "application/json", lv->listing);
    return w3dc_reply_no_store(r);
}

static enum w3dc_outcome handle_get(struct w3dc_live *lv, struct stream *st, struct w3dc_reply *r)
{
    if (!st)
        return fail(r, 404, "no such live stream");
    if (st->nviewers >= lv->lim.viewers)
        return fail(r, 503, "too many viewers of this stream");
    struct viewer *v = calloc(1, sizeof *v);
    if (!v)
        return fail(r, 503, "server out of memory");
    v->st = stream_ref(st);
    v->need_i = 1;  /* late joiners start at the latest I-frame */
    v->next = st->viewers;
    if (st->viewers)
        st->viewers->prev = v;
    st->viewers = v;
    st->nviewers++;
    lv->viewers++;
    lv->joins++;
    listing_stale(lv);
    w3dc_reply_release(r);
    r->status = 200;
    r->body = W3DC_BODY_PRODUCED;
    r->producer = (struct w3dc_producer){viewer_read, viewer_free, v};
    r->length = W3DC_LENGTH_UNKNOWN;
    r->push = 1;  /* a frame leaves when it is published */
    if (w3dc_reply_header(r, "Content-Type", "%s", w3dc_http_mime(".bba")) ||
        w3dc_reply_header(r, "X-Accel-Buffering", "no"))  /* nginx: pass frames on */
        return w3dc_reply_error(r, 500, "internal error (reply headers)");
    return w3dc_reply_no_store(r);
}

static enum w3dc_outcome start_stream(struct w3dc_live *lv, const char *id, const char *clip,
                                      const struct w3dc_request *req, struct w3dc_reply *r)
{
    struct w3dc_bba_limits l;
    struct stat sb;
    size_t used;
    char dir[PATH_MAX];
    enum w3dc_outcome out;
    if (lv->nstreams >= lv->lim.streams)
        return fail(r, 503, "too many live streams");
    struct stream *st = calloc(1, sizeof *st);
    if (!st || !(st->ring = calloc(lv->lim.window, sizeof *st->ring)) ||
        !(st->header = malloc(req->body_size ? req->body_size : 1))) {
        if (st)
            free(st->ring);
        free(st);
        return fail(r, 503, "server out of memory");
    }
    st->refs = 1;
    st->lv = lv;
    snprintf(st->id, sizeof st->id, "%s", id);
    snprintf(st->clip, sizeof st->clip, "%s", clip);
    int rc = w3dc_bba_decoder_init(&st->dec, req->body, req->body_size, decoder_limits(lv, &l),
                                   &used);
    if (rc != W3DC_BBA_OK) {
        out = fail(r, 400, "%s", rc == W3DC_BBA_NEED_MORE ? "the body is not a whole BBA header"
                                                          : w3dc_bba_strerror(rc));
        goto refused;
    }
    if (used != req->body_size) {
        out = fail(r, 400, "the first body is the BBA header alone");
        goto refused;
    }
    if (st->dec.header.num_output_frames != 0) {
        out = fail(r, 400, "a live header has numOutputFrames = 0 (BBA.md §5.2)");
        goto refused;
    }
    if ((size_t)snprintf(dir, sizeof dir, "%s/%s", lv->content, id) >= sizeof dir ||
        stat(dir, &sb) != 0 || !S_ISDIR(sb.st_mode)) {
        out = fail(r, 404, "no package folder of that id");
        goto refused;
    }
    memcpy(st->header, req->body, req->body_size);
    st->header_size = req->body_size;
    if ((size_t)snprintf(st->rec_tmp, sizeof st->rec_tmp, "%s/.%s-live.bba.tmp", dir, clip) >=
            sizeof st->rec_tmp ||
        (size_t)snprintf(st->rec_path, sizeof st->rec_path, "%s/%s-live.bba", dir, clip) >=
            sizeof st->rec_path) {
        out = fail(r, 500, "cannot record the stream");
        goto refused;
    }
    if (!(st->rec = fopen(st->rec_tmp, "wbx")) && errno == EEXIST) {
        unlink(st->rec_tmp);  /* left over by a crash */
        st->rec = fopen(st->rec_tmp, "wbx");
    }
    if (!st->rec || fwrite(st->header, 1, st->header_size, st->rec) != st->header_size) {
        w3dc_log(W3DC_LOG_ERROR, "live %s/%s: %s: %s", id, clip, st->rec_tmp, strerror(errno));
        if (st->rec)
            fclose(st->rec), unlink(st->rec_tmp);
        out = fail(r, 500, "cannot record the stream");
        goto refused;
    }
    clock_gettime(CLOCK_MONOTONIC, &st->heard);
    lv->streams[lv->nstreams++] = st;
    lv->changes++;
    listing_stale(lv);
    w3dc_log(W3DC_LOG_INFO, "live %s/%s: started (%u bones)", id, clip, st->dec.header.num_bones);
    char url[sizeof "/live//" + 2 * NAME_MAX_LEN];
    snprintf(url, sizeof url, "/live/%s/%s", id, clip);
    cJSON *doc = cJSON_CreateObject();
    cJSON_AddStringToObject(doc, "url", url);
    return answer_json(r, 201, doc);
refused:
    stream_unref(st);
    return out;
}

static uint32_t be32(const unsigned char *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

/* A POST to a live stream: one or more whole frames, all accepted or none. */
static enum w3dc_outcome add_frames(struct w3dc_live *lv, struct stream *st,
                                    const struct w3dc_request *req, struct w3dc_reply *r)
{
    const unsigned char *b = req->body;
    size_t size = req->body_size, used;
    unsigned count = 0;
    if (size >= 4 && memcmp(b, "BBA1", 4) == 0)
        return fail(r, 409, "the stream is live: DELETE it before a new header");
    if (st->lost)
        return fail(r, 503, "the stream lost its decoder state: DELETE it");
    /* Split by frameSize first: the rate check comes before the decoder
     * changes state. */
    for (size_t off = 0; off < size; count++) {
        if (size - off < 5)
            return fail(r, 400, "frame %u: the body ends inside it", count);
        uint32_t fs = be32(b + off);
        if (fs > lv->lim.frame_bytes - 4)
            return fail(r, 413, "frame %u: over %" PRIu32 " bytes", count, lv->lim.frame_bytes);
        if (size - off - 4 < fs)
            return fail(r, 400, "frame %u: the body ends inside it", count);
        off += 4 + (size_t)fs;
    }
    if (count == 0)
        return fail(r, 400, "no frame in the body");
    time_t now = time(NULL);
    if (st->rate_second != now)
        st->rate_second = now, st->rate_count = 0;
    if (st->rate_count + count > lv->lim.fps)
        return fail(r, 429, "over %u frames per second", lv->lim.fps);
    struct w3dc_bba_frame fr;
    unsigned k = 0;
    for (size_t off = 0; off < size; off += used, k++) {
        int rc = w3dc_bba_decode_frame(&st->dec, b + off, size - off, &used, &fr);
        if (rc != W3DC_BBA_OK) {
            resync(st);
            lv->refused++;
            return fail(r, 400, "frame %u: %s (no frame of this body was taken)", k,
                        w3dc_bba_strerror(rc));
        }
    }
    st->rate_count += count;
    for (size_t off = 0; off < size; off += 4 + (size_t)be32(b + off))
        if (publish(st, b + off, 4 + (size_t)be32(b + off)) != 0) {
            resync(st);  /* frames before this one stay published */
            return fail(r, 503, "server out of memory");
        }
    w3dc_reply_release(r);
    r->status = 204;
    return w3dc_reply_no_store(r);
}

static enum w3dc_outcome handle_delete(struct stream *st, struct w3dc_reply *r)
{
    if (!st)
        return fail(r, 404, "no such live stream");
    char file[NAME_MAX_LEN + 16];
    uint64_t frames = st->next_seq;
    w3dc_log(W3DC_LOG_INFO, "live %s/%s: ended after %" PRIu64 " frames", st->id, st->clip, frames);
    stream_ref(st);
    end_stream(st);
    cJSON *doc = cJSON_CreateObject();
    cJSON_AddNumberToObject(doc, "frames", (double)frames);
    if (st->rec_path[0]) {
        snprintf(file, sizeof file, "%s-live.bba", st->clip);
        cJSON_AddStringToObject(doc, "file", file);
    } else {
        cJSON_AddNullToObject(doc, "file");
    }
    stream_unref(st);
    return answer_json(r, 200, doc);
}

uint64_t w3dc_live_clips(const struct w3dc_live *lv, const char *id,
                         void (*each)(void *arg, const char *clip), void *arg)
{
    for (unsigned i = 0; id && i < lv->nstreams; i++)
        if (strcmp(lv->streams[i]->id, id) == 0)
            each(arg, lv->streams[i]->clip);
    return lv->changes;
}

void w3dc_live_expire(struct w3dc_live *lv)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    for (unsigned i = lv->nstreams; i-- > 0;) {
        struct stream *st = lv->streams[i];
        if (now.tv_sec - st->heard.tv_sec < (time_t)lv->lim.idle_s)
            continue;
        w3dc_log(W3DC_LOG_WARN, "live %s/%s: no request from the publisher for %u s: ended after %" PRIu64
                 " frames", st->id, st->clip, lv->lim.idle_s, st->next_seq);
        end_stream(st);
    }
}

/* ---- the route ----------------------------------------------------------------------- */

enum w3dc_outcome w3dc_live_stream(struct w3dc_live *lv, struct w3dc_request *req,
                                   const char *rest, struct w3dc_reply *r)
{
    char id[NAME_MAX_LEN], clip[NAME_MAX_LEN];
    const char *p = rest;
    if (take_name(&p, id) || *p++ != '/' || take_name(&p, clip) || *p)
        return fail(r, 404, "live streams are /live/{id}/{clip}");
    struct stream *st = find(lv, id, clip);
    if (req->method & (W3DC_METHOD_GET | W3DC_METHOD_HEAD))
        return handle_get(lv, st, r);
    /* A publisher: its token is checked before a byte of its body is kept. */
    if (!lv->token[0])
        return fail(r, 403, "live publishing is off on this server");
    const char *token = bearer(req->authorization);
    /* Compared in a time that tells nothing of the token (http.h). */
    if (!token || !w3dc_http_secret_equal(token, lv->token)) {
        lv->refused++;
        return fail(r, 401, token ? "the bearer token does not match"
                                  : "a publisher's bearer token is needed");
    }
    if (req->method == W3DC_METHOD_DELETE)
        return handle_delete(st, r);
    if (!req->body_read) {
        req->body_limit = lv->body_bytes;
        return W3DC_BODY;
    }
    if (st)
        clock_gettime(CLOCK_MONOTONIC, &st->heard);  /* taken or not, the publisher is there */
    if (req->body_over)
        return fail(r, 413, "the body is over %zu bytes", lv->body_bytes);
    return st ? add_frames(lv, st, req, r) : start_stream(lv, id, clip, req, r);
}

/* ---- life cycle ------------------------------------------------------------------------- */

struct w3dc_live *w3dc_live_new(const struct w3dc_config *cfg)
{
    struct w3dc_live *lv = calloc(1, sizeof *lv);
    if (!lv || !(lv->streams = calloc(cfg->live.streams, sizeof *lv->streams))) {
        free(lv);
        return NULL;
    }
    snprintf(lv->content, sizeof lv->content, "%s", cfg->content);
    lv->lim = cfg->live;
    /* A POST body carries one or more whole frames. */
    lv->body_bytes = cfg->live.frame_bytes > BODY_BYTES ? cfg->live.frame_bytes : BODY_BYTES;
    w3dc_live_configure(lv, cfg);
    return lv;
}

void w3dc_live_configure(struct w3dc_live *lv, const struct w3dc_config *cfg)
{
    snprintf(lv->token, sizeof lv->token, "%s", cfg->live.token);
}

void w3dc_live_stop(struct w3dc_live *lv)
{
    while (lv && lv->nstreams)
        end_stream(lv->streams[lv->nstreams - 1]);
}

void w3dc_live_free(struct w3dc_live *lv)
{
    w3dc_live_stop(lv);
    if (lv) {
        w3dc_buf_unref(lv->listing);
        free(lv->streams);
    }
    free(lv);
}

size_t w3dc_live_metrics(const struct w3dc_live *lv, char *out, size_t size)
{
    int n = snprintf(out, size,
                     "# HELP w3dc_live_streams Live streams being published.\n"
                     "# TYPE w3dc_live_streams gauge\nw3dc_live_streams %u\n"
                     "# HELP w3dc_live_viewers Viewers connected to live streams.\n"
                     "# TYPE w3dc_live_viewers gauge\nw3dc_live_viewers %u\n"
                     "# HELP w3dc_live_joins_total Viewers that joined a live stream.\n"
                     "# TYPE w3dc_live_joins_total counter\nw3dc_live_joins_total %" PRIu64 "\n"
                     "# HELP w3dc_live_frames_total Frames published.\n"
                     "# TYPE w3dc_live_frames_total counter\nw3dc_live_frames_total %" PRIu64 "\n"
                     "# HELP w3dc_live_drops_total Viewers skipped to an I-frame for being too slow.\n"
                     "# TYPE w3dc_live_drops_total counter\nw3dc_live_drops_total %" PRIu64 "\n"
                     "# HELP w3dc_live_refused_total Publisher requests refused (token, frame).\n"
                     "# TYPE w3dc_live_refused_total counter\nw3dc_live_refused_total %" PRIu64 "\n",
                     lv->nstreams, lv->viewers, lv->joins, lv->frames, lv->drops, lv->refused);
    return n < 0 ? 0 : (size_t)n;
}
