/* w3dc-server: the one entry point that server/main.c calls.
 *
 * Runs the HTTP server of DESIGN.md §5–§6 on one libuv loop until SIGTERM or
 * SIGINT, then stops accepting, lets the requests in flight finish (at most
 * limits.shutdown_s seconds) and returns.  SIGHUP reloads the configuration
 * (flags->config with the flags on top again) and the catalog without
 * dropping connections. */
#ifndef W3DC_SERVER_H
#define W3DC_SERVER_H

#include "config.h"

/* Returns the process exit status: 0 after a clean stop, 1 when the server
 * could not start (the reason is logged). */
int w3dc_server_run(const struct w3dc_config *cfg, const struct w3dc_config_flags *flags);

#endif
