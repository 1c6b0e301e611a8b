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
#include "live_redis.h"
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
    uint64_t rec_bytes;           /* written to rec */
    int rec_full;                 /* rec reached live.record_bytes: no more frames */
    time_t rate_second;
    unsigned rate_count;
    struct timespec heard;        /* the publisher's last request (CLOCK_MONOTONIC) */
    /* With Redis (live_redis.h) the stream is this instance's mirror of
     * generation gen of the shared one: its frames come from Redis. */
    uint64_t gen;
    char skey[200];                        /* its Redis stream */
    char last_id[W3DC_LIVEREDIS_ID_MAX];   /* the last entry taken */
    int seen;                              /* listed by the last tick */
    int mirror;                            /* started by another instance: not recorded here */
};

/* A POST body's least limit: a publisher may batch frames (1 MiB). */
#define BODY_BYTES ((size_t)1 << 20)

struct w3dc_live {
    char content[PATH_MAX], record_dir[PATH_MAX];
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
    int lost;                     /* Redis went away (settle) */
    /* Streams shared through Redis (live.redis set), or NULL: in memory.
     * shared stays set after w3dc_live_stop has let Redis go. */
    struct w3dc_liveredis *redis;
    int shared;
};

/* What GET /live/ shows changed. */
static void listing_stale(struct w3dc_live *lv)
{
    w3dc_buf_unref(lv->listing);
    lv->listing = NULL;
}

/* ---- frames and streams ------------------------------------------------------ */

/* mkdir {parent}/{name} (name "" = parent itself) unless it is there:
 * 0, or -1 (errno says why). */
static int make_folder(const char *parent, const char *name)
{
    char path[PATH_MAX];
    if ((size_t)snprintf(path, sizeof path, "%s%s%s", parent, name[0] ? "/" : "", name) >=
        sizeof path) {
        errno = ENAMETOOLONG;
        return -1;
    }
    return mkdir(path, 0755) != 0 && errno != EEXIST ? -1 : 0;
}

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

/* st mirrors generation gen of the shared stream name, from its start. */
static void mirror_of(struct stream *st, const char *name, uint64_t gen)
{
    st->gen = gen;
    w3dc_liveredis_stream_key(st->skey, sizeof st->skey, name, gen);
    snprintf(st->last_id, sizeof st->last_id, "0-0");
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
    if (st->rec && !st->rec_full && st->rec_bytes + size > lv->lim.record_bytes) {
        st->rec_full = 1;  /* what it holds so far stays a whole BBA stream */
        w3dc_log(W3DC_LOG_WARN, "live %s/%s: recording stopped at %" PRIu64 " bytes "
                 "(live.record_bytes): the stream goes on unrecorded", st->id, st->clip,
                 st->rec_bytes);
    }
    if (st->rec && !st->rec_full) {
        if (fwrite(data, 1, size, st->rec) != size)
            record_fail(st, "write");
        st->rec_bytes += size;
    }
    lv->frames++;
    listing_stale(lv);
    w3dc_waiters_wake(&st->waiting);
    return 0;
}

/* Ends a stream: out of the table, the recording renamed into place (or,
 * when it misses frames, as a mirror that lost Redis, removed), the
 * viewers' responses finished after what they have not sent yet. */
static void end_stream(struct stream *st, int whole)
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
    if (st->rec && !whole) {
        w3dc_log(W3DC_LOG_WARN, "live %s/%s: recording dropped (frames are missing from it)",
                 st->id, st->clip);
        fclose(st->rec);
        unlink(st->rec_tmp);
        st->rec = NULL;
        st->rec_path[0] = '\0';
    } else if (st->rec) {
        int bad = fflush(st->rec) != 0 || fsync(fileno(st->rec)) != 0;
        bad |= fclose(st->rec) != 0;
        /* No frame: not a BBA stream (BBA.md §5.2 wants one at least). */
        if (bad || st->next_seq == 0 || rename(st->rec_tmp, st->rec_path) != 0) {
            if (bad || st->next_seq)
                w3dc_log(W3DC_LOG_ERROR, "live %s/%s: recording: %s", st->id, st->clip,
                         strerror(errno));
            unlink(st->rec_tmp);
            st->rec_path[0] = '\0';
        } else {
            w3dc_log(W3DC_LOG_INFO, "live %s/%s: recorded %" PRIu64 " frames", st->id, st->clip,
                     st->next_seq);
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

static enum w3dc_outcome unavailable(struct w3dc_reply *r)
{
    return fail(r, 503, "live streams are unavailable: the live backend (Redis) cannot be reached");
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

/* Opens st's recording, its header written: {record_dir}/{id}/.tmp/ holds
 * it until the end renames it into {record_dir}/{id}/.  That .tmp folder
 * is not watched (inotify sees a folder's own entries only): a frame
 * written restarts no reload of the catalog, the rename is one change.
 * 0, or -1 with the reason logged. */
static int open_recording(struct stream *st)
{
    const struct w3dc_live *lv = st->lv;
    char dir[PATH_MAX];
    if ((size_t)snprintf(dir, sizeof dir, "%s/%s/.tmp", lv->record_dir, st->id) >= sizeof dir ||
        make_folder(lv->record_dir, "") || make_folder(lv->record_dir, st->id) ||
        make_folder(dir, "") ||
        (size_t)snprintf(st->rec_tmp, sizeof st->rec_tmp, "%s/%s-live.bba", dir, st->clip) >=
            sizeof st->rec_tmp ||
        (size_t)snprintf(st->rec_path, sizeof st->rec_path, "%s/%s/%s-live.bba", lv->record_dir,
                         st->id, st->clip) >= sizeof st->rec_path) {
        w3dc_log(W3DC_LOG_ERROR, "live %s/%s: live.record_dir %s: %s", st->id, st->clip,
                 lv->record_dir, strerror(errno));
        st->rec_tmp[0] = st->rec_path[0] = '\0';
        return -1;
    }
    if (!(st->rec = fopen(st->rec_tmp, "wbx")) && errno == EEXIST) {
        unlink(st->rec_tmp);  /* left over by a crash */
        st->rec = fopen(st->rec_tmp, "wbx");
    }
    st->rec_bytes = st->header_size;
    if (!st->rec || fwrite(st->header, 1, st->header_size, st->rec) != st->header_size) {
        w3dc_log(W3DC_LOG_ERROR, "live %s/%s: %s: %s", st->id, st->clip, st->rec_tmp,
                 strerror(errno));
        if (st->rec)
            fclose(st->rec), unlink(st->rec_tmp);
        st->rec = NULL;
        return -1;
    }
    return 0;
}

static enum w3dc_outcome start_stream(struct w3dc_live *lv, const char *id, const char *clip,
                                      const char *name, const struct w3dc_request *req,
                                      struct w3dc_reply *r)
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
    if (lv->record_dir[0] && open_recording(st) != 0) {
        out = fail(r, 500, "cannot record the stream");
        goto refused;
    }
    if (lv->redis) {
        /* Redis's hash field is the lock: this instance alone records. */
        int64_t gen = w3dc_liveredis_start(lv->redis, name, st->header, st->header_size,
                                           lv->lim.idle_s, lv->lim.streams);
        if (gen < 0) {
            if (st->rec)
                fclose(st->rec), unlink(st->rec_tmp);
            st->rec = NULL;
            out = gen == W3DC_LIVEREDIS_EXISTS ? fail(r, 409, "the stream is live: DELETE it before a new header")
                : gen == W3DC_LIVEREDIS_FULL   ? fail(r, 503, "too many live streams")
                                               : unavailable(r);
            goto refused;
        }
        mirror_of(st, name, (uint64_t)gen);
    }
    clock_gettime(CLOCK_MONOTONIC, &st->heard);
    lv->streams[lv->nstreams++] = st;
    lv->changes++;
    listing_stale(lv);
    if (lv->redis)
        w3dc_liveredis_wake(lv->redis);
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

/* ---- streams shared through Redis ------------------------------------------------ */

/* Whether Redis stream entry id a ("ms-seq") comes after b. */
static int id_after(const char *a, const char *b)
{
    char *end;
    unsigned long long am = strtoull(a, &end, 10), as = *end == '-' ? strtoull(end + 1, NULL, 10) : 0;
    unsigned long long bm = strtoull(b, &end, 10), bs = *end == '-' ? strtoull(end + 1, NULL, 10) : 0;
    return am > bm || (am == bm && as > bs);
}

/* One entry of st's Redis stream (the reader's, a catch-up's or a load's):
 * a frame goes through the mirror's decoder into its window, the end ends
 * it.  A mirror starts at an I-frame (BBA.md §5.4). */
static void take_entry(void *arg, const char *skey, const struct w3dc_liveredis_entry *e)
{
    (void)skey;
    struct stream *st = arg;
    struct w3dc_bba_frame fr;
    size_t used;
    if (st->ended || !id_after(e->id, st->last_id))
        return;  /* taken already: this instance published it */
    snprintf(st->last_id, sizeof st->last_id, "%s", e->id);
    if (e->end) {
        w3dc_log(W3DC_LOG_INFO, "live %s/%s: ended after %" PRIu64 " frames here", st->id,
                 st->clip, st->next_seq);
        end_stream(st, 1);
        return;
    }
    if (e->size < 5 || e->size > st->lv->lim.frame_bytes || (!st->have_i && e->data[4] != W3DC_BBA_FRAME_I))
        return;
    if (w3dc_bba_decode_frame(&st->dec, e->data, e->size, &used, &fr) != W3DC_BBA_OK ||
        used != e->size || publish(st, e->data, e->size) != 0)
        resync(st);
}

/* The reader's entries, by stream key. */
static void reader_entry(void *arg, const char *skey, const struct w3dc_liveredis_entry *e)
{
    struct w3dc_live *lv = arg;
    for (unsigned i = 0; i < lv->nstreams; i++)
        if (strcmp(lv->streams[i]->skey, skey) == 0) {
            take_entry(lv->streams[i], skey, e);
            return;
        }
}

static void reader_streams(void *arg, void (*add)(void *ctx, const char *skey, const char *after),
                           void *ctx)
{
    struct w3dc_live *lv = arg;
    for (unsigned i = 0; i < lv->nstreams; i++)
        add(ctx, lv->streams[i]->skey, lv->streams[i]->last_id);
}

/* Redis went away: noted here, acted on in settle(), where no caller holds
 * a stream (the hook runs inside any Redis call). */
static void reader_lost(void *arg)
{
    struct w3dc_live *lv = arg;
    lv->lost = 1;
}

/* After Redis went away, every mirror ends: viewers get the end of their
 * responses (they reconnect, live.js), recordings missing frames go. */
static void settle(struct w3dc_live *lv)
{
    if (!lv->lost)
        return;
    lv->lost = 0;
    while (lv->nstreams)
        end_stream(lv->streams[lv->nstreams - 1], 0);
}

/* Takes up st's entries since its last: st, or NULL when it ended (or
 * Redis went away, *down). */
static struct stream *catch_up(struct w3dc_live *lv, struct stream *st, int *down)
{
    char name[2 * NAME_MAX_LEN];
    snprintf(name, sizeof name, "%s/%s", st->id, st->clip);
    stream_ref(st);
    *down = w3dc_liveredis_entries(lv->redis, name, st->gen, st->last_id, take_entry, st) < 0;
    int ended = st->ended;
    stream_unref(st);
    return ended || *down ? NULL : st;
}

/* A mirror of generation gen of id/clip, from the header and what the
 * window keeps; NULL when it ended meanwhile, Redis went away (*down) or
 * memory is out. */
static struct stream *load_mirror(struct w3dc_live *lv, const char *id, const char *clip,
                                  const char *name, uint64_t gen, int *down)
{
    struct w3dc_bba_limits l;
    size_t used;
    struct stream *st = lv->nstreams < lv->lim.streams ? calloc(1, sizeof *st) : NULL;
    if (!st || !(st->ring = calloc(lv->lim.window, sizeof *st->ring))) {
        free(st);
        return NULL;
    }
    st->refs = 1;
    st->lv = lv;
    snprintf(st->id, sizeof st->id, "%s", id);
    snprintf(st->clip, sizeof st->clip, "%s", clip);
    int rc = w3dc_liveredis_header(lv->redis, name, gen, &st->header, &st->header_size);
    *down = rc == W3DC_LIVEREDIS_DOWN;
    if (rc != 0 || w3dc_bba_decoder_init(&st->dec, st->header, st->header_size,
                                         decoder_limits(lv, &l), &used) != W3DC_BBA_OK) {
        stream_unref(st);
        return NULL;
    }
    mirror_of(st, name, gen);
    st->mirror = 1;
    clock_gettime(CLOCK_MONOTONIC, &st->heard);
    lv->streams[lv->nstreams++] = st;
    lv->changes++;
    listing_stale(lv);
    st = catch_up(lv, st, down);
    if (st)
        w3dc_liveredis_wake(lv->redis);
    return st;
}

/* This instance's mirror of id/clip as Redis has it now (local is the
 * mirror it had): NULL when the stream is not live, or Redis cannot be
 * reached (*down).  A mirror of a generation that ended takes its last
 * entries, the end among them; a publisher's request catches up first, so
 * that its frames follow those published through other instances. */
static struct stream *shared_find(struct w3dc_live *lv, const char *id, const char *clip,
                                  const char *name, struct stream *local, int fresh, int *down)
{
    uint64_t gen = 0;
    int rc = lv->redis && w3dc_liveredis_ready(lv->redis) ? w3dc_liveredis_gen(lv->redis, name, &gen)
                                                          : W3DC_LIVEREDIS_DOWN;
    *down = rc < 0;
    if (*down)
        return NULL;
    if (local && (rc == 0 || local->gen != gen)) {
        if (catch_up(lv, local, down))
            end_stream(local, 0);  /* its end is gone (expired): frames may be missing */
        local = NULL;
    }
    if (rc == 0 || *down)
        return NULL;
    if (!local)
        return load_mirror(lv, id, clip, name, gen, down);
    return fresh ? catch_up(lv, local, down) : local;
}

/* Frames checked by the mirror's decoder go to Redis first, then, with the
 * ids Redis gave them, into the mirror's window. */
static enum w3dc_outcome add_shared(struct w3dc_live *lv, struct stream *st, const char *name,
                                    const unsigned char *b, size_t size, unsigned count,
                                    struct w3dc_reply *r)
{
    const unsigned char **frames = malloc(count * sizeof *frames);
    size_t *sizes = malloc(count * sizeof *sizes);
    char (*ids)[W3DC_LIVEREDIS_ID_MAX] = malloc(count * sizeof *ids);
    int rc = W3DC_LIVEREDIS_DOWN;
    enum w3dc_outcome out;
    if (frames && sizes && ids) {
        unsigned k = 0;
        for (size_t off = 0; off < size; off += sizes[k++])
            frames[k] = b + off, sizes[k] = 4 + (size_t)be32(b + off);
        rc = w3dc_liveredis_add(lv->redis, name, st->gen, frames, sizes, count, lv->lim.window,
                                lv->lim.idle_s, lv->lim.fps, ids);
    }
    if (rc == 0) {
        for (unsigned k = 0; k < count; k++) {
            if (publish(st, frames[k], sizes[k]) != 0)
                resync(st);  /* the window misses it; Redis has it */
            snprintf(st->last_id, sizeof st->last_id, "%s", ids[k]);
        }
        w3dc_reply_release(r);
        r->status = 204;
        out = w3dc_reply_no_store(r);
    } else {
        resync(st);  /* the decoder took frames that were not published */
        out = rc == W3DC_LIVEREDIS_RATE ? fail(r, 429, "over %u frames per second", lv->lim.fps)
            : rc == W3DC_LIVEREDIS_ENDED
                ? fail(r, 409, "the live stream ended (idle or deleted): POST a header to start it again")
                : !frames || !sizes || !ids ? fail(r, 503, "server out of memory") : unavailable(r);
    }
    free(frames);
    free(sizes);
    free(ids);
    return out;
}

/* Once a second: the streams Redis lists are mirrored here (the catalog's
 * and manifest's live lists are the same on every instance), those it
 * no longer lists end. */
static void tick_stream(void *arg, const char *name, uint64_t gen, int expired)
{
    struct w3dc_live *lv = arg;
    char id[NAME_MAX_LEN], clip[NAME_MAX_LEN];
    const char *p = name;
    int down;
    if (take_name(&p, id) || *p++ != '/' || take_name(&p, clip) || *p)
        return;  /* not one of ours */
    struct stream *st = find(lv, id, clip);
    if (expired) {
        w3dc_log(W3DC_LOG_WARN, "live %s: no request from the publisher for %u s: ended", name,
                 lv->lim.idle_s);
        if (st && st->gen == gen)
            catch_up(lv, st, &down);
        return;
    }
    if (st && st->gen != gen)
        st = shared_find(lv, id, clip, name, st, 0, &down);
    else if (!st)
        st = load_mirror(lv, id, clip, name, gen, &down);
    if (st)
        st->seen = 1;
}

static void expire_shared(struct w3dc_live *lv)
{
    for (unsigned i = 0; i < lv->nstreams; i++)
        lv->streams[i]->seen = 0;
    int down;
    /* A stream Redis no longer lists has ended since the reader's last
     * entries, whose answer with its last frames and its end may be
     * waiting behind this timer: those are taken first.  Ended without
     * its end only when that is gone (Redis restarted empty).  (catch_up
     * may end stream i, which takes the last one's place: one seen
     * already.) */
    if (lv->redis && w3dc_liveredis_tick(lv->redis, tick_stream, lv) == 0)
        for (unsigned i = lv->nstreams; i-- > 0;)
            if (!lv->streams[i]->seen && catch_up(lv, lv->streams[i], &down))
                end_stream(lv->streams[i], 0);
    settle(lv);
}

/* A POST to a live stream: one or more whole frames, all accepted or none. */
static enum w3dc_outcome add_frames(struct w3dc_live *lv, struct stream *st, const char *name,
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
    /* Shared streams count their rate in Redis, across instances. */
    if (!lv->redis && st->rate_count + count > lv->lim.fps)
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
    if (lv->redis)
        return add_shared(lv, st, name, b, size, count, r);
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

static enum w3dc_outcome handle_delete(struct w3dc_live *lv, struct stream *st, const char *name,
                                       struct w3dc_reply *r)
{
    if (!st)
        return fail(r, 404, "no such live stream");
    if (lv->redis && w3dc_liveredis_end(lv->redis, name, st->gen) < 0)
        return unavailable(r);
    char file[NAME_MAX_LEN + 16];
    uint64_t frames = st->next_seq;
    w3dc_log(W3DC_LOG_INFO, "live %s/%s: ended after %" PRIu64 " frames", st->id, st->clip, frames);
    stream_ref(st);
    end_stream(st, 1);
    cJSON *doc = cJSON_CreateObject();
    cJSON_AddNumberToObject(doc, "frames", (double)frames);
    /* A mirror answers with the name the instance that records writes. */
    if (st->rec_path[0] || (st->mirror && lv->record_dir[0] && frames)) {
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
    if (lv->shared) {
        expire_shared(lv);  /* the publisher's lease, in Redis */
        return;
    }
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    for (unsigned i = lv->nstreams; i-- > 0;) {
        struct stream *st = lv->streams[i];
        if (now.tv_sec - st->heard.tv_sec < (time_t)lv->lim.idle_s)
            continue;
        w3dc_log(W3DC_LOG_WARN, "live %s/%s: no request from the publisher for %u s: ended after %" PRIu64
                 " frames", st->id, st->clip, lv->lim.idle_s, st->next_seq);
        end_stream(st, 1);
    }
}

/* ---- the route ----------------------------------------------------------------------- */

static enum w3dc_outcome route(struct w3dc_live *lv, struct w3dc_request *req, const char *rest,
                               struct w3dc_reply *r)
{
    char id[NAME_MAX_LEN], clip[NAME_MAX_LEN], name[2 * NAME_MAX_LEN];
    const char *p = rest;
    int down = 0;
    if (take_name(&p, id) || *p++ != '/' || take_name(&p, clip) || *p)
        return fail(r, 404, "live streams are /live/{id}/{clip}");
    snprintf(name, sizeof name, "%s/%s", id, clip);
    struct stream *st = find(lv, id, clip);
    if (req->method & (W3DC_METHOD_GET | W3DC_METHOD_HEAD)) {
        if (lv->shared && !(st = shared_find(lv, id, clip, name, st, 0, &down)) && down)
            return unavailable(r);
        return handle_get(lv, st, r);
    }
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
    if (!req->body_read && req->method != W3DC_METHOD_DELETE) {
        req->body_limit = lv->body_bytes;
        return W3DC_BODY;
    }
    if (lv->shared && !(st = shared_find(lv, id, clip, name, st, 1, &down)) && down)
        return unavailable(r);
    if (req->method == W3DC_METHOD_DELETE)
        return handle_delete(lv, st, name, r);
    if (st) {
        clock_gettime(CLOCK_MONOTONIC, &st->heard);  /* taken or not, the publisher is there */
        if (lv->redis)
            w3dc_liveredis_renew(lv->redis, name, st->gen, lv->lim.idle_s);
    }
    if (req->body_over)
        return fail(r, 413, "the body is over %zu bytes", lv->body_bytes);
    if (!st && (req->body_size < 4 || memcmp(req->body, "BBA1", 4) != 0))
        return fail(r, 404, "no such live stream: its BBA header starts it");  /* w3dc live restarts */
    return st ? add_frames(lv, st, name, req, r) : start_stream(lv, id, clip, name, req, r);
}

enum w3dc_outcome w3dc_live_stream(struct w3dc_live *lv, struct w3dc_request *req,
                                   const char *rest, struct w3dc_reply *r)
{
    enum w3dc_outcome out = route(lv, req, rest, r);
    settle(lv);
    return out;
}

int w3dc_live_available(struct w3dc_live *lv)
{
    return !lv->shared || (lv->redis && w3dc_liveredis_ready(lv->redis));
}

/* ---- life cycle ------------------------------------------------------------------------- */

struct w3dc_live *w3dc_live_new(const struct w3dc_config *cfg, struct uv_loop_s *loop, char *err,
                                size_t errsize)
{
    struct w3dc_live *lv = calloc(1, sizeof *lv);
    if (!lv || !(lv->streams = calloc(cfg->live.streams, sizeof *lv->streams))) {
        free(lv);
        snprintf(err, errsize, "out of memory");
        return NULL;
    }
    if (cfg->live.redis[0]) {
        struct w3dc_liveredis_hooks hooks = {reader_entry, reader_streams, reader_lost, lv};
        lv->shared = 1;
        if (!(lv->redis = w3dc_liveredis_new(loop, cfg->live.redis, cfg->live.redis_password,
                                             &hooks, err, errsize))) {
            free(lv->streams);
            free(lv);
            return NULL;
        }
    }
    snprintf(lv->content, sizeof lv->content, "%s", cfg->content);
    snprintf(lv->record_dir, sizeof lv->record_dir, "%s", cfg->live.record_dir);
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
    /* A shared stream goes on through the other instances: its mirror
     * here ends (the viewers reconnect), Redis is let go (its libuv
     * handle must close with the loop's). */
    while (lv && lv->nstreams)
        end_stream(lv->streams[lv->nstreams - 1], !lv->shared);
    if (lv && lv->redis) {
        w3dc_liveredis_free(lv->redis);
        lv->redis = NULL;
    }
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
