/* The loop glue: the only file that includes <microhttpd.h>, and the only
 * one with <uv.h> besides the pool's users (h2o's uv-binding, redis's
 * ae_*.c).  It turns libmicrohttpd's callbacks into w3dc_requests for the
 * site's one dispatch, reads a body only for a route that asked for it and
 * up to its limit, and sends w3dc_replies, produced bodies included (one
 * reader that suspends the connection until the producer has more).
 *
 * One libuv loop owns everything.  libmicrohttpd runs without threads of
 * its own, in epoll mode: its epoll descriptor is watched by a uv_poll,
 * its next timeout drives a uv_timer, and MHD_run is called after either.
 * A request whose answer needs a job is suspended (MHD_suspend_connection)
 * and resumed from the job's completion, which libuv runs on this thread
 * (uv_queue_work's after-work callback, delivered by the loop's own
 * uv_async).  In this external-epoll mode the resume does not make MHD's
 * epoll descriptor readable, so the wake also schedules an MHD_run (a
 * zero timeout), which dispatches the request again.
 *
 * Shutdown: SIGTERM/SIGINT quiesce MHD (the listening socket is closed,
 * connections stay), and the loop waits until no request is in flight and
 * no job runs, or limits.shutdown_s passes; then MHD is stopped (idle
 * keep-alive connections are closed) and the loop ends. */
#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <malloc.h>
#include <microhttpd.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <linux/sockios.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>
#include <uv.h>

#include "log.h"
#include "server.h"
#include "site.h"
#include "watch.h"

struct server {
    uv_loop_t loop;
    uv_poll_t poll;
    uv_timer_t timer;     /* MHD's next timeout */
    uv_timer_t stop;      /* the shutdown deadline, and the final check */
    uv_timer_t progress;  /* polls the jobs while any is pending (streams) */
    uv_signal_t hup, term, intr;
    struct MHD_Daemon *mhd;
    struct w3dc_site *site;
    struct w3dc_watch *watch;
    const struct w3dc_config_flags *flags;
    char unix_path[108];
    size_t inflight;      /* requests begun and not completed */
    int rerun;            /* connections were resumed or closed inside MHD_run */
    int stopping;
    struct connection *connections;  /* every open one, for the header deadline */
    uv_timer_t deadlines;            /* checks them once a second */
    unsigned progress_ticks;         /* of the progress timer */
    unsigned idle_s;                 /* MHD's idle timeout, set at start */
    int64_t open_peak;               /* most connections open since the last trim */
    struct request *spare;           /* the last request freed, for the next */
    struct kept *kept;               /* KEPT responses (see kept_slot) */
};

/* A client connection, from accept to close.  Its request, line, headers
 * and body, must be in by `deadline`, else it is shut down: MHD's idle
 * timeout restarts with every byte, so it cannot end a client that
 * dribbles them (slow loris, slow body).  A streamed reply must drain
 * (see drain_stalled), else the connection is shut down too. */
struct connection {
    struct connection *prev, *next;
    struct request *waiting;  /* its request, while suspended for a job */
    MHD_socket fd;
    uint64_t deadline;  /* uv_hrtime(); 0 while a request is answered */
    uint64_t line_ns;   /* when the request line of the current request came */
    int timed_out;
    int corked;         /* TCP_CORK set for the reply being sent */
    int streaming;      /* a produced body (a live stream) is being sent */
    int stalled;        /* shut down for not draining it */
    uint64_t drain_since, drain_mark;  /* see drain_stalled */
};

/* One request, from its first line to its completion. */
struct request {
    struct server *srv;
    struct MHD_Connection *conn;
    char *target;
    const char *raw_target;  /* MHD's, in its line buffer: see target_has_nul */
    struct w3dc_request_state state;
    const char *version;  /* MHD's, valid until completion */
    int started;          /* the access handler has seen it */
    int answered;         /* reply was made from the headers: sent once the body is in */
    int waiting;          /* suspended for a job */
    int orphan;           /* completed while waiting: freed by the wake */
    int abandoned;        /* its client hung up while it waited: closed */
    int status;           /* of the reply queued, 0 before */
    uint64_t bytes;
    uint64_t received;        /* bytes of body */
    uint64_t acked_at_reply;  /* the connection's bytes acknowledged when it was queued */
    uint64_t start_ns;
    unsigned char *body;  /* what the route takes of the body */
    size_t body_cap;
    /* Last: what a new request need not clear (the reply's header storage,
     * the request's path and query buffers). */
    struct w3dc_reply reply;
    struct w3dc_request req;
};

/* A request with its fields cleared, but for the big buffers that are
 * written before they are read (a calloc of them cost more per request
 * than the rest of the dispatch).  The last one freed is taken again:
 * malloc and free of its size cost as much again (glibc consolidates its
 * fast bins for every allocation that large). */
static struct request *request_new(struct server *s)
{
    struct request *rq = s->spare ? s->spare : malloc(sizeof *rq);
    s->spare = NULL;
    if (rq) {
        memset(rq, 0, offsetof(struct request, reply));
        w3dc_reply_init(&rq->reply);
        memset(&rq->req, 0, offsetof(struct w3dc_request, path));
    }
    return rq;
}

static uint64_t header_ns(const struct server *s)
{
    return w3dc_site_config(s->site)->limits.header_timeout_s * (uint64_t)1000000000;
}

static struct connection *connection_of(struct MHD_Connection *c)
{
    const union MHD_ConnectionInfo *info = MHD_get_connection_info(c, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
    return info ? info->socket_context : NULL;
}

static void request_free(struct request *rq)
{
    w3dc_site_release(rq->srv->site, &rq->state);
    w3dc_reply_release(&rq->reply);
    free(rq->body);
    free(rq->target);
    if (rq->srv->spare)
        free(rq);
    else
        rq->srv->spare = rq;
}

/* ---- driving MHD from the loop --------------------------------------------- */

static void drive(struct server *s);

static void on_timer(uv_timer_t *t)
{
    drive(t->data);
}

static void on_poll(uv_poll_t *p, int status, int events)
{
    (void)status;
    (void)events;
    drive(p->data);
}

static void drive(struct server *s)
{
    if (!s->mhd)
        return;
    MHD_run(s->mhd);
    MHD_UNSIGNED_LONG_LONG ms;
    if (s->rerun) {  /* MHD takes resumed connections up in its next run */
        s->rerun = 0;
        uv_timer_start(&s->timer, on_timer, 0, 0);
    } else if (s->mhd && MHD_get_timeout(s->mhd, &ms) == MHD_YES)
        uv_timer_start(&s->timer, on_timer, ms, 0);
    else
        uv_timer_stop(&s->timer);
}

/* libmicrohttpd mallocs a connection's memory pool (pool_bytes: 36 KiB by
 * default, just over glibc's first mmap threshold, which then rises), so a burst of connections leaves their
 * pools in glibc's heap after they close (512 connections: 10 MB), which
 * glibc does not hand back unless the free space is at the heap's top.
 * Once that many connections have gone, the free pages go back. */
#define TRIM_AFTER_CLOSED 64

static void trim_heap(struct server *s)
{
    int64_t open = w3dc_site_metrics(s->site)->connections;
    if (s->open_peak - open < TRIM_AFTER_CLOSED)
        return;
    malloc_trim(0);
    s->open_peak = open;
}

static void kept_sweep(struct server *s, int all);

/* ---- deadlines: a request's reception, a stream's draining ---------------- */

/* glibc's tcp_info ends at tcpi_total_retrans; the kernel's goes on with
 * these (linux/tcp.h, which clashes with netinet/tcp.h; Linux 4.1). */
struct tcp_info_acked {
    struct tcp_info base;
    uint64_t pacing_rate, max_pacing_rate, bytes_acked;
};
_Static_assert(offsetof(struct tcp_info_acked, bytes_acked) == 120, "tcpi_bytes_acked's offset");

/* The bytes of the connection that its client's TCP acknowledged. */
static int tcp_acked(MHD_socket fd, uint64_t *acked)
{
    struct tcp_info_acked ti;
    socklen_t len = sizeof ti;
    if (getsockopt(fd, IPPROTO_TCP, TCP_INFO, &ti, &len) != 0 || len < sizeof ti)
        return -1;  /* not TCP (a Unix socket), or a kernel before 4.1 */
    *acked = ti.bytes_acked;
    return 0;
}

/* A request's body must come at BODY_MIN_RATE at least: its reception has
 * the header time from its request line plus a second for each
 * BODY_MIN_RATE bytes received, counted up to what its route takes (or
 * BODY_FREE_BYTES).  MHD's idle timeout restarts with every byte, so alone
 * it let a body trickle a byte a second for ever (nginx's
 * client_body_timeout, per read, has the same hole).  8 KiB/s is a
 * 64 kbit/s uplink; a live publisher's 1 MiB body gets 128 s more, a body
 * that no route takes 8 s at most. */
#define BODY_MIN_RATE 8192
#define BODY_FREE_BYTES (64 << 10)

static void reception_deadline(struct request *rq, struct connection *k)
{
    uint64_t credited = rq->req.body_limit > BODY_FREE_BYTES ? rq->req.body_limit : BODY_FREE_BYTES;
    if (credited > rq->received)
        credited = rq->received;
    if (k)
        k->deadline = k->line_ns + header_ns(rq->srv) + credited * 1000000000 / BODY_MIN_RATE;
}

/* The whole request is in: no deadline while it is answered. */
static void reception_done(struct connection *k)
{
    if (k)
        k->deadline = 0;
}

/* A streamed reply's client must take what waits for it in the socket:
 * DRAIN_MIN_BYTES (one push block) each limits.timeout_s, or all of it.
 * Else a viewer that never reads holds its connection for good: MHD's
 * idle timeout counts every write into the socket buffers as activity and
 * every frame resumes the stream.  TCP only (a Unix socket has no
 * acknowledgements to count). */
#define DRAIN_MIN_BYTES (16 << 10)

static void drain_start(struct connection *k)
{
    if (!k)
        return;
    k->streaming = 1;
    k->drain_since = uv_hrtime();
    if (tcp_acked(k->fd, &k->drain_mark) != 0)
        k->streaming = 0;
}

static int drain_stalled(const struct server *s, struct connection *k, uint64_t now)
{
    int queued;
    uint64_t acked;
    if (ioctl(k->fd, SIOCOUTQ, &queued) != 0 || tcp_acked(k->fd, &acked) != 0)
        return 0;
    if (queued == 0 || acked - k->drain_mark >= DRAIN_MIN_BYTES) {
        k->drain_since = now;
        k->drain_mark = acked;
        return 0;
    }
    return now - k->drain_since >= s->idle_s * (uint64_t)1000000000;
}

/* Shut down with a reset: its unsent stream is dropped, not left in the
 * kernel with a FIN behind it that the client's closed window never lets
 * through. */
static void drop_stalled(struct connection *k)
{
    struct linger reset = {1, 0};
    k->stalled = 1;
    setsockopt(k->fd, SOL_SOCKET, SO_LINGER, &reset, sizeof reset);
    shutdown(k->fd, SHUT_RDWR);
}

/* Once a second: shuts down the connections whose headers are late (MHD
 * then reads their end of stream and closes them, and reports their
 * request as ended), lets go of the kept responses whose buffer has left
 * its cache, trims the heap after a burst and lets the site end what has
 * timed out (silent live publishers). */

static void on_deadlines(uv_timer_t *t)
{
    struct server *s = t->data;
    kept_sweep(s, 0);
    trim_heap(s);
    w3dc_site_tick(s->site);
    uint64_t now = uv_hrtime();
    int closed = 0;
    for (struct connection *k = s->connections; k; k = k->next)
        if (k->deadline && now >= k->deadline && !k->timed_out) {
            k->timed_out = 1;
            shutdown(k->fd, SHUT_RDWR);
            w3dc_site_metrics(s->site)->header_timeouts++;
            closed = 1;
        } else if (k->streaming && !k->stalled && drain_stalled(s, k, now)) {
            drop_stalled(k);
            closed = 1;
        }
    if (closed && s->mhd)
        uv_timer_start(&s->timer, on_timer, 0, 0);
}

/* ---- requests --------------------------------------------------------------- */

/* The first callback of a request: it sees the raw target, before MHD
 * decodes it (w3dc_http_parse_target does the decoding, refusing escaped
 * slashes and dot segments).  Its result becomes the request's context. */
static void *on_uri(void *cls, const char *uri, struct MHD_Connection *conn)
{
    struct server *s = cls;
    struct request *rq = request_new(s);
    if (!rq)
        return NULL;
    rq->srv = s;
    rq->conn = conn;
    rq->target = strdup(uri ? uri : "");
    rq->raw_target = uri;
    rq->start_ns = uv_hrtime();
    s->inflight++;
    /* The request line is in: its headers have header_timeout_s from now
     * (a keep-alive connection's next request may have less, see
     * on_completed). */
    struct connection *k = connection_of(conn);
    if (k)
        k->line_ns = rq->start_ns;
    if (k && k->deadline > rq->start_ns + header_ns(s))
        k->deadline = rq->start_ns + header_ns(s);
    return rq;
}

static void kick(struct server *s);

/* A job's waiter: the request it suspended is dispatched again. */
static void wake(void *arg)
{
    struct request *rq = arg;
    rq->waiting = 0;
    struct connection *k = rq->orphan ? NULL : connection_of(rq->conn);
    if (k)
        k->waiting = NULL;
    if (rq->orphan) {
        request_free(rq);
        return;
    }
    MHD_resume_connection(rq->conn);
    kick(rq->srv);
}

static void free_buf(void *cls)
{
    w3dc_buf_unref(cls);
}

/* The one reader of a produced body (a decoded form being made, a live
 * stream): it sends what the producer has and, when it has nothing yet,
 * suspends the connection until the producer wakes it. */
struct body_reader {
    struct server *srv;
    struct MHD_Connection *conn;
    struct w3dc_producer producer;
};

static void body_reader_wake(void *arg)
{
    struct body_reader *br = arg;
    MHD_resume_connection(br->conn);
    kick(br->srv);  /* woken from MHD_run too: a request that publishes */
}

static ssize_t body_read(void *cls, uint64_t pos, char *buf, size_t max)
{
    struct body_reader *br = cls;
    struct w3dc_waiter w = {body_reader_wake, br};
    long n = br->producer.read(br->producer.arg, pos, buf, max, &w);
    if (n == 0)
        MHD_suspend_connection(br->conn);
    if (n >= 0)
        return n;
    return n == W3DC_PRODUCED_END ? MHD_CONTENT_READER_END_OF_STREAM
                                  : MHD_CONTENT_READER_END_WITH_ERROR;  /* the body cannot be whole */
}

static void body_reader_free(void *cls)
{
    struct body_reader *br = cls;
    br->producer.free(br->producer.arg);
    free(br);
}

/* True when the peer of fd has closed (or reset) its side: a request it
 * waits for has no one to answer. */
static int peer_gone(MHD_socket fd)
{
    char c;
    ssize_t n = recv(fd, &c, 1, MSG_PEEK | MSG_DONTWAIT);
    return n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR);
}

/* libmicrohttpd does not watch a suspended connection, so a client that
 * hangs up while its request waits for a job would only be noticed once
 * the job is done: the waiting requests' sockets are looked at here, and
 * one whose client is gone leaves its job (which is dropped when nobody
 * else waits for it) and is resumed to be closed. */
static void leave_abandoned(struct server *s)
{
    for (struct connection *k = s->connections; k; k = k->next) {
        struct request *rq = k->waiting;
        if (!rq || !peer_gone(k->fd) || !w3dc_site_leave(s->site, &rq->state, rq))
            continue;
        k->waiting = NULL;
        rq->waiting = 0;
        rq->abandoned = 1;
        MHD_resume_connection(rq->conn);
        kick(s);
    }
}

static void on_progress(uv_timer_t *t)
{
    struct server *s = t->data;
    /* Every 100 ms (10 of the progress ticks). */
    if (++s->progress_ticks % 10 == 0)
        leave_abandoned(s);
    if (w3dc_site_poll(s->site) == 0)
        uv_timer_stop(t);
}

/* The reader of a bodiless reply.  libmicrohttpd never calls it for a
 * 304 (a status without a body); were it called, the error closes the
 * connection rather than send bytes that are not there. */
static ssize_t no_body(void *cls, uint64_t pos, char *buf, size_t max)
{
    (void)cls;
    (void)pos;
    (void)buf;
    (void)max;
    return MHD_CONTENT_READER_END_WITH_ERROR;
}

/* libmicrohttpd sends a file reply's headers (send) and body (sendfile)
 * in two calls and pushes each: two segments, two wake-ups of the client
 * and twice the loopback's receive work.  Corked, they leave as one (what
 * nginx's tcp_nopush does); the cork comes off when the reply is done.
 * A body longer than one of its sendfile calls (MHD_SENFILE_CHUNK_ in
 * 0.9.75) libmicrohttpd corks itself, undoing ours after the headers
 * (strace): corking those would only add two calls. */
#define MHD_SENDFILE_CHUNK (128 * 1024)

static void cork(struct connection *k)
{
    int on = 1;
    if (k && setsockopt(k->fd, IPPROTO_TCP, TCP_CORK, &on, sizeof on) == 0)
        k->corked = 1;
}

static void uncork(struct connection *k)
{
    int off = 0;
    if (k && k->corked) {
        setsockopt(k->fd, IPPROTO_TCP, TCP_CORK, &off, sizeof off);
        k->corked = 0;
    }
}

/* A live viewer's socket send buffer.  The kernel would otherwise grow it
 * to megabytes (loopback's 64 KiB segments), a per-viewer buffer that hides
 * a slow viewer from the stream's window.  Pushed replies also get
 * TCP_NODELAY: a frame is a small write, which Nagle would hold until the
 * previous one is acknowledged, and the viewer delays its ACKs (40 ms on
 * Linux). */
#define PUSH_SNDBUF (32 << 10)

static void push(struct connection *k)
{
    int sndbuf = PUSH_SNDBUF, one = 1;
    if (k) {  /* a failure leaves the kernel's behaviour, which still works */
        setsockopt(k->fd, SOL_SOCKET, SO_SNDBUF, &sndbuf, sizeof sndbuf);
        setsockopt(k->fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    }
}

/* The libmicrohttpd response of a reply (whose body it takes), or NULL. */
static struct MHD_Response *make_response(struct request *rq, struct w3dc_reply *r)
{
    struct MHD_Response *resp;
    switch (r->body) {
    case W3DC_BODY_BUF:
        resp = MHD_create_response_from_buffer_with_free_callback_cls(
            (size_t)r->length, r->buf->data + r->offset, free_buf, r->buf);
        if (resp)
            r->buf = NULL;  /* the response holds that reference now */
        break;
    case W3DC_BODY_PRODUCED: {
        struct body_reader *br = malloc(sizeof *br);
        resp = NULL;
        if (br) {
            *br = (struct body_reader){rq->srv, rq->conn, r->producer};
            resp = MHD_create_response_from_callback(
                r->length == W3DC_LENGTH_UNKNOWN ? MHD_SIZE_UNKNOWN : r->length,
                r->push ? 16 << 10 : 64 << 10, body_read, br, body_reader_free);
            if (resp)
                r->producer = (struct w3dc_producer){0};  /* the reader holds it now */
            else
                free(br);
        }
        if (resp && r->push)
            push(connection_of(rq->conn));
        if (resp)
            drain_start(connection_of(rq->conn));
        break;
    }
    case W3DC_BODY_FD:
        /* sendfile(2): MHD_OPTION_SIGPIPE_HANDLED_BY_APP below allows it. */
        resp = MHD_create_response_from_fd_at_offset64(r->length, r->fd, r->offset);
        if (resp) {
            r->fd = -1;  /* MHD closes it */
            if (r->length <= MHD_SENDFILE_CHUNK)
                cork(connection_of(rq->conn));
        }
        break;
    default:
        /* No body (a 304): the reply's length is that of the entity, which
         * libmicrohttpd sends as Content-Length (RFC 9110 §8.6 allows
         * exactly that) instead of "Content-Length: 0". */
        resp = MHD_create_response_from_callback(r->length, 64, no_body, NULL, NULL);
        break;
    }
    w3dc_reply_release(r);
    /* A 304 carries the length a 200 would have (RFC 9110 §8.6), not the
     * "Content-Length: 0" that libmicrohttpd would give its empty body. */
    for (size_t i = 0; resp && i < r->nheaders; i++)
        MHD_add_response_header(resp, r->headers[i].name, r->headers[i].value);
    return resp;
}

/* ---- responses kept for the next request ------------------------------------ */

/* A reply from a buffer that a cache or the catalog holds (a small file, a
 * decoded form) is the same for every request that gets it: its response
 * is kept and queued again, which saves making it and its headers (three
 * allocations per header) each time; libmicrohttpd counts a response's
 * users and adds Date, Content-Length and Connection per request.  A slot
 * per buffer (by its address); a kept response holds its buffer, so the
 * once-a-second timer drops those that nobody else holds any more (their
 * cache let them go): none outlives its cache by more than a second. */
#define KEPT 16

struct kept {
    struct MHD_Response *resp;
    struct w3dc_buf *buf;  /* the response's reference */
    uint64_t offset, length;
    int status;
    size_t nheaders, used;
    const char *names[W3DC_REPLY_MAX_HEADERS];
    char storage[W3DC_REPLY_HEADER_BYTES];
};

static struct kept *kept_slot(struct server *s, const struct w3dc_buf *b)
{
    return &s->kept[((uintptr_t)b >> 6) % KEPT];
}

/* True when k was made from a reply equal to r (the headers' values are
 * laid out in r->storage in order). */
static int kept_matches(const struct kept *k, const struct w3dc_reply *r)
{
    if (!k->resp || k->buf != r->buf || k->offset != r->offset || k->length != r->length ||
        k->status != r->status || k->nheaders != r->nheaders || k->used != r->used ||
        memcmp(k->storage, r->storage, r->used) != 0)
        return 0;
    for (size_t i = 0; i < r->nheaders; i++)
        if (k->names[i] != r->headers[i].name && strcmp(k->names[i], r->headers[i].name) != 0)
            return 0;
    return 1;
}

static void kept_drop(struct kept *k)
{
    if (k->resp)
        MHD_destroy_response(k->resp);  /* the last user frees it, and its buffer */
    k->resp = NULL;
    k->buf = NULL;
}

/* Keeps resp, just made from r whose body was b. */
static void kept_store(struct kept *k, struct MHD_Response *resp, const struct w3dc_reply *r,
                       struct w3dc_buf *b)
{
    kept_drop(k);
    *k = (struct kept){resp, b, r->offset, r->length, r->status, r->nheaders, r->used, {0}, {0}};
    for (size_t i = 0; i < r->nheaders; i++)
        k->names[i] = r->headers[i].name;
    memcpy(k->storage, r->storage, r->used);
}

/* The kept responses whose buffer only they hold go (all of them at the
 * end). */
static void kept_sweep(struct server *s, int all)
{
    for (struct kept *k = s->kept; k && k < s->kept + KEPT; k++)
        if (k->resp && (all || atomic_load(&k->buf->refs) == 1))
            kept_drop(k);
}

/* Below the loopback's and a typical socket's send buffer. */
#define SHORT_REPLY_BYTES (64 << 10)

static enum MHD_Result queue_reply(struct request *rq, struct w3dc_reply *r)
{
    struct w3dc_buf *b = r->body == W3DC_BODY_BUF ? r->buf : NULL;
    /* Shared: held by a cache or the catalog besides this reply. */
    struct kept *slot = rq->srv->kept && b && atomic_load(&b->refs) > 1 ? kept_slot(rq->srv, b) : NULL;
    int found = slot && kept_matches(slot, r);
    struct MHD_Response *resp = found ? slot->resp : make_response(rq, r);
    if (found)
        w3dc_reply_release(r);
    if (!resp)
        return MHD_NO;
    rq->status = r->status;
    struct connection *k = connection_of(rq->conn);
    /* What the client acknowledged so far, for settle: not asked (a
     * system call) for a reply short enough to go into the socket's buffer
     * at once, which its client cannot cut short. */
    int short_reply = r->length != W3DC_LENGTH_UNKNOWN && r->length <= SHORT_REPLY_BYTES;
    if (!k || short_reply || tcp_acked(k->fd, &rq->acked_at_reply) != 0)
        rq->acked_at_reply = UINT64_MAX;  /* unknown: see settle */
    int head = rq->req.method == W3DC_METHOD_HEAD;
    rq->bytes = head || r->status == 304 || r->length == W3DC_LENGTH_UNKNOWN ? 0 : r->length;
    enum MHD_Result ok = MHD_queue_response(rq->conn, (unsigned)r->status, resp);
    if (slot && !found)
        kept_store(slot, resp, r, b);
    else if (!found)
        MHD_destroy_response(resp);
    return ok;
}

static const char *header(struct MHD_Connection *c, const char *name)
{
    return MHD_lookup_connection_value(c, MHD_HEADER_KIND, name);
}

/* ---- refusals of the request's framing ----------------------------------- */

/* libmicrohttpd hands the target as a C string, so a NUL in it ("GET
 * /healthz\0junk") cut it and the rest was ignored.  In 0.9.75 the
 * version follows the target in MHD's line buffer (the space between them
 * overwritten by a NUL): a target shorter than what lies between the two
 * had a NUL inside.  The distance is checked against the line's bound, so
 * a version kept elsewhere ("" for HTTP/0.9) is no match. */
static int target_has_nul(const struct request *rq, const char *version)
{
    uintptr_t start = (uintptr_t)rq->raw_target, end = start + strlen(rq->target) + 1;
    uintptr_t at = (uintptr_t)version;
    return rq->raw_target && at > end && at - start <= w3dc_site_config(rq->srv->site)->limits.header_bytes;
}

/* The header fields that frame a request, counted. */
struct framing {
    unsigned hosts, lengths, encodings;
    const char *encoding;
};

static enum MHD_Result count_framing(void *cls, enum MHD_ValueKind kind, const char *name,
                                     const char *value)
{
    (void)kind;
    struct framing *f = cls;
    if (strcasecmp(name, "Host") == 0)
        f->hosts++;
    else if (strcasecmp(name, "Content-Length") == 0)
        f->lengths++;
    else if (strcasecmp(name, "Transfer-Encoding") == 0) {
        f->encodings++;
        f->encoding = value;
    }
    return MHD_YES;
}

/* Why the request is refused before any route sees it (and its status),
 * or NULL.  The framing rules are nginx's, where libmicrohttpd is more
 * lenient: a body whose length two fields may tell is request smuggling's
 * tool. */
static const char *framing_refusal(const struct request *rq, const char *version, int *status)
{
    struct MHD_Connection *c = rq->conn;
    const union MHD_ConnectionInfo *info = MHD_get_connection_info(c, MHD_CONNECTION_INFO_REQUEST_HEADER_SIZE);
    struct framing f = {0};
    MHD_get_connection_values(c, MHD_HEADER_KIND, count_framing, &f);
    *status = 400;
    if (info && info->header_size > w3dc_site_config(rq->srv->site)->limits.header_bytes) {
        /* RFC 9110 §15.5.15 when the target is what the site would refuse
         * as too long, else RFC 6585 §5. */
        *status = strlen(rq->target) >= W3DC_HTTP_MAX_PATH ? 414 : 431;
        return "the request line and headers are over limits.header_bytes";
    }
    if (target_has_nul(rq, version))
        return "the request target has a NUL byte";
    /* RFC 9112 §3.2: HTTP/1.0 needs no Host, later versions one. */
    if (!f.hosts && strcmp(version, MHD_HTTP_VERSION_1_0) != 0)
        return "an HTTP/1.1 request needs a Host header";
    if (f.hosts > 1)
        return "more than one Host header";
    /* RFC 9112 §6.3: a length told twice is an unrecoverable error (nginx
     * refuses even two equal ones), and a length with a transfer coding
     * may be refused. */
    if (f.lengths > 1)
        return "more than one Content-Length header";
    if (f.lengths && f.encodings)
        return "Content-Length with Transfer-Encoding";
    /* RFC 9112 §6.1: a transfer coding not understood is a 501; chunked
     * alone is the one we take. */
    if (f.encodings && (f.encodings > 1 || strcasecmp(f.encoding, "chunked") != 0)) {
        *status = 501;
        return "only Transfer-Encoding: chunked is implemented";
    }
    return NULL;
}

/* The request has a body to receive (RFC 9112 §6.3). */
static int has_body(struct MHD_Connection *c)
{
    const char *length = header(c, "Content-Length");
    return header(c, "Transfer-Encoding") || (length && strcmp(length, "0") != 0);
}

/* The request's method and headers, from MHD's. */
static void fill_request(struct request *rq, const char *method, const char *version)
{
    struct w3dc_request *req = &rq->req;
    struct MHD_Connection *conn = rq->conn;
    rq->version = version;
    req->method_name = method;
    req->method = w3dc_http_method(method);
    req->refusal = framing_refusal(rq, version, &req->refusal_status);
    req->if_none_match = header(conn, "If-None-Match");
    req->if_modified_since = header(conn, "If-Modified-Since");
    req->if_range = header(conn, "If-Range");
    req->range = header(conn, "Range");
    req->accept_encoding = header(conn, "Accept-Encoding");
    req->origin = header(conn, "Origin");
    if (req->method & (W3DC_METHOD_POST | W3DC_METHOD_DELETE))  /* a live publisher's */
        req->authorization = header(conn, "Authorization");
}

/* Keeps a body chunk, up to the route's limit (beyond: body_over). */
static int keep_body(struct request *rq, const char *data, size_t n)
{
    struct w3dc_request *req = &rq->req;
    if (req->body_over || n > req->body_limit - req->body_size) {
        req->body_over = req->body_limit > 0;
        return 0;
    }
    if (req->body_size + n > rq->body_cap) {
        size_t cap = rq->body_cap ? rq->body_cap : 4096;
        while (cap < req->body_size + n)
            cap *= 2;
        unsigned char *p = realloc(rq->body, cap);
        if (!p)
            return -1;
        rq->body = p;
        rq->body_cap = cap;
    }
    memcpy(rq->body + req->body_size, data, n);
    req->body_size += n;
    req->body = rq->body;
    return 0;
}

static enum MHD_Result dispatch(struct request *rq)
{
    struct server *s = rq->srv;
    struct w3dc_waiter waiter = {wake, rq};
    w3dc_reply_release(&rq->reply);  /* a dispatch that waited may have begun one */
    w3dc_reply_init(&rq->reply);
    enum w3dc_outcome out = w3dc_site_dispatch(s->site, &rq->req, rq->target, &rq->state,
                                               &rq->reply, &waiter);
    if (out == W3DC_PENDING) {
        rq->waiting = 1;
        struct connection *k = connection_of(rq->conn);
        if (k)
            k->waiting = rq;
        MHD_suspend_connection(rq->conn);
        if (!uv_is_active((uv_handle_t *)&s->progress))
            uv_timer_start(&s->progress, on_progress, 10, 10);
        return MHD_YES;
    }
    if (out == W3DC_BODY)  /* only while the headers alone are in */
        return MHD_YES;
    if (!rq->req.body_read) {  /* answered from the headers: sent once the body is in */
        rq->answered = 1;
        return MHD_YES;
    }
    return queue_reply(rq, &rq->reply);
}

static enum MHD_Result on_request(void *cls, struct MHD_Connection *conn, const char *url,
                                  const char *method, const char *version,
                                  const char *upload_data, size_t *upload_size, void **req_cls)
{
    (void)cls;
    (void)url;  /* decoded by MHD; we parse the raw target instead */
    struct request *rq = *req_cls;
    if (!rq || rq->abandoned)
        return MHD_NO;
    /* The first call comes when the headers are in: libmicrohttpd 0.9.75
     * closes a connection whose response is queued then (the body might
     * not have been read), so the answer waits for the last call, which
     * comes once the whole request is in.  A POST's route sees the headers
     * at the first call, to say whether it takes the body and how much. */
    struct connection *k = connection_of(conn);
    if (!rq->started) {
        rq->started = 1;
        fill_request(rq, method, version);
        if (rq->req.refusal) {  /* answered and closed now, its body unread */
            reception_done(k);
            rq->req.body_read = 1;
            return dispatch(rq);
        }
        if (has_body(conn))
            reception_deadline(rq, k);
        else
            reception_done(k);
        return rq->req.method == W3DC_METHOD_POST ? dispatch(rq) : MHD_YES;
    }
    if (*upload_size) {
        size_t n = *upload_size;
        *upload_size = 0;
        rq->received += n;
        reception_deadline(rq, k);
        return keep_body(rq, upload_data, n) == 0 ? MHD_YES : MHD_NO;
    }
    reception_done(k);
    if (rq->answered)
        return queue_reply(rq, &rq->reply);
    rq->req.body_read = 1;
    return dispatch(rq);
}

/* The client's address: the peer, or the last X-Forwarded-For hop when the
 * peer is a trusted proxy. */
static void client_address(const struct server *s, struct MHD_Connection *c, char *out,
                           size_t size)
{
    const union MHD_ConnectionInfo *info = MHD_get_connection_info(c, MHD_CONNECTION_INFO_CLIENT_ADDRESS);
    const struct sockaddr *sa = info ? info->client_addr : NULL;
    snprintf(out, size, "-");
    if (sa && sa->sa_family == AF_INET)
        inet_ntop(AF_INET, &((const struct sockaddr_in *)sa)->sin_addr, out, (socklen_t)size);
    else if (sa && sa->sa_family == AF_INET6)
        inet_ntop(AF_INET6, &((const struct sockaddr_in6 *)sa)->sin6_addr, out, (socklen_t)size);
    else if (sa && sa->sa_family == AF_UNIX)
        snprintf(out, size, "unix:");
    const struct w3dc_config *cfg = w3dc_site_config(s->site);
    const char *xff = header(c, "X-Forwarded-For");
    for (size_t i = 0; xff && i < cfg->nproxies; i++)
        if (strcmp(cfg->proxies[i], out) == 0) {
            const char *last = strrchr(xff, ',');
            last = last ? last + 1 : xff;
            while (*last == ' ')
                last++;
            snprintf(out, size, "%.*s", (int)strcspn(last, " "), last);
            break;
        }
}

/* The request's line in the access log, when there is one. */
static void log_access(const struct server *s, const struct request *rq)
{
    if (!w3dc_access_enabled())
        return;
    char addr[INET6_ADDRSTRLEN + 8];
    client_address(s, rq->conn, addr, sizeof addr);
    struct w3dc_access a = {
        .addr = addr,
        .method = rq->req.method_name ? rq->req.method_name : "-",
        .target = rq->target,
        .version = rq->version ? rq->version : "HTTP/1.1",
        .referer = header(rq->conn, "Referer"),
        .agent = header(rq->conn, "User-Agent"),
        .status = rq->status,
        .bytes = rq->bytes,
        .seconds = (double)(uv_hrtime() - rq->start_ns) * 1e-9,
    };
    w3dc_access_write(&a);
}

/* What the access log and the metrics say of a request that ended (nginx's
 * rules): 408 when its reception deadline ended it; the status of the
 * reply queued, with the bytes of it that the client acknowledged when
 * the send was cut short or the length was unknown (a stream); when no
 * reply of ours was queued, libmicrohttpd's (the 400, 414 or 431 it
 * answered itself), else 499 for a client that went away before an
 * answer, as when nothing of the reply reached it. */
static void settle(struct request *rq, struct connection *k, enum MHD_RequestTerminationCode toe)
{
    uint64_t acked;
    if (k && k->timed_out) {
        rq->status = 408;
        rq->bytes = 0;
        return;
    }
    if (!rq->status) {
        const union MHD_ConnectionInfo *info = MHD_get_connection_info(rq->conn, MHD_CONNECTION_INFO_HTTP_STATUS);
        rq->status = info && info->http_status ? (int)info->http_status : 499;
        return;
    }
    int cut = toe != MHD_REQUEST_TERMINATED_COMPLETED_OK;
    if (!k || !(cut || k->streaming) || rq->acked_at_reply == UINT64_MAX || tcp_acked(k->fd, &acked) != 0)
        return;  /* whole (or not TCP: the reply's length stands) */
    acked -= rq->acked_at_reply;
    if (cut && acked == 0) {
        rq->status = 499;
        rq->bytes = 0;
    } else if (k->streaming || acked < rq->bytes)
        rq->bytes = acked;  /* the reply's headers included */
}

static void check_stopped(struct server *s);

static void on_completed(void *cls, struct MHD_Connection *conn, void **req_cls,
                         enum MHD_RequestTerminationCode toe)
{
    struct server *s = cls;
    struct request *rq = *req_cls;
    if (!rq)
        return;
    *req_cls = NULL;
    struct connection *k = connection_of(conn);
    uncork(k);
    settle(rq, k, toe);
    if (k) {
        k->waiting = NULL;
        k->streaming = 0;
        /* A keep-alive connection may idle for MHD's timeout, then has the
         * header time for its next request. */
        k->deadline = uv_hrtime() + s->idle_s * (uint64_t)1000000000 + header_ns(s);
    }
    log_access(s, rq);
    w3dc_metrics_request(w3dc_site_metrics(s->site), rq->state.route ? rq->state.route : "none",
                         rq->status, rq->bytes);
    s->inflight--;
    if (rq->waiting && !w3dc_site_leave(s->site, &rq->state, rq))
        rq->orphan = 1;  /* what it waits for still names it: freed by the wake */
    else
        request_free(rq);
    if (s->stopping)
        check_stopped(s);
}

static void on_connection(void *cls, struct MHD_Connection *c, void **socket_ctx,
                          enum MHD_ConnectionNotificationCode code)
{
    struct server *s = cls;
    w3dc_site_metrics(s->site)->connections += code == MHD_CONNECTION_NOTIFY_STARTED ? 1 : -1;
    struct connection *k = *socket_ctx;
    if (code == MHD_CONNECTION_NOTIFY_STARTED) {
        if (w3dc_site_metrics(s->site)->connections > s->open_peak)
            s->open_peak = w3dc_site_metrics(s->site)->connections;
        const union MHD_ConnectionInfo *info = MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD);
        if (!info || !(k = calloc(1, sizeof *k)))
            return;  /* out of memory: this one goes without a deadline */
        k->fd = info->connect_fd;
        k->deadline = uv_hrtime() + header_ns(s);
        k->next = s->connections;
        if (k->next)
            k->next->prev = k;
        s->connections = k;
        *socket_ctx = k;
        return;
    }
    /* MHD takes its listening socket out of its epoll set at the connection
     * or descriptor limit, and puts it back only at the start of a run: one
     * must follow, or with no connection left nothing would wake MHD. */
    s->rerun = 1;
    if (k) {
        if (k->prev)
            k->prev->next = k->next;
        else
            s->connections = k->next;
        if (k->next)
            k->next->prev = k->prev;
        free(k);
        *socket_ctx = NULL;
    }
}

/* ---- the listening socket ---------------------------------------------------- */

static int listen_on(struct server *s, const char *spec)
{
    int fd = -1;
    if (strncmp(spec, "unix:", 5) == 0) {
        struct sockaddr_un un = {.sun_family = AF_UNIX};
        if (strlen(spec + 5) >= sizeof un.sun_path) {
            w3dc_log(W3DC_LOG_ERROR, "listen: unix socket path too long");
            return -1;
        }
        snprintf(un.sun_path, sizeof un.sun_path, "%s", spec + 5);
        unlink(un.sun_path);  /* a stale socket of a previous run */
        if ((fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0)) < 0 ||
            bind(fd, (struct sockaddr *)&un, sizeof un) != 0)
            goto fail;
        snprintf(s->unix_path, sizeof s->unix_path, "%s", un.sun_path);
    } else {
        char host[256];
        const char *colon = strrchr(spec, ':');
        if (!colon || colon == spec || (size_t)(colon - spec) >= sizeof host) {
            w3dc_log(W3DC_LOG_ERROR, "listen: expected ADDR:PORT or unix:PATH, not %s", spec);
            return -1;
        }
        snprintf(host, sizeof host, "%.*s", (int)(colon - spec), spec);
        if (host[0] == '[') {  /* [::1]:8080 */
            memmove(host, host + 1, strlen(host));
            host[strcspn(host, "]")] = '\0';
        }
        struct addrinfo hints = {.ai_socktype = SOCK_STREAM, .ai_flags = AI_PASSIVE}, *ai;
        int rc = getaddrinfo(host, colon + 1, &hints, &ai);
        if (rc != 0) {
            w3dc_log(W3DC_LOG_ERROR, "listen %s: %s", spec, gai_strerror(rc));
            return -1;
        }
        int one = 1;
        if ((fd = socket(ai->ai_family, SOCK_STREAM | SOCK_CLOEXEC, 0)) < 0 ||
            setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0 ||
            bind(fd, ai->ai_addr, ai->ai_addrlen) != 0) {
            freeaddrinfo(ai);
            goto fail;
        }
        freeaddrinfo(ai);
    }
    if (listen(fd, 1024) != 0 || fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK) != 0)
        goto fail;
    return fd;
fail:
    w3dc_log(W3DC_LOG_ERROR, "listen %s: %s", spec, strerror(errno));
    if (fd >= 0)
        close(fd);
    return -1;
}

/* ---- signals and shutdown ----------------------------------------------------- */

static void close_handle(uv_handle_t *h, void *arg)
{
    (void)arg;
    if (!uv_is_closing(h))
        uv_close(h, NULL);
}

static void finish(uv_timer_t *t)
{
    struct server *s = t->data;
    if (s->mhd) {
        MHD_stop_daemon(s->mhd);  /* closes the idle keep-alive connections */
        s->mhd = NULL;
    }
    w3dc_watch_close(s->watch);
    s->watch = NULL;
    /* Every handle closes; jobs still running keep the loop alive until
     * their completion, which frees their orphaned requests. */
    uv_walk(&s->loop, close_handle, NULL);
}

static void check_stopped(struct server *s)
{
    if (s->inflight == 0 && w3dc_site_busy(s->site) == 0)
        uv_timer_start(&s->stop, finish, 0, 0);  /* not from inside MHD */
}

static void on_term(uv_signal_t *sig, int signum)
{
    struct server *s = sig->data;
    if (s->stopping)
        return;
    s->stopping = 1;
    w3dc_log(W3DC_LOG_INFO, "signal %d: stopping (%zu requests in flight)", signum, s->inflight);
    MHD_socket fd = MHD_quiesce_daemon(s->mhd);
    if (fd != MHD_INVALID_SOCKET)
        close(fd);
    w3dc_site_stop(s->site);  /* live viewers' responses end */
    if (s->unix_path[0])
        unlink(s->unix_path);
    uv_timer_start(&s->stop, finish, w3dc_site_config(s->site)->limits.shutdown_s * 1000u, 0);
    check_stopped(s);
}

static void rewatch(struct server *s)
{
    size_t n;
    char *const *folders = w3dc_site_folders(s->site, &n);
    w3dc_watch_set(s->watch, folders, n);
}

static void on_change(void *arg)
{
    struct server *s = arg;
    char err[512];
    if (w3dc_site_rescan(s->site, err, sizeof err) != 0)
        w3dc_log(W3DC_LOG_ERROR, "rescan: %s (the previous catalog stays)", err);
    rewatch(s);
}

static void on_hup(uv_signal_t *sig, int signum)
{
    (void)signum;
    struct server *s = sig->data;
    struct w3dc_config cfg;
    char err[512];
    if (w3dc_config_load(&cfg, s->flags, err, sizeof err) != 0) {
        w3dc_log(W3DC_LOG_ERROR, "SIGHUP: config: %s (the previous configuration stays)", err);
        return;
    }
    if (w3dc_site_configure(s->site, &cfg, err, sizeof err) != 0) {
        w3dc_log(W3DC_LOG_ERROR, "SIGHUP: %s (the previous configuration stays)", err);
        return;
    }
    w3dc_log_set_level(cfg.log_level);
    if (w3dc_access_open(cfg.access_log) != 0)
        w3dc_log(W3DC_LOG_ERROR, "access_log %s: %s", cfg.access_log, strerror(errno));
    if (cfg.cache_dir[0] && w3dc_disk_cache_bound(cfg.cache_dir, cfg.limits.disk_cache_bytes, NULL) != 0)
        w3dc_log(W3DC_LOG_WARN, "disk cache %s: cannot bound it", cfg.cache_dir);
    rewatch(s);
    w3dc_log(W3DC_LOG_INFO, "SIGHUP: configuration and catalog reloaded");
}

/* Resumed connections: MHD picks them up in its next MHD_run, which must
 * come now, not at MHD's next timeout (drive() would set that after the
 * MHD_run this is called from). */
static void kick(struct server *s)
{
    s->rerun = 1;
    uv_timer_start(&s->timer, on_timer, 0, 0);
}

/* ---- run ------------------------------------------------------------------------- */

/* The connection's memory pool holds the request line and headers, about
 * 48 bytes of MHD's per header field beside their bytes, and the reply's
 * headers: twice limits.header_bytes and 4 KiB.  The limit itself is
 * framing_refusal's (431), exact; MHD refuses past its pool only (414 or
 * 431).  Sized as header_bytes + 4 KiB, MHD took heads up to 3.8 KiB over
 * the limit, and near its top had no room left for the reply. */
static size_t pool_bytes(const struct w3dc_config *cfg)
{
    return (size_t)(2 * cfg->limits.header_bytes + 4096);
}

int w3dc_server_run(const struct w3dc_config *cfg, const struct w3dc_config_flags *flags)
{
    /* The pool's size is read once, when libuv first uses the pool. */
    char threads[16];
    snprintf(threads, sizeof threads, "%u", cfg->threads);
    setenv("UV_THREADPOOL_SIZE", threads, 1);
    /* A client that goes away makes write/sendfile fail with EPIPE, not kill us. */
    signal(SIGPIPE, SIG_IGN);
    w3dc_log_set_level(cfg->log_level);
    if (w3dc_access_open(cfg->access_log) != 0)
        w3dc_log(W3DC_LOG_ERROR, "access_log %s: %s", cfg->access_log, strerror(errno));

    struct server s = {.flags = flags};
    char err[512];
    int rc = 1, fd = -1;
    if (uv_loop_init(&s.loop) != 0)
        return 1;
    if (!(s.site = w3dc_site_new(cfg, &s.loop, err, sizeof err))) {
        w3dc_log(W3DC_LOG_ERROR, "%s", err);
        goto done;
    }
    if ((fd = listen_on(&s, cfg->listen)) < 0)
        goto done;
    s.kept = calloc(KEPT, sizeof *s.kept);  /* without: every response is made anew */
    s.mhd = MHD_start_daemon(
        MHD_USE_EPOLL | MHD_ALLOW_SUSPEND_RESUME | MHD_USE_TURBO, 0, NULL, NULL, on_request, &s,
        MHD_OPTION_LISTEN_SOCKET, fd,
        MHD_OPTION_URI_LOG_CALLBACK, on_uri, &s,
        MHD_OPTION_NOTIFY_COMPLETED, on_completed, &s,
        MHD_OPTION_NOTIFY_CONNECTION, on_connection, &s,
        MHD_OPTION_CONNECTION_LIMIT, (unsigned)cfg->limits.connections,
        MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)cfg->limits.timeout_s,
        MHD_OPTION_CONNECTION_MEMORY_LIMIT, pool_bytes(cfg),
        MHD_OPTION_SIGPIPE_HANDLED_BY_APP, 1,
        MHD_OPTION_END);
    if (!s.mhd) {
        w3dc_log(W3DC_LOG_ERROR, "libmicrohttpd did not start");
        close(fd);
        goto done;
    }
    const union MHD_DaemonInfo *info = MHD_get_daemon_info(s.mhd, MHD_DAEMON_INFO_EPOLL_FD);
    uv_poll_init(&s.loop, &s.poll, info->epoll_fd);
    uv_poll_start(&s.poll, UV_READABLE, on_poll);
    uv_timer_init(&s.loop, &s.timer);
    uv_timer_init(&s.loop, &s.stop);
    uv_timer_init(&s.loop, &s.progress);
    s.poll.data = s.timer.data = s.stop.data = s.progress.data = &s;
    uv_signal_init(&s.loop, &s.hup);
    uv_signal_init(&s.loop, &s.term);
    uv_signal_init(&s.loop, &s.intr);
    s.hup.data = s.term.data = s.intr.data = &s;
    uv_signal_start(&s.hup, on_hup, SIGHUP);
    uv_signal_start(&s.term, on_term, SIGTERM);
    uv_signal_start(&s.intr, on_term, SIGINT);
    if (!(s.watch = w3dc_watch_new(&s.loop, cfg->watch_debounce_ms, on_change, &s))) {
        w3dc_log(W3DC_LOG_ERROR, "out of memory");
        goto done;
    }
    rewatch(&s);
    s.idle_s = cfg->limits.timeout_s;
    uv_timer_init(&s.loop, &s.deadlines);
    s.deadlines.data = &s;
    uv_timer_start(&s.deadlines, on_deadlines, 1000, 1000);
    w3dc_log(W3DC_LOG_INFO, "listening on %s (%u pool threads, %u decode jobs)", cfg->listen,
             cfg->threads, cfg->decode_jobs);
    drive(&s);
    uv_run(&s.loop, UV_RUN_DEFAULT);
    rc = 0;
done:
    if (s.site)
        w3dc_site_stop(s.site);
    if (s.mhd)
        MHD_stop_daemon(s.mhd);
    s.mhd = NULL;
    kept_sweep(&s, 1);
    free(s.kept);
    w3dc_watch_close(s.watch);
    uv_walk(&s.loop, close_handle, NULL);
    uv_run(&s.loop, UV_RUN_DEFAULT);  /* the close callbacks */
    w3dc_site_free(s.site);
    free(s.spare);
    uv_loop_close(&s.loop);
    w3dc_access_close();
    return rc;
}
