#include <stdio.h>

#include "cli.h"
#include "commands.h"

/* The project's version; each stream format's version lives with its codec. */
#define W3DC_VERSION "0.1.0"

int w3dc_cmd_version(int argc, char **argv)
{
    if (argc > 1 && w3dc_cli_is_help(argv[1])) {
        puts("usage: w3dc version\n\nPrints the version of w3dc.");
        return 0;
    }
    printf("w3dc %s\n", W3DC_VERSION);
    return 0;
}
