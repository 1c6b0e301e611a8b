/* Live streams: publishers, the per-stream frame window, viewers (live.h). */
#include "live.h"

#include <errno.h>
#include <inttypes.h>
#include <limits.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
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
/* A viewer's socket send buffer.  The kernel would otherwise grow it to
 * megabytes (loopback's 64 KiB segments), a per-viewer buffer that hides a
 * slow viewer from the window.  Viewer sockets also get TCP_NODELAY: a
 * frame is a small write, which Nagle would hold until the previous one is
 * acknowledged, and the viewer delays its ACKs (40 ms on Linux). */
#define VIEWER_SNDBUF (32 << 10)

/* One frame as published: stored once, shared by the window and the
 * viewers sending it. */
struct frame {
    size_t refs;
    uint64_t seq;
    size_t size;
    unsigned char data[];
};

struct stream;

struct viewer {
    struct stream *st;
    struct MHD_Connection *conn;
    struct viewer *prev, *next;
    size_t header_sent;
    struct frame *cur;   /* the frame being sent, or NULL between frames */
    size_t off;          /* bytes of cur sent */
    uint64_t next_seq;   /* the frame after cur */
    int need_i;          /* waits for an I-frame at or after next_seq */
    int suspended;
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
    void (*kick)(void *);
    void *arg;
    struct stream **streams;      /* lim.streams slots */
    unsigned nstreams;
    unsigned viewers;
    uint64_t frames, drops, joins, refused;
    uint64_t changes;             /* streams started and ended */
};

struct w3dc_live_call {
    unsigned char *body;
    size_t size, cap;
    int too_big;
};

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

static void resume_viewers(struct stream *st)
{
    int resumed = 0;
    for (struct viewer *v = st->viewers; v; v = v->next)
        if (v->suspended) {
            v->suspended = 0;
            MHD_resume_connection(v->conn);
            resumed = 1;
        }
    if (resumed)
        st->lv->kick(st->lv->arg);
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
    resume_viewers(st);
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
    resume_viewers(st);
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

static ssize_t viewer_read(void *cls, uint64_t pos, char *buf, size_t max)
{
    (void)pos;
    struct viewer *v = cls;
    struct stream *st = v->st;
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
        return (ssize_t)n;
    if (st->ended)
        return MHD_CONTENT_READER_END_OF_STREAM;
    /* Nothing to send: sleep until publish() resumes us. */
    v->suspended = 1;
    MHD_suspend_connection(v->conn);
    return 0;
}

static void viewer_free(void *cls)
{
    struct viewer *v = cls;
    struct stream *st = v->st;
    if (v->prev)
        v->prev->next = v->next;
    else
        st->viewers = v->next;
    if (v->next)
        v->next->prev = v->prev;
    st->nviewers--;
    st->lv->viewers--;
    frame_unref(v->cur);
    stream_unref(st);
    free(v);
}

/* ---- replies --------------------------------------------------------------------- */

static enum MHD_Result answer(struct MHD_Connection *conn, int *status, int code,
                              const char *fmt, ...) __attribute__((format(printf, 4, 5)));

#define LIST_METHODS "GET, HEAD, OPTIONS"                  /* /live/ */
#define STREAM_METHODS "GET, HEAD, POST, DELETE, OPTIONS" /* /live/{id}/{clip} */

/* OPTIONS: 204 with Allow, no body (RFC 9110 §9.3.7). */
static enum MHD_Result answer_options(struct MHD_Connection *conn, int *status, const char *allow)
{
    struct MHD_Response *resp = MHD_create_response_from_buffer(0, NULL, MHD_RESPMEM_PERSISTENT);
    if (!resp)
        return MHD_NO;
    MHD_add_response_header(resp, "Allow", allow);
    MHD_add_response_header(resp, "X-Content-Type-Options", "nosniff");
    *status = 204;
    enum MHD_Result ok = MHD_queue_response(conn, 204, resp);
    MHD_destroy_response(resp);
    return ok;
}

/* A JSON answer: {"error": ...} for the 4xx/5xx, the caller's object else. */
static enum MHD_Result answer(struct MHD_Connection *conn, int *status, int code,
                              const char *fmt, ...)
{
    char msg[512], body[640];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    int n = code >= 400 ? snprintf(body, sizeof body,
                                   "{\"error\": {\"status\": %d, \"message\": \"%s\"}}\n", code, msg)
                        : snprintf(body, sizeof body, "%s\n", msg);
    struct MHD_Response *resp = MHD_create_response_from_buffer(
        code == 204 ? 0 : (size_t)n, body, MHD_RESPMEM_MUST_COPY);
    if (!resp)
        return MHD_NO;
    MHD_add_response_header(resp, "Content-Type", "application/json");
    MHD_add_response_header(resp, "Cache-Control", "no-store");
    MHD_add_response_header(resp, "X-Content-Type-Options", "nosniff");
    if (code == 401)
        MHD_add_response_header(resp, "WWW-Authenticate", "Bearer realm=\"w3dc-live\"");
    if (code == 405)
        MHD_add_response_header(resp, "Allow", STREAM_METHODS);
    *status = code;
    enum MHD_Result ok = MHD_queue_response(conn, (unsigned)code, resp);
    MHD_destroy_response(resp);
    return ok;
}

/* An id or clip: 1..63 of [A-Za-z0-9_.-], not starting with '.' (no
 * hidden file, no dot segment, nothing to escape in JSON or a path). */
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

/* "Bearer <token>", compared in time independent of where it differs. */
static int authorized(const struct w3dc_live *lv, struct MHD_Connection *conn)
{
    const char *h = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Authorization");
    if (!h || strncmp(h, "Bearer ", 7) != 0)
        return 0;
    h += 7;
    size_t n = strlen(lv->token);
    if (strlen(h) != n)
        return 0;
    unsigned char diff = 0;
    for (size_t i = 0; i < n; i++)
        diff |= (unsigned char)(h[i] ^ lv->token[i]);
    return diff == 0;
}

/* ---- handlers ----------------------------------------------------------------------- */

static enum MHD_Result handle_list(struct w3dc_live *lv, struct MHD_Connection *conn, int *status)
{
    char body[8192];
    size_t n = (size_t)snprintf(body, sizeof body, "{\"streams\": [");
    for (unsigned i = 0; i < lv->nstreams && n < sizeof body; i++) {
        const struct stream *st = lv->streams[i];
        n += (size_t)snprintf(body + n, sizeof body - n,
                              "%s{\"id\": \"%s\", \"clip\": \"%s\", \"url\": \"/live/%s/%s\", "
                              "\"viewers\": %u, \"frames\": %" PRIu64 "}",
                              i ? ", " : "", st->id, st->clip, st->id, st->clip, st->nviewers,
                              st->next_seq);
    }
    if (n + 3 > sizeof body)
        return answer(conn, status, 500, "too many streams to list");
    memcpy(body + n, "]}", 3);
    return answer(conn, status, 200, "%s", body);
}

static enum MHD_Result handle_get(struct w3dc_live *lv, struct MHD_Connection *conn,
                                  struct stream *st, int *status)
{
    if (!st)
        return answer(conn, status, 404, "no such live stream");
    if (st->nviewers >= lv->lim.viewers)
        return answer(conn, status, 503, "too many viewers of this stream");
    struct viewer *v = calloc(1, sizeof *v);
    if (!v)
        return answer(conn, status, 503, "server out of memory");
    v->st = stream_ref(st);
    v->conn = conn;
    v->need_i = 1;  /* late joiners start at the latest I-frame */
    const union MHD_ConnectionInfo *ci = MHD_get_connection_info(conn, MHD_CONNECTION_INFO_CONNECTION_FD);
    int sndbuf = VIEWER_SNDBUF, one = 1;
    if (ci) {  /* a failure leaves the kernel's behaviour, which still works */
        setsockopt(ci->connect_fd, SOL_SOCKET, SO_SNDBUF, &sndbuf, sizeof sndbuf);
        setsockopt(ci->connect_fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    }
    v->next = st->viewers;
    if (st->viewers)
        st->viewers->prev = v;
    st->viewers = v;
    st->nviewers++;
    lv->viewers++;
    lv->joins++;
    struct MHD_Response *resp =
        MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 16 << 10, viewer_read, v, viewer_free);
    if (!resp) {
        viewer_free(v);
        return answer(conn, status, 503, "server out of memory");
    }
    MHD_add_response_header(resp, "Content-Type", w3dc_http_mime(".bba"));
    MHD_add_response_header(resp, "Cache-Control", "no-store");
    MHD_add_response_header(resp, "X-Content-Type-Options", "nosniff");
    MHD_add_response_header(resp, "X-Accel-Buffering", "no");  /* nginx: pass frames on */
    *status = 200;
    enum MHD_Result ok = MHD_queue_response(conn, 200, resp);
    MHD_destroy_response(resp);
    return ok;
}

static enum MHD_Result start_stream(struct w3dc_live *lv, struct MHD_Connection *conn,
                                    const char *id, const char *clip,
                                    const struct w3dc_live_call *call, int *status)
{
    struct w3dc_bba_limits l;
    struct stat sb;
    size_t used;
    if (lv->nstreams >= lv->lim.streams)
        return answer(conn, status, 503, "too many live streams");
    struct stream *st = calloc(1, sizeof *st);
    if (!st || !(st->ring = calloc(lv->lim.window, sizeof *st->ring)) ||
        !(st->header = malloc(call->size ? call->size : 1))) {
        if (st)
            free(st->ring);
        free(st);
        return answer(conn, status, 503, "server out of memory");
    }
    st->refs = 1;
    st->lv = lv;
    snprintf(st->id, sizeof st->id, "%s", id);
    snprintf(st->clip, sizeof st->clip, "%s", clip);
    int rc = w3dc_bba_decoder_init(&st->dec, call->body, call->size, decoder_limits(lv, &l), &used);
    int code = 201;
    const char *why = NULL;
    char dir[PATH_MAX];
    if (rc != W3DC_BBA_OK)
        code = 400, why = rc == W3DC_BBA_NEED_MORE ? "the body is not a whole BBA header"
                                                  : w3dc_bba_strerror(rc);
    else if (used != call->size)
        code = 400, why = "the first body is the BBA header alone";
    else if (st->dec.header.num_output_frames != 0)
        code = 400, why = "a live header has numOutputFrames = 0 (BBA.md §5.2)";
    else if ((size_t)snprintf(dir, sizeof dir, "%s/%s", lv->content, id) >= sizeof dir ||
             stat(dir, &sb) != 0 || !S_ISDIR(sb.st_mode))
        code = 404, why = "no package folder of that id";
    if (why) {
        stream_unref(st);
        return answer(conn, status, code, "%s", why);
    }
    memcpy(st->header, call->body, call->size);
    st->header_size = call->size;
    if ((size_t)snprintf(st->rec_tmp, sizeof st->rec_tmp, "%s/.%s-live.bba.tmp", dir, clip) >=
            sizeof st->rec_tmp ||
        (size_t)snprintf(st->rec_path, sizeof st->rec_path, "%s/%s-live.bba", dir, clip) >=
            sizeof st->rec_path) {
        stream_unref(st);
        return answer(conn, status, 500, "cannot record the stream");
    }
    if (!(st->rec = fopen(st->rec_tmp, "wbx")) && errno == EEXIST) {
        unlink(st->rec_tmp);  /* left over by a crash */
        st->rec = fopen(st->rec_tmp, "wbx");
    }
    if (!st->rec || fwrite(st->header, 1, st->header_size, st->rec) != st->header_size) {
        w3dc_log(W3DC_LOG_ERROR, "live %s/%s: %s: %s", id, clip, st->rec_tmp, strerror(errno));
        if (st->rec)
            fclose(st->rec), unlink(st->rec_tmp);
        stream_unref(st);
        return answer(conn, status, 500, "cannot record the stream");
    }
    clock_gettime(CLOCK_MONOTONIC, &st->heard);
    lv->streams[lv->nstreams++] = st;
    lv->changes++;
    w3dc_log(W3DC_LOG_INFO, "live %s/%s: started (%u bones)", id, clip, st->dec.header.num_bones);
    return answer(conn, status, 201, "{\"url\": \"/live/%s/%s\"}", id, clip);
}

static uint32_t be32(const unsigned char *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

/* A POST to a live stream: one or more whole frames, all accepted or none. */
static enum MHD_Result add_frames(struct w3dc_live *lv, struct MHD_Connection *conn,
                                  struct stream *st, const struct w3dc_live_call *call,
                                  int *status)
{
    const unsigned char *b = call->body;
    size_t size = call->size, used;
    unsigned count = 0;
    if (size >= 4 && memcmp(b, "BBA1", 4) == 0)
        return answer(conn, status, 409, "the stream is live: DELETE it before a new header");
    if (st->lost)
        return answer(conn, status, 503, "the stream lost its decoder state: DELETE it");
    /* Split by frameSize first: the rate check comes before the decoder
     * changes state. */
    for (size_t off = 0; off < size; count++) {
        if (size - off < 5)
            return answer(conn, status, 400, "frame %u: the body ends inside it", count);
        uint32_t fs = be32(b + off);
        if (fs > lv->lim.frame_bytes - 4)
            return answer(conn, status, 413, "frame %u: over %" PRIu32 " bytes", count,
                          lv->lim.frame_bytes);
        if (size - off - 4 < fs)
            return answer(conn, status, 400, "frame %u: the body ends inside it", count);
        off += 4 + (size_t)fs;
    }
    if (count == 0)
        return answer(conn, status, 400, "no frame in the body");
    time_t now = time(NULL);
    if (st->rate_second != now)
        st->rate_second = now, st->rate_count = 0;
    if (st->rate_count + count > lv->lim.fps)
        return answer(conn, status, 429, "over %u frames per second", lv->lim.fps);
    struct w3dc_bba_frame fr;
    unsigned k = 0;
    for (size_t off = 0; off < size; off += used, k++) {
        int rc = w3dc_bba_decode_frame(&st->dec, b + off, size - off, &used, &fr);
        if (rc != W3DC_BBA_OK) {
            resync(st);
            lv->refused++;
            return answer(conn, status, 400, "frame %u: %s (no frame of this body was taken)", k,
                          w3dc_bba_strerror(rc));
        }
    }
    st->rate_count += count;
    for (size_t off = 0; off < size; off += 4 + (size_t)be32(b + off))
        if (publish(st, b + off, 4 + (size_t)be32(b + off)) != 0) {
            resync(st);  /* frames before this one stay published */
            return answer(conn, status, 503, "server out of memory");
        }
    return answer(conn, status, 204, "%s", "");
}

static enum MHD_Result handle_delete(struct MHD_Connection *conn, struct stream *st, int *status)
{
    if (!st)
        return answer(conn, status, 404, "no such live stream");
    char file[NAME_MAX_LEN + 16] = "null";
    uint64_t frames = st->next_seq;
    w3dc_log(W3DC_LOG_INFO, "live %s/%s: ended after %" PRIu64 " frames", st->id, st->clip, frames);
    stream_ref(st);
    end_stream(st);
    if (st->rec_path[0])
        snprintf(file, sizeof file, "\"%s-live.bba\"", st->clip);
    stream_unref(st);
    return answer(conn, status, 200, "{\"frames\": %" PRIu64 ", \"file\": %s}", frames, file);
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

/* ---- the access handler ------------------------------------------------------------- */

int w3dc_live_owns(const char *target)
{
    return strncmp(target, "/live/", 6) == 0;
}

enum MHD_Result w3dc_live_request(struct w3dc_live *lv, struct MHD_Connection *conn,
                                  const char *method, const char *target,
                                  const char *upload_data, size_t *upload_size,
                                  struct w3dc_live_call **call, int *status)
{
    struct w3dc_live_call *c = *call;
    if (!c) {  /* the headers are in; answer once the body is */
        *call = calloc(1, sizeof **call);
        return *call ? MHD_YES : MHD_NO;
    }
    if (*upload_size) {
        size_t n = *upload_size;
        *upload_size = 0;
        if (c->too_big || n > lv->body_bytes - c->size) {
            c->too_big = 1;
            return MHD_YES;
        }
        if (c->size + n > c->cap) {
            size_t cap = c->cap ? c->cap : 4096;
            while (cap < c->size + n)
                cap *= 2;
            unsigned char *p = realloc(c->body, cap);
            if (!p)
                return MHD_NO;
            c->body = p;
            c->cap = cap;
        }
        memcpy(c->body + c->size, upload_data, n);
        c->size += n;
        return MHD_YES;
    }
    int get = strcmp(method, "GET") == 0 || strcmp(method, "HEAD") == 0;
    int post = strcmp(method, "POST") == 0, del = strcmp(method, "DELETE") == 0;
    int options = strcmp(method, "OPTIONS") == 0;
    char id[NAME_MAX_LEN], clip[NAME_MAX_LEN];
    const char *p = target + 6;
    if (!get && !post && !del && !options)
        return answer(conn, status, 405, "method %.20s not allowed", method);
    if ((*p == '\0' || *p == '?') && (get || options))
        return get ? handle_list(lv, conn, status) : answer_options(conn, status, LIST_METHODS);
    if (take_name(&p, id) || *p++ != '/' || take_name(&p, clip) || (*p && *p != '?'))
        return answer(conn, status, 404, "live streams are /live/{id}/{clip}");
    if (options)
        return answer_options(conn, status, STREAM_METHODS);
    struct stream *st = find(lv, id, clip);
    if (get)
        return handle_get(lv, conn, st, status);
    if (!lv->token[0])
        return answer(conn, status, 403, "live publishing is off on this server");
    if (!authorized(lv, conn)) {
        lv->refused++;
        return answer(conn, status, 401, "a publisher's bearer token is needed");
    }
    if (del)
        return handle_delete(conn, st, status);
    if (st)
        clock_gettime(CLOCK_MONOTONIC, &st->heard);  /* taken or not, the publisher is there */
    if (c->too_big)
        return answer(conn, status, 413, "the body is over %zu bytes", lv->body_bytes);
    return st ? add_frames(lv, conn, st, c, status) : start_stream(lv, conn, id, clip, c, status);
}

void w3dc_live_call_free(struct w3dc_live_call *call)
{
    if (call)
        free(call->body);
    free(call);
}

/* ---- life cycle ------------------------------------------------------------------------- */

struct w3dc_live *w3dc_live_new(const struct w3dc_config *cfg, void (*kick)(void *), void *arg)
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
    lv->kick = kick;
    lv->arg = arg;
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
    if (lv)
        free(lv->streams);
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
