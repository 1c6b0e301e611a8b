/* w3dc live PACKAGE.json --clip NAME --url URL --token T [--fps N] [--loop]
 * [--seconds S] [--id ID] [--trace FILE]: replays a packaged clip in real
 * time to a w3dc-server as a live stream (docs/HTTP.md "Streaming").
 *
 * The .bba is split with the bba decoder into its header and frames; the
 * header goes first (numOutputFrames set to 0, "unknown (live)", BBA.md
 * §5.2), then one POST per frame at the time the frame is shown (§5.6:
 * output frame j at j / fps seconds), then a DELETE that ends the stream.
 * A server that cannot take a request now (503: its live backend, Redis,
 * is down; no answer: an instance went away) gets it again after a pause
 * that doubles from RETRY_FIRST_MS to RETRY_MAX_MS; a stream the server
 * no longer has (404: it ended while the backend was away) is started
 * again with its header, and goes on at the next I-frame (BBA.md §5.4).
 * HTTP/1.1 over one keep-alive TCP connection, written here: libcurl is
 * not a dependency of w3dc. */
#include <errno.h>
#include <inttypes.h>
#include <libgen.h>
#include <netdb.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "bba.h"
#include "cli.h"
#include "commands.h"
#include "package.h"

static void usage(FILE *out)
{
    fputs("usage: w3dc live PACKAGE.json --clip NAME --url URL --token T [--fps N] [--loop]\n"
          "                 [--seconds S] [--id ID] [--trace FILE]\n\n"
          "Publishes the clip NAME of the package to the server at URL\n"
          "(http://HOST:PORT) as the live stream /live/ID/NAME, in real time: the\n"
          "BBA header, then each frame when it is due, then DELETE, which ends the\n"
          "stream (the server records it as NAME-live.bba in the package folder).\n\n"
          "  --token T    the server's publisher token (default: $W3DC_LIVE_TOKEN)\n"
          "  --fps N      output frames per second (default: the clip's frame rate)\n"
          "  --loop       start over after the last frame (until --seconds or a signal)\n"
          "  --seconds S  stop after S seconds\n"
          "  --id ID      the stream's id (default: the package's folder name)\n"
          "  --trace FILE write 'SEQ UNIX_NS' for each frame when it was sent\n",
          out);
}

static volatile sig_atomic_t stop_signal;

static void on_signal(int sig)
{
    stop_signal = sig;
}

/* ---- a minimal HTTP/1.1 client --------------------------------------------------------- */

struct client {
    char host[256], port[16];
    const char *token;
    int fd;
};

static int client_connect(struct client *c)
{
    struct addrinfo hints = {.ai_socktype = SOCK_STREAM}, *ai;
    int rc = getaddrinfo(c->host, c->port, &hints, &ai);
    if (rc != 0) {
        fprintf(stderr, "w3dc live: %s: %s\n", c->host, gai_strerror(rc));
        return -1;
    }
    c->fd = socket(ai->ai_family, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (c->fd < 0 || connect(c->fd, ai->ai_addr, ai->ai_addrlen) != 0) {
        fprintf(stderr, "w3dc live: connect %s:%s: %s\n", c->host, c->port, strerror(errno));
        if (c->fd >= 0)
            close(c->fd);
        c->fd = -1;
    }
    freeaddrinfo(ai);
    return c->fd < 0 ? -1 : 0;
}

/* more: more bytes follow at once (MSG_MORE: the request head and its body
 * leave in one segment, not two that Nagle and delayed ACKs hold up). */
static int send_all(int fd, const void *data, size_t size, int more)
{
    const char *p = data;
    while (size) {
        ssize_t n = send(fd, p, size, MSG_NOSIGNAL | (more ? MSG_MORE : 0));
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return -1;
        p += n;
        size -= (size_t)n;
    }
    return 0;
}

/* Reads one response: status line, headers, and a Content-Length body
 * (its start is kept in msg for error reports).  Returns the status, 0
 * when the connection closed before a response, -1 on a malformed one. */
static int read_response(struct client *c, char *msg, size_t msgsize)
{
    char buf[8192];
    size_t have = 0;
    char *end = NULL;
    while (!end) {
        if (have == sizeof buf - 1)
            return -1;
        ssize_t n = recv(c->fd, buf + have, sizeof buf - 1 - have, 0);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return have ? -1 : 0;
        have += (size_t)n;
        buf[have] = '\0';
        end = strstr(buf, "\r\n\r\n");
    }
    int status;
    if (sscanf(buf, "HTTP/1.%*d %d", &status) != 1)
        return -1;
    size_t length = 0, body = (size_t)(end + 4 - buf);
    int close_after = 0;
    for (char *line = strstr(buf, "\r\n"); line && line < end; line = strstr(line + 2, "\r\n")) {
        if (strncasecmp(line + 2, "Content-Length:", 15) == 0)
            length = strtoul(line + 17, NULL, 10);
        else if (strncasecmp(line + 2, "Connection: close", 17) == 0)
            close_after = 1;
    }
    size_t got = have - body;
    snprintf(msg, msgsize, "%.*s", (int)(got < length ? got : length), buf + body);
    while (got < length) {  /* the rest of the body: dropped */
        ssize_t n = recv(c->fd, buf, sizeof buf < length - got ? sizeof buf : length - got, 0);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return -1;
        got += (size_t)n;
    }
    if (close_after) {
        close(c->fd);
        c->fd = -1;
    }
    msg[strcspn(msg, "\n")] = '\0';
    return status;
}

/* One request; a keep-alive connection the server closed meanwhile is
 * opened again once.  Returns the status or -1. */
static int client_call(struct client *c, const char *method, const char *path, const void *body,
                       size_t size, char *msg, size_t msgsize)
{
    char head[1024];
    int n = snprintf(head, sizeof head,
                     "%s %s HTTP/1.1\r\nHost: %s:%s\r\nAuthorization: Bearer %s\r\n"
                     "Content-Type: application/octet-stream\r\nContent-Length: %zu\r\n\r\n",
                     method, path, c->host, c->port, c->token, size);
    if (n < 0 || (size_t)n >= sizeof head)
        return -1;
    for (int attempt = 0; attempt < 2; attempt++) {
        if (c->fd < 0 && client_connect(c) != 0)
            return -1;
        int status = -1;
        if (send_all(c->fd, head, (size_t)n, size > 0) == 0 && send_all(c->fd, body, size, 0) == 0)
            status = read_response(c, msg, msgsize);
        if (status > 0)
            return status;
        close(c->fd);
        c->fd = -1;
        if (status < 0 && attempt == 0 && errno != EPIPE && errno != ECONNRESET)
            break;
    }
    fprintf(stderr, "w3dc live: %s %s: no answer from the server\n", method, path);
    return -1;
}

#define RETRY_FIRST_MS 100
#define RETRY_MAX_MS 5000
#define DELETE_RETRY_S 30  /* the end is retried this long (else the lease ends it) */

static uint64_t now_ns(clockid_t clock);

/* client_call, again after a pause while the server answers 502 or 503
 * or not at all, until a signal or the monotonic time end. */
static int call_retrying(struct client *c, const char *method, const char *path, const void *body,
                         size_t size, char *msg, size_t msgsize, uint64_t end)
{
    unsigned pause_ms = RETRY_FIRST_MS;
    for (;;) {
        int status = client_call(c, method, path, body, size, msg, msgsize);
        if ((status > 0 && status != 502 && status != 503) || stop_signal ||
            now_ns(CLOCK_MONOTONIC) + pause_ms * 1000000ull >= end)
            return status;
        fprintf(stderr, "w3dc live: %s %s: %s: again in %u ms\n", method, path,
                status > 0 ? msg : "no answer", pause_ms);
        struct timespec ts = {pause_ms / 1000, (long)(pause_ms % 1000) * 1000000};
        nanosleep(&ts, NULL);  /* EINTR: a signal */
        pause_ms = 2 * pause_ms < RETRY_MAX_MS ? 2 * pause_ms : RETRY_MAX_MS;
    }
}

/* ---- the clip -------------------------------------------------------------------------------- */

struct clip {
    unsigned char *data;
    size_t size, header_size;
    size_t nframes;
    size_t *offset;     /* frame k is data[offset[k], offset[k + 1]) */
    uint64_t *shown;    /* output frame index at which frame k is shown */
    uint64_t outputs;   /* output frames of one pass */
    double fps;
};

static int clip_load(struct clip *cl, const char *package, const char *name)
{
    unsigned char *json = NULL;
    size_t size, used;
    struct w3dc_package pkg = {0};
    struct w3dc_bba_decoder dec;
    struct w3dc_bba_frame fr;
    char dir[4096], path[4096];
    const char *file = NULL;
    int rc = -1;
    if (w3dc_cli_read_file(package, &json, &size) != 0)
        return -1;
    snprintf(dir, sizeof dir, "%s", package);
    if (w3dc_package_parse((const char *)json, size, NULL, &pkg, NULL) != W3DC_PACKAGE_OK) {
        fprintf(stderr, "w3dc live: %s: not a valid package (see w3dc check)\n", package);
        goto done;
    }
    for (size_t i = 0; i < pkg.shape_count && !file; i++)
        for (size_t k = 0; pkg.shapes[i].animation && k < pkg.shapes[i].animation->stream_count; k++)
            if (strcmp(pkg.shapes[i].animation->streams[k].name, name) == 0)
                file = pkg.shapes[i].animation->streams[k].file_name;
    if (!file) {
        /* Name the clips there are, so the next try can be right. */
        size_t n = 0;
        fprintf(stderr, "w3dc live: %s: no clip named %s; ", package, name);
        for (size_t i = 0; i < pkg.shape_count; i++)
            for (size_t k = 0; pkg.shapes[i].animation && k < pkg.shapes[i].animation->stream_count; k++)
                fprintf(stderr, "%s%s", n++ ? ", " : "its clips: ", pkg.shapes[i].animation->streams[k].name);
        fputs(n ? "\n" : "it has no clips\n", stderr);
        goto done;
    }
    if (w3dc_package_resolve(dirname(dir), file, path, sizeof path) != W3DC_PACKAGE_OK ||
        w3dc_cli_read_file(path, &cl->data, &cl->size) != 0)
        goto done;
    int r = w3dc_bba_decoder_init(&dec, cl->data, cl->size, NULL, &cl->header_size);
    if (r != W3DC_BBA_OK) {
        fprintf(stderr, "w3dc live: %s: %s\n", path, w3dc_bba_strerror(r));
        goto done;
    }
    cl->fps = (double)dec.header.fps_num / dec.header.fps_den;
    /* A frame is 5 bytes at least: a bound on the count for the tables. */
    size_t most = (cl->size - cl->header_size) / 5 + 1;
    if (!(cl->offset = malloc((most + 1) * sizeof *cl->offset)) ||
        !(cl->shown = malloc(most * sizeof *cl->shown))) {
        fputs("w3dc live: out of memory\n", stderr);
        w3dc_bba_decoder_free(&dec);
        goto done;
    }
    size_t off = cl->header_size;
    while (off < cl->size) {
        r = w3dc_bba_decode_frame(&dec, cl->data + off, cl->size - off, &used, &fr);
        if (r != W3DC_BBA_OK)
            break;
        cl->offset[cl->nframes] = off;
        cl->outputs += fr.key_frame_index;  /* interpolated before this key, §5.6 */
        cl->shown[cl->nframes++] = cl->outputs++;
        off += used;
    }
    if (r == W3DC_BBA_OK)
        r = w3dc_bba_decoder_finish(&dec);
    w3dc_bba_decoder_free(&dec);
    if (r != W3DC_BBA_OK) {
        fprintf(stderr, "w3dc live: %s: frame %zu: %s\n", path, cl->nframes,
                r == W3DC_BBA_NEED_MORE ? w3dc_bba_strerror(W3DC_BBA_TRUNCATED) : w3dc_bba_strerror(r));
        goto done;
    }
    cl->offset[cl->nframes] = off;
    /* numOutputFrames = 0: a live stream's length is unknown (§5.2). */
    memset(cl->data + 16, 0, 4);
    rc = 0;
done:
    w3dc_package_free(&pkg);
    free(json);
    return rc;
}

static void clip_free(struct clip *cl)
{
    free(cl->data);
    free(cl->offset);
    free(cl->shown);
}

/* ---- the command ---------------------------------------------------------------------------- */

static uint64_t now_ns(clockid_t clock)
{
    struct timespec ts;
    clock_gettime(clock, &ts);
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

static void sleep_until(uint64_t t)
{
    struct timespec ts = {(time_t)(t / 1000000000u), (long)(t % 1000000000u)};
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);  /* EINTR: a signal */
}

/* http://HOST[:PORT][/] into c. */
static int parse_url(struct client *c, const char *url)
{
    if (strncmp(url, "http://", 7) != 0)
        return -1;
    url += 7;
    size_t n = strcspn(url, "/");
    if (url[n] && strcmp(url + n, "/") != 0)
        return -1;
    const char *colon = memchr(url, ':', n);
    size_t hn = colon ? (size_t)(colon - url) : n;
    if (hn == 0 || hn >= sizeof c->host || (colon && (n - hn - 1 == 0 || n - hn - 1 >= sizeof c->port)))
        return -1;
    memcpy(c->host, url, hn);
    c->host[hn] = '\0';
    snprintf(c->port, sizeof c->port, "%.*s", colon ? (int)(n - hn - 1) : 2, colon ? colon + 1 : "80");
    return 0;
}

/* The command line: the package, the clip, the server and the stream's
 * schedule. */
struct options {
    const char *package, *name, *url, *id, *trace_path;
    double fps, seconds;  /* 0: the clip's rate; no end */
    int loop;
};

/* Reads the command line into o, and c's server and token: 0, or the
 * command's exit status when it is done (--help: 0; a usage error,
 * said: 2). */
static int parse_options(int argc, char **argv, struct options *o, struct client *c)
{
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : "";
        int takes = 1;  /* the option's value is argv[i + 1] */
        if (w3dc_cli_is_help(a)) {
            usage(stdout);
            return 0;
        } else if (strcmp(a, "--loop") == 0) {
            o->loop = 1, takes = 0;
        } else if (a[0] != '-' && !o->package) {
            o->package = a, takes = 0;
        } else if (i + 1 == argc) {
            a = "";  /* an option without its value */
        } else if (strcmp(a, "--clip") == 0) {
            o->name = v;
        } else if (strcmp(a, "--url") == 0) {
            o->url = v;
        } else if (strcmp(a, "--token") == 0) {
            c->token = v;
        } else if (strcmp(a, "--id") == 0) {
            o->id = v;
        } else if (strcmp(a, "--trace") == 0) {
            o->trace_path = v;
        } else if (strcmp(a, "--fps") == 0) {
            o->fps = atof(v);
            a = o->fps > 0 && o->fps <= 1000 ? a : "";
        } else if (strcmp(a, "--seconds") == 0) {
            o->seconds = atof(v);
            a = o->seconds > 0 ? a : "";
        } else {
            a = "";
        }
        if (!a[0]) {
            fprintf(stderr, "w3dc live: bad argument %s\n", argv[i]);
            usage(stderr);
            return 2;
        }
        i += takes;
    }
    if (!o->package || !o->name || !o->url || parse_url(c, o->url) != 0) {
        fputs("w3dc live: expected PACKAGE.json, --clip NAME and --url http://HOST:PORT\n", stderr);
        usage(stderr);
        return 2;
    }
    if (!c->token || !c->token[0]) {
        fputs("w3dc live: no token (--token T or $W3DC_LIVE_TOKEN)\n", stderr);
        return 2;
    }
    return -1;
}

/* Starts (or starts again) the stream at path with the clip's header:
 * 0, or -1 when the server refused it (said) or is gone. */
static int start_stream(struct client *c, const char *path, const struct clip *cl, uint64_t end)
{
    char msg[256];
    int status = call_retrying(c, "POST", path, cl->data, cl->header_size, msg, sizeof msg, end);
    if (status == 201)
        return 0;
    if (status > 0)
        fprintf(stderr, "w3dc live: POST %s: %d %s\n", path, status, msg);
    return -1;
}

struct tally {
    uint64_t sent, refused;
};

/* Sends the clip's frames at fps from start on (over and over with
 * o->loop) until end or a signal; a stream the server dropped is started
 * again, from its next I-frame.  Returns 0, or -1 when the server is gone
 * or refuses the stream. */
static int publish(struct client *c, const struct clip *cl, const char *path,
                   const struct options *o, double fps, uint64_t start, uint64_t end,
                   FILE *trace, struct tally *t)
{
    char msg[256];
    int need_i = 0;  /* started again: P-frames wait for the next I-frame */
    for (uint64_t pass = 0; !stop_signal; pass++) {
        for (size_t k = 0; k < cl->nframes && !stop_signal; k++) {
            uint64_t due = start + (uint64_t)((double)(pass * cl->outputs + cl->shown[k]) * 1e9 / fps);
            if (due >= end)
                return 0;
            uint64_t now = now_ns(CLOCK_MONOTONIC);
            if (now > due + (uint64_t)(1e9 / fps)) {
                /* Late by more than a frame (a slow server or machine):
                 * the schedule moves on rather than send a burst. */
                start += now - due;
                due = now;
            }
            sleep_until(due);
            if (stop_signal)
                break;
            /* frameType follows frameSize (BBA.md §5.3) */
            int is_i = cl->data[cl->offset[k] + 4] == W3DC_BBA_FRAME_I;
            if (need_i && !is_i)
                continue;
            need_i = 0;
            if (trace)
                fprintf(trace, "%" PRIu64 " %" PRIu64 "\n", t->sent + t->refused, now_ns(CLOCK_REALTIME));
            const unsigned char *frame = cl->data + cl->offset[k];
            size_t size = cl->offset[k + 1] - cl->offset[k];
            int status = call_retrying(c, "POST", path, frame, size, msg, sizeof msg, end);
            if (status == 404) {
                fprintf(stderr, "w3dc live: frame %zu: %s: starting the stream again\n", k, msg);
                if (start_stream(c, path, cl, end) != 0)
                    return -1;
                need_i = !is_i;
                if (need_i)
                    continue;
                status = call_retrying(c, "POST", path, frame, size, msg, sizeof msg, end);
            }
            if (status < 0)
                return -1;
            if (status == 204) {
                t->sent++;
            } else {
                t->refused++;
                fprintf(stderr, "w3dc live: frame %zu: %d %s\n", k, status, msg);
            }
        }
        if (!o->loop)
            break;
    }
    return 0;
}

int w3dc_cmd_live(int argc, char **argv)
{
    struct options o = {0};
    struct client c = {.fd = -1, .token = getenv("W3DC_LIVE_TOKEN")};
    int rc = parse_options(argc, argv, &o, &c);
    if (rc >= 0)
        return rc;
    struct clip cl = {0};
    struct tally t = {0};
    char path[512], base[4096], msg[256];
    const char *id = o.id;
    FILE *trace = NULL;
    rc = 1;
    if (clip_load(&cl, o.package, o.name) != 0)
        goto done;
    if (!id) {
        snprintf(base, sizeof base, "%s", o.package);
        id = basename(dirname(base));
    }
    if ((size_t)snprintf(path, sizeof path, "/live/%s/%s", id, o.name) >= sizeof path) {
        fprintf(stderr, "w3dc live: the object id and clip name make a path over %zu bytes\n", sizeof path);
        goto done;
    }
    if (o.trace_path && !(trace = w3dc_cli_open_output(o.trace_path)))
        goto done;
    struct sigaction sa = {.sa_handler = on_signal};
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    uint64_t start = now_ns(CLOCK_MONOTONIC);
    uint64_t end = o.seconds > 0 ? start + (uint64_t)(o.seconds * 1e9) : UINT64_MAX;
    if (start_stream(&c, path, &cl, end) != 0 ||
        publish(&c, &cl, path, &o, o.fps > 0 ? o.fps : cl.fps, start, end, trace, &t) != 0)
        goto done;
    int status = call_retrying(&c, "DELETE", path, "", 0, msg, sizeof msg,
                               now_ns(CLOCK_MONOTONIC) + DELETE_RETRY_S * 1000000000ull);
    if (status != 200) {
        if (status > 0)
            fprintf(stderr, "w3dc live: DELETE %s: %d %s\n", path, status, msg);
        goto done;
    }
    fprintf(stderr, "w3dc live: %s: %" PRIu64 " frames sent, %" PRIu64 " refused: %s\n", path,
            t.sent, t.refused, msg);
    rc = t.refused ? 1 : 0;
done:
    if (trace && trace != stdout)
        fclose(trace);
    if (c.fd >= 0)
        close(c.fd);
    clip_free(&cl);
    return rc;
}
