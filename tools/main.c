/* w3dc: the command line.  Finds the subcommand and hands it the arguments. */
#include <stdio.h>
#include <string.h>

#include "commands.h"

struct command {
    const char *name;
    const char *summary;
    int (*run)(int argc, char **argv);
};

static const struct command commands[] = {
#define COMMAND(name, summary) {#name, summary, w3dc_cmd_##name},
    W3DC_COMMANDS(COMMAND)
#undef COMMAND
};

static void usage(FILE *out)
{
    fputs("usage: w3dc COMMAND [ARGS...]\n\n"
          "MPEG-4 Web3DCoding content tools.\n\ncommands:\n", out);
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        fprintf(out, "  %-8s %s\n", commands[i].name, commands[i].summary);
    fputs("\n'w3dc COMMAND --help' tells more about each.\n", out);
}

int main(int argc, char **argv)
{
    if (argc < 2 || strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0) {
        usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (strcmp(argv[1], commands[i].name) == 0)
            return commands[i].run(argc - 1, argv + 1);
    fprintf(stderr, "w3dc: unknown command '%s'\n", argv[1]);
    usage(stderr);
    return 2;
}
