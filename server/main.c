/* w3dc-server: parse the flags, load the configuration, run. */
#include <stdio.h>

#include "config.h"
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
    return w3dc_server_run(&cfg, &flags);
}
