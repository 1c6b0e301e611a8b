/* The server's configuration: config/w3dc.json parsed once into a plain
 * struct (h2o's configurator, apart from the handlers), then the command
 * line flags on top.  Every option has a default, so an empty file (or no
 * file) is a valid configuration; docs/SERVER.md documents each one.
 *
 * Errors name the option by its JSON path and say what was expected:
 * "limits.connections: expected an integer in 1..1000000". */
#ifndef W3DC_CONFIG_H
#define W3DC_CONFIG_H

#include <stddef.h>
#include <stdint.h>

#define W3DC_CONFIG_MAX_ORIGINS 8
#define W3DC_CONFIG_MAX_PROXIES 8

enum w3dc_policy_mode { W3DC_POLICY_AUTO, W3DC_POLICY_CLIENT, W3DC_POLICY_SERVER };
enum w3dc_log_level { W3DC_LOG_ERROR, W3DC_LOG_WARN, W3DC_LOG_INFO, W3DC_LOG_DEBUG };

struct w3dc_config {
    char listen[256];        /* "ADDR:PORT" or "unix:PATH" */
    char content[1024];      /* the content folder */
    char www[1024];          /* the viewer's folder */
    char cache_dir[1024];    /* the disk cache; "" = no disk cache */
    unsigned threads;        /* libuv thread-pool size */
    unsigned decode_jobs;    /* concurrent decode/poster jobs (< threads) */
    enum w3dc_log_level log_level;
    char access_log[1024];   /* "-" = stdout, "" = none, else a file */

    struct {
        unsigned connections;
        unsigned timeout_s;          /* idle time of a connection */
        unsigned header_timeout_s;   /* to receive a request's line and headers */
        size_t header_bytes;         /* request line + headers */
        uint64_t file_bytes;         /* largest file a package may name */
        uint32_t decode_vertices;    /* per mesh */
        uint64_t decode_bytes;       /* per decoded representation */
        uint64_t memory_cache_bytes; /* the in-memory LRU */
        uint64_t disk_cache_bytes;   /* the disk cache folder */
        unsigned queued_jobs;        /* jobs waiting, per cost class */
        unsigned known_sizes;        /* decoded sizes remembered for the catalog */
        unsigned poster_max;         /* largest poster side in pixels */
        unsigned shutdown_s;         /* how long SIGTERM waits for requests */
    } limits;

    struct {
        char raw[128], decoded[128], api[128], www[128];
    } cache_control;

    struct {
        size_t norigins;             /* 0 = CORS off */
        char origins[W3DC_CONFIG_MAX_ORIGINS][256];  /* "*" allowed */
    } cors;

    struct {
        enum w3dc_policy_mode mode;
        double wasm_triangles_per_s; /* a client's decode rate, WebAssembly */
        double js_triangles_per_s;   /* and JavaScript */
        double weak_slowdown;        /* how much slower a weak client decodes */
        unsigned weak_cores;         /* cores <= this is a weak client */
        double weak_memory_gb;       /* memory <= this is a weak client */
        double downlink_mbps;        /* assumed when the client does not say */
    } policy;

    struct w3dc_live_config {
        char token[256];             /* publishers' bearer token; "" = publishing is off */
        unsigned streams;            /* live streams at a time */
        unsigned viewers;            /* viewers per stream */
        unsigned frame_bytes;        /* one frame (4 + frameSize) */
        unsigned fps;                /* frames accepted per stream per second */
        unsigned window;             /* frames kept per stream for viewers */
        unsigned idle_s;             /* a publisher silent this long has gone */
        char redis[1024];            /* "redis://HOST:PORT[/DB]" or "unix:PATH": streams
                                      * shared by every instance; "" = in memory, one instance */
        char redis_password[256];    /* Redis AUTH; "" = none */
        char record_dir[1024];       /* recordings: {record_dir}/{id}/{clip}-live.bba */
        uint64_t record_bytes;       /* one recording at most (its frames stop there) */
    } live;

    size_t nproxies;                 /* peers whose X-Forwarded-For we trust */
    char proxies[W3DC_CONFIG_MAX_PROXIES][64];
    unsigned watch_debounce_ms;
};

/* What the command line gave; NULL / 0 = not given. */
struct w3dc_config_flags {
    const char *config, *listen, *content, *cache, *log_level;
    unsigned threads;
};

/* The defaults (no file). */
void w3dc_config_defaults(struct w3dc_config *c);
/* Parses JSON text over the defaults.  Returns 0, or -1 with a message
 * naming the JSON path and the expected type in err.  Unknown keys are
 * errors too (a typo must not pass silently). */
int w3dc_config_parse(struct w3dc_config *c, const char *json, size_t len,
                      char *err, size_t errsize);
/* Defaults, then the file flags->config (when given), then the flags. */
int w3dc_config_load(struct w3dc_config *c, const struct w3dc_config_flags *flags,
                     char *err, size_t errsize);
/* Parses argv.  Returns 0, 1 for --help (usage printed), -1 on an error
 * (message in err). */
int w3dc_config_parse_flags(struct w3dc_config_flags *f, int argc, char **argv,
                            char *err, size_t errsize);
extern const char w3dc_config_usage[];

#endif
