/* Live streams through Redis: connections, scripts, the reader (live_redis.h). */
#include "live_redis.h"

#include <hiredis/adapters/libuv.h>
#include <hiredis/async.h>
#include <hiredis/hiredis.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <uv.h>

#include "log.h"

#define HASH "w3dc:live"
#define PREFIX "w3dc:live:"
#define READ_BLOCK_MS "1000"  /* the reader's XREAD returns at least this often */
#define READ_COUNT "1024"     /* entries per stream per XREAD */
#define ENDED_TTL_S "60"      /* an ended generation stays for late readers */

/* Ends generation g of stream n (ARGV[1] = prefix): its last entry, then
 * its keys expire.  Shared by END and TICK. */
#define LUA_END                                                                   \
    "local function finish(n, g)\n"                                              \
    "  if redis.call('HGET', '" HASH "', n) ~= g then return 0 end\n"           \
    "  redis.call('HDEL', '" HASH "', n)\n"                                      \
    "  local s = ARGV[1] .. n .. ':' .. g\n"                                     \
    "  redis.call('XADD', s, '*', 'e', '')\n"                                    \
    "  redis.call('EXPIRE', s, " ENDED_TTL_S ")\n"                               \
    "  redis.call('EXPIRE', s .. ':header', " ENDED_TTL_S ")\n"                  \
    "  redis.call('DEL', ARGV[1] .. n .. ':lease')\n"                            \
    "  return 1\n"                                                               \
    "end\n"

/* ARGV: prefix, name, header, idle_s, max_streams. */
static const char lua_start[] =
    "if redis.call('HEXISTS', '" HASH "', ARGV[2]) == 1 then return -2 end\n"
    "if redis.call('HLEN', '" HASH "') >= tonumber(ARGV[5]) then return -3 end\n"
    "local g = tostring(redis.call('INCR', '" PREFIX "gen'))\n"
    "redis.call('SET', ARGV[1] .. ARGV[2] .. ':' .. g .. ':header', ARGV[3])\n"
    "redis.call('SET', ARGV[1] .. ARGV[2] .. ':lease', g, 'EX', ARGV[4])\n"
    "redis.call('HSET', '" HASH "', ARGV[2], g)\n"
    "return tonumber(g)\n";

/* ARGV: prefix, name, gen, window, idle_s, fps, frames...  The rate counts
 * in Redis's clock, the same for every instance. */
static const char lua_add[] =
    "local n, g = ARGV[2], ARGV[3]\n"
    "if redis.call('HGET', '" HASH "', n) ~= g then return -4 end\n"
    "redis.call('SET', ARGV[1] .. n .. ':lease', g, 'EX', ARGV[5])\n"
    "local count = #ARGV - 6\n"
    "local rk = ARGV[1] .. n .. ':rate:' .. redis.call('TIME')[1]\n"
    "if redis.call('INCRBY', rk, count) > tonumber(ARGV[6]) then\n"
    "  redis.call('DECRBY', rk, count)\n"
    "  return -5\n"
    "end\n"
    "redis.call('EXPIRE', rk, 2)\n"
    "local ids = {}\n"
    "for i = 7, #ARGV do\n"
    "  ids[#ids + 1] = redis.call('XADD', ARGV[1] .. n .. ':' .. g, 'MAXLEN', '~', ARGV[4],"
    " '*', 'f', ARGV[i])\n"
    "end\n"
    "return ids\n";

/* ARGV: prefix, name, gen, idle_s. */
static const char lua_renew[] =
    "if redis.call('HGET', '" HASH "', ARGV[2]) == ARGV[3] then\n"
    "  redis.call('SET', ARGV[1] .. ARGV[2] .. ':lease', ARGV[3], 'EX', ARGV[4])\n"
    "end\n"
    "return 0\n";

/* ARGV: prefix, name, gen. */
static const char lua_end[] = LUA_END "return finish(ARGV[2], ARGV[3])\n";

/* ARGV: prefix.  Returns name, gen, expired (0/1) for every stream. */
static const char lua_tick[] =
    LUA_END
    "local all, out = redis.call('HGETALL', '" HASH "'), {}\n"
    "for i = 1, #all, 2 do\n"
    "  local n, g = all[i], all[i + 1]\n"
    "  local expired = 0\n"
    "  if redis.call('GET', ARGV[1] .. n .. ':lease') ~= g then\n"
    "    finish(n, g)\n"
    "    expired = 1\n"
    "  end\n"
    "  out[#out + 1] = n\n"
    "  out[#out + 1] = g\n"
    "  out[#out + 1] = expired\n"
    "end\n"
    "return out\n";

struct w3dc_liveredis {
    uv_loop_t *loop;
    struct w3dc_liveredis_hooks hooks;
    char host[256], path[1024], password[256];
    int port;
    unsigned db;
    redisContext *sync;
    redisAsyncContext *async;
    int async_up;            /* its AUTH and SELECT went through */
    long long client_id;     /* the async connection's, for CLIENT UNBLOCK */
    int reading;             /* an XREAD is in flight */
    int lost_said;           /* hooks.lost was called since the last connection */
    struct timespec tried;   /* the last connection attempt (CLOCK_MONOTONIC) */
};

/* ---- connections ------------------------------------------------------------ */

static int parse_url(struct w3dc_liveredis *rd, const char *url, char *err, size_t errsize)
{
    if (strncmp(url, "unix:", 5) == 0 && url[5] &&
        (size_t)snprintf(rd->path, sizeof rd->path, "%s", url + 5) < sizeof rd->path)
        return 0;
    const char *p = strncmp(url, "redis://", 8) == 0 ? url + 8 : NULL;
    const char *colon = p ? strrchr(p, ':') : NULL;
    char *end;
    if (colon && colon > p && (size_t)(colon - p) < sizeof rd->host) {
        long port = strtol(colon + 1, &end, 10);
        unsigned long db = 0;
        if (*end == '/')
            db = strtoul(end + 1, &end, 10);
        if (*end == '\0' && port > 0 && port < 65536 && db < 1024) {
            snprintf(rd->host, sizeof rd->host, "%.*s", (int)(colon - p), p);
            rd->port = (int)port;
            rd->db = (unsigned)db;
            return 0;
        }
    }
    snprintf(err, errsize, "live.redis '%.200s' is not redis://HOST:PORT[/DB] nor unix:PATH", url);
    return -1;
}

static const char *where(const struct w3dc_liveredis *rd, char *out, size_t size)
{
    if (rd->path[0])
        snprintf(out, size, "unix:%s", rd->path);
    else
        snprintf(out, size, "%s:%d/%u", rd->host, rd->port, rd->db);
    return out;
}

/* Both connections down; hooks.lost once.  why may be a connection's
 * errstr: it is copied before the connection is freed. */
static void lose(struct w3dc_liveredis *rd, const char *reason)
{
    char w[1100], why[256];
    snprintf(why, sizeof why, "%s", reason);
    if (rd->sync)
        redisFree(rd->sync);
    rd->sync = NULL;
    if (rd->async)
        redisAsyncDisconnect(rd->async);  /* its callback forgets it */
    if (!rd->lost_said) {
        rd->lost_said = 1;
        w3dc_log(W3DC_LOG_ERROR, "live: redis %s: %s (live streams are unavailable until it is back)",
                 where(rd, w, sizeof w), why);
        rd->hooks.lost(rd->hooks.arg);
    }
}

static redisReply *command(struct w3dc_liveredis *rd, int argc, const char **argv,
                           const size_t *lens)
{
    if (!rd->sync)
        return NULL;
    redisReply *rep = redisCommandArgv(rd->sync, argc, argv, lens);
    if (!rep) {
        lose(rd, rd->sync->errstr);
        return NULL;
    }
    if (rep->type == REDIS_REPLY_ERROR) {
        w3dc_log(W3DC_LOG_ERROR, "live: redis %s: %s", argv[0], rep->str);
        freeReplyObject(rep);
        return NULL;
    }
    return rep;
}

/* AUTH and SELECT on a new synchronous connection: 0, or -1 (err says). */
static int sync_setup(struct w3dc_liveredis *rd)
{
    char db[16];
    snprintf(db, sizeof db, "%u", rd->db);
    const char *auth[] = {"AUTH", rd->password}, *sel[] = {"SELECT", db};
    redisReply *rep = NULL;
    if (rd->password[0] && !(rep = command(rd, 2, auth, NULL)))
        return -1;
    freeReplyObject(rep);
    if (!(rep = command(rd, 2, sel, NULL)))
        return -1;
    freeReplyObject(rep);
    return 0;
}

static void read_next(struct w3dc_liveredis *rd);

static void on_setup(redisAsyncContext *ac, void *reply, void *arg)
{
    (void)arg;
    struct w3dc_liveredis *rd = ac->data;
    redisReply *rep = reply;
    if (!rep || rep->type != REDIS_REPLY_INTEGER) {
        if (rep && rep->type == REDIS_REPLY_ERROR)
            w3dc_log(W3DC_LOG_ERROR, "live: redis: %s", rep->str);
        return;  /* the connection fails or is refused: the next check retries */
    }
    rd->client_id = rep->integer;
    rd->async_up = 1;
    read_next(rd);
}

static void on_refused(redisAsyncContext *ac, void *reply, void *arg)
{
    (void)arg;
    redisReply *rep = reply;
    if (rep && rep->type == REDIS_REPLY_ERROR) {
        w3dc_log(W3DC_LOG_ERROR, "live: redis: %s", rep->str);
        redisAsyncDisconnect(ac);
    }
}

static void on_connect(const redisAsyncContext *ac, int status)
{
    struct w3dc_liveredis *rd = ac->data;
    if (status != REDIS_OK) {
        rd->async = NULL;  /* hiredis frees it */
        lose(rd, ac->errstr);
    }
}

static void on_disconnect(const redisAsyncContext *ac, int status)
{
    struct w3dc_liveredis *rd = ac->data;
    rd->async = NULL;
    rd->async_up = 0;
    rd->reading = 0;
    if (status != REDIS_OK)
        lose(rd, ac->errstr);
}

static void connect_async(struct w3dc_liveredis *rd)
{
    char db[16];
    redisAsyncContext *ac = rd->path[0] ? redisAsyncConnectUnix(rd->path)
                                        : redisAsyncConnect(rd->host, rd->port);
    if (!ac)
        return;
    if (ac->err) {
        redisAsyncFree(ac);
        return;
    }
    ac->data = rd;
    if (redisLibuvAttach(ac, rd->loop) != REDIS_OK) {
        redisAsyncFree(ac);
        return;
    }
    rd->async = ac;
    redisAsyncSetConnectCallback(ac, on_connect);
    redisAsyncSetDisconnectCallback(ac, on_disconnect);
    snprintf(db, sizeof db, "%u", rd->db);
    const char *auth[] = {"AUTH", rd->password}, *sel[] = {"SELECT", db}, *id[] = {"CLIENT", "ID"};
    if (rd->password[0])
        redisAsyncCommandArgv(ac, on_refused, NULL, 2, auth, NULL);
    redisAsyncCommandArgv(ac, on_refused, NULL, 2, sel, NULL);
    redisAsyncCommandArgv(ac, on_setup, NULL, 2, id, NULL);
}

int w3dc_liveredis_ready(struct w3dc_liveredis *rd)
{
    if (rd->sync && rd->async_up)
        return 1;
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    if (rd->tried.tv_sec && now.tv_sec - rd->tried.tv_sec < 1)
        return 0;
    rd->tried = now;
    if (!rd->sync) {
        struct timeval tv = {0, W3DC_LIVEREDIS_TIMEOUT_MS * 1000};
        rd->sync = rd->path[0] ? redisConnectUnixWithTimeout(rd->path, tv)
                               : redisConnectWithTimeout(rd->host, rd->port, tv);
        if (!rd->sync || rd->sync->err) {
            lose(rd, rd->sync ? rd->sync->errstr : "out of memory");
            return 0;
        }
        if (redisSetTimeout(rd->sync, tv) != REDIS_OK || sync_setup(rd) != 0) {
            lose(rd, "the connection was refused (AUTH, SELECT)");
            return 0;
        }
    }
    if (!rd->async)
        connect_async(rd);
    if (rd->sync && rd->lost_said) {
        char w[1100];
        rd->lost_said = 0;
        w3dc_log(W3DC_LOG_INFO, "live: redis %s: connected", where(rd, w, sizeof w));
    }
    return rd->sync && rd->async_up;
}

struct w3dc_liveredis *w3dc_liveredis_new(struct uv_loop_s *loop, const char *url,
                                          const char *password,
                                          const struct w3dc_liveredis_hooks *hooks, char *err,
                                          size_t errsize)
{
    struct w3dc_liveredis *rd = calloc(1, sizeof *rd);
    if (!rd) {
        snprintf(err, errsize, "out of memory");
        return NULL;
    }
    if (parse_url(rd, url, err, errsize) != 0) {
        free(rd);
        return NULL;
    }
    rd->loop = loop;
    rd->hooks = *hooks;
    rd->lost_said = 1;  /* "connected" is said once it is */
    snprintf(rd->password, sizeof rd->password, "%s", password);
    w3dc_liveredis_ready(rd);
    return rd;
}

void w3dc_liveredis_free(struct w3dc_liveredis *rd)
{
    if (!rd)
        return;
    rd->lost_said = 1;  /* going away is no loss to report */
    if (rd->async)
        redisAsyncFree(rd->async);
    if (rd->sync)
        redisFree(rd->sync);
    free(rd);
}

/* ---- the reader ---------------------------------------------------------------- */

/* The streams of one XREAD: their keys and the ids they read after. */
struct xread {
    const char **keys, **ids;
    size_t n, cap;
};

static void add_stream(void *ctx, const char *skey, const char *after)
{
    struct xread *x = ctx;
    if (x->n == x->cap) {
        size_t cap = x->cap ? 2 * x->cap : 16;
        const char **keys = realloc(x->keys, cap * sizeof *keys);
        if (keys)
            x->keys = keys;
        const char **ids = keys ? realloc(x->ids, cap * sizeof *ids) : NULL;
        if (!ids)
            return;  /* this stream waits for the next XREAD */
        x->ids = ids;
        x->cap = cap;
    }
    x->keys[x->n] = skey;
    x->ids[x->n++] = after;
}

/* Calls each(arg, entry) for the entries of an XRANGE reply, or of one
 * stream of an XREAD reply. */
static void each_entry(const redisReply *list,
                       void (*each)(void *arg, const char *skey,
                                    const struct w3dc_liveredis_entry *e),
                       void *arg, const char *skey)
{
    for (size_t i = 0; list->type == REDIS_REPLY_ARRAY && i < list->elements; i++) {
        const redisReply *e = list->element[i];
        if (e->type != REDIS_REPLY_ARRAY || e->elements != 2 ||
            e->element[1]->type != REDIS_REPLY_ARRAY || e->element[1]->elements < 2)
            continue;
        const redisReply *field = e->element[1]->element[0], *value = e->element[1]->element[1];
        struct w3dc_liveredis_entry en = {e->element[0]->str, field->str[0] == 'e',
                                          (const unsigned char *)value->str, value->len};
        each(arg, skey, &en);
    }
}

static void on_read(redisAsyncContext *ac, void *reply, void *arg)
{
    (void)arg;
    struct w3dc_liveredis *rd = ac->data;
    redisReply *rep = reply;
    rd->reading = 0;
    if (!rep)
        return;  /* disconnected */
    for (size_t i = 0; rep->type == REDIS_REPLY_ARRAY && i < rep->elements; i++) {
        const redisReply *s = rep->element[i];
        if (s->type == REDIS_REPLY_ARRAY && s->elements == 2)
            each_entry(s->element[1], rd->hooks.entry, rd->hooks.arg, s->element[0]->str);
    }
    read_next(rd);
}

/* One XREAD for every stream mirrored, from each one's last entry. */
static void read_next(struct w3dc_liveredis *rd)
{
    enum { FIXED = 6 };  /* XREAD COUNT n BLOCK ms STREAMS */
    if (!rd->async_up || rd->reading)
        return;
    struct xread x = {0};
    rd->hooks.streams(rd->hooks.arg, add_stream, &x);
    const char **argv = x.n ? malloc((FIXED + 2 * x.n) * sizeof *argv) : NULL;
    if (argv) {
        const char *fixed[FIXED] = {"XREAD", "COUNT", READ_COUNT, "BLOCK", READ_BLOCK_MS, "STREAMS"};
        memcpy(argv, fixed, sizeof fixed);
        memcpy(argv + FIXED, x.keys, x.n * sizeof *argv);
        memcpy(argv + FIXED + x.n, x.ids, x.n * sizeof *argv);
        rd->reading = redisAsyncCommandArgv(rd->async, on_read, NULL, (int)(FIXED + 2 * x.n), argv,
                                            NULL) == REDIS_OK;
    }
    free(argv);
    free(x.keys);
    free(x.ids);
}

void w3dc_liveredis_wake(struct w3dc_liveredis *rd)
{
    if (!rd->reading) {
        read_next(rd);
        return;
    }
    char id[32];
    snprintf(id, sizeof id, "%lld", rd->client_id);
    const char *argv[] = {"CLIENT", "UNBLOCK", id};
    freeReplyObject(command(rd, 3, argv, NULL));  /* its XREAD answers nil at once */
}

/* ---- commands ------------------------------------------------------------------- */

void w3dc_liveredis_stream_key(char *out, size_t size, const char *name, uint64_t gen)
{
    snprintf(out, size, PREFIX "%s:%" PRIu64, name, gen);
}

/* EVAL script with ARGV = prefix, then args; the reply, or NULL. */
static redisReply *eval(struct w3dc_liveredis *rd, const char *script, unsigned nargs,
                        const char *const *args, const size_t *lens)
{
    enum { FIXED = 4 };
    const char **argv = malloc((FIXED + nargs) * sizeof *argv);
    size_t *len = malloc((FIXED + nargs) * sizeof *len);
    redisReply *rep = NULL;
    if (argv && len) {
        argv[0] = "EVAL", argv[1] = script, argv[2] = "0", argv[3] = PREFIX;
        for (unsigned i = 0; i < FIXED; i++)
            len[i] = strlen(argv[i]);
        for (unsigned i = 0; i < nargs; i++)
            argv[FIXED + i] = args[i], len[FIXED + i] = lens ? lens[i] : strlen(args[i]);
        rep = command(rd, (int)(FIXED + nargs), argv, len);
    }
    free(argv);
    free(len);
    return rep;
}

int w3dc_liveredis_gen(struct w3dc_liveredis *rd, const char *name, uint64_t *gen)
{
    const char *argv[] = {"HGET", HASH, name};
    redisReply *rep = command(rd, 3, argv, NULL);
    if (!rep)
        return W3DC_LIVEREDIS_DOWN;
    int found = rep->type == REDIS_REPLY_STRING;
    if (found)
        *gen = strtoull(rep->str, NULL, 10);
    freeReplyObject(rep);
    return found;
}

int64_t w3dc_liveredis_start(struct w3dc_liveredis *rd, const char *name,
                             const unsigned char *header, size_t size, unsigned idle_s,
                             unsigned max_streams)
{
    char idle[16], max[16];
    snprintf(idle, sizeof idle, "%u", idle_s);
    snprintf(max, sizeof max, "%u", max_streams);
    const char *args[] = {name, (const char *)header, idle, max};
    size_t lens[] = {strlen(name), size, strlen(idle), strlen(max)};
    redisReply *rep = eval(rd, lua_start, 4, args, lens);
    if (!rep)
        return W3DC_LIVEREDIS_DOWN;
    int64_t g = rep->type == REDIS_REPLY_INTEGER ? rep->integer : W3DC_LIVEREDIS_DOWN;
    freeReplyObject(rep);
    return g;
}

int w3dc_liveredis_header(struct w3dc_liveredis *rd, const char *name, uint64_t gen,
                          unsigned char **header, size_t *size)
{
    char skey[200], hkey[220];
    w3dc_liveredis_stream_key(skey, sizeof skey, name, gen);
    snprintf(hkey, sizeof hkey, "%s:header", skey);
    const char *argv[] = {"GET", hkey};
    redisReply *rep = command(rd, 2, argv, NULL);
    if (!rep)
        return W3DC_LIVEREDIS_DOWN;
    *header = NULL;
    if (rep->type == REDIS_REPLY_STRING && rep->len && (*header = malloc(rep->len))) {
        memcpy(*header, rep->str, rep->len);
        *size = rep->len;
    }
    freeReplyObject(rep);
    return *header ? 0 : W3DC_LIVEREDIS_ENDED;
}

int w3dc_liveredis_entries(struct w3dc_liveredis *rd, const char *name, uint64_t gen,
                           const char *after,
                           void (*each)(void *arg, const char *skey,
                                        const struct w3dc_liveredis_entry *e),
                           void *arg)
{
    char skey[200], from[W3DC_LIVEREDIS_ID_MAX + 1];
    w3dc_liveredis_stream_key(skey, sizeof skey, name, gen);
    snprintf(from, sizeof from, "(%s", after);  /* exclusive (Redis 6.2) */
    const char *argv[] = {"XRANGE", skey, from, "+"};
    redisReply *rep = command(rd, 4, argv, NULL);
    if (!rep)
        return W3DC_LIVEREDIS_DOWN;
    each_entry(rep, each, arg, skey);
    freeReplyObject(rep);
    return 0;
}

int w3dc_liveredis_add(struct w3dc_liveredis *rd, const char *name, uint64_t gen,
                       const unsigned char *const *frames, const size_t *sizes, unsigned n,
                       unsigned window, unsigned idle_s, unsigned fps,
                       char (*ids)[W3DC_LIVEREDIS_ID_MAX])
{
    enum { FIXED = 5 };
    char g[24], win[16], idle[16], rate[16];
    snprintf(g, sizeof g, "%" PRIu64, gen);
    snprintf(win, sizeof win, "%u", window);
    snprintf(idle, sizeof idle, "%u", idle_s);
    snprintf(rate, sizeof rate, "%u", fps);
    const char **args = malloc((FIXED + n) * sizeof *args);
    size_t *lens = malloc((FIXED + n) * sizeof *lens);
    redisReply *rep = NULL;
    if (args && lens) {
        const char *fixed[FIXED] = {name, g, win, idle, rate};
        for (unsigned i = 0; i < FIXED; i++)
            args[i] = fixed[i], lens[i] = strlen(fixed[i]);
        for (unsigned i = 0; i < n; i++)
            args[FIXED + i] = (const char *)frames[i], lens[FIXED + i] = sizes[i];
        rep = eval(rd, lua_add, FIXED + n, args, lens);
    }
    free(args);
    free(lens);
    if (!rep)
        return W3DC_LIVEREDIS_DOWN;
    int rc = rep->type == REDIS_REPLY_INTEGER ? (int)rep->integer : 0;
    for (size_t i = 0; rep->type == REDIS_REPLY_ARRAY && i < rep->elements && i < n; i++)
        snprintf(ids[i], W3DC_LIVEREDIS_ID_MAX, "%s", rep->element[i]->str);
    freeReplyObject(rep);
    return rc;
}

void w3dc_liveredis_renew(struct w3dc_liveredis *rd, const char *name, uint64_t gen,
                          unsigned idle_s)
{
    char g[24], idle[16];
    snprintf(g, sizeof g, "%" PRIu64, gen);
    snprintf(idle, sizeof idle, "%u", idle_s);
    const char *args[] = {name, g, idle};
    freeReplyObject(eval(rd, lua_renew, 3, args, NULL));
}

int w3dc_liveredis_end(struct w3dc_liveredis *rd, const char *name, uint64_t gen)
{
    char g[24];
    snprintf(g, sizeof g, "%" PRIu64, gen);
    const char *args[] = {name, g};
    redisReply *rep = eval(rd, lua_end, 2, args, NULL);
    if (!rep)
        return W3DC_LIVEREDIS_DOWN;
    int rc = rep->type == REDIS_REPLY_INTEGER && rep->integer == 1;
    freeReplyObject(rep);
    return rc;
}

int w3dc_liveredis_tick(struct w3dc_liveredis *rd,
                        void (*each)(void *arg, const char *name, uint64_t gen, int expired),
                        void *arg)
{
    if (!w3dc_liveredis_ready(rd))
        return W3DC_LIVEREDIS_DOWN;
    redisReply *rep = eval(rd, lua_tick, 0, NULL, NULL);
    if (!rep)
        return W3DC_LIVEREDIS_DOWN;
    for (size_t i = 0; rep->type == REDIS_REPLY_ARRAY && i + 2 < rep->elements; i += 3)
        each(arg, rep->element[i]->str, strtoull(rep->element[i + 1]->str, NULL, 10),
             rep->element[i + 2]->integer != 0);
    freeReplyObject(rep);
    return 0;
}
