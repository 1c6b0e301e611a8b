/* w3dc-server: parse the flags, load the configuration, run. */
#include <stdio.h>

#include "cache.h"
#include "config.h"
#include "log.h"
#include "server.h"

int main(int argc, char **argv)
{
    struct w3dc_config_flags flags;
    struct w3dc_config cfg;
    char err[512];
    int rc = w3dc_config_parse_flags(&flags, argc, argv, err, sizeof err);
    if (rc != 0) {
        if (rc < 0)
            fprintf(stderr, "w3dc-server: %s\n", err);
        fputs(w3dc_config_usage, rc < 0 ? stderr : stdout);
        return rc < 0 ? 2 : 0;
    }
    if (w3dc_config_load(&cfg, &flags, err, sizeof err) != 0) {
        fprintf(stderr, "w3dc-server: config: %s\n", err);
        return 2;
    }
    /* Before serving: what a killed writer left goes, and the folder is
     * brought within its bound (cache.h). */
    struct w3dc_disk_cache_stats disk;
    if (cfg.cache_dir[0] &&
        w3dc_disk_cache_bound(cfg.cache_dir, cfg.limits.disk_cache_bytes, &disk) == 0 &&
        (disk.stale || disk.evicted))
        w3dc_log(W3DC_LOG_INFO,
                 "disk cache %s: removed %llu temporary files of killed writers and %llu "
                 "entries over limits.disk_cache_bytes; %llu entries, %llu bytes kept",
                 cfg.cache_dir, (unsigned long long)disk.stale, (unsigned long long)disk.evicted,
                 (unsigned long long)disk.files, (unsigned long long)disk.bytes);
    return w3dc_server_run(&cfg, &flags);
}
