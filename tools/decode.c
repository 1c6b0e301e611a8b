/* w3dc decode FILE [OPTIONS]: hands the file to the dump of its format. */
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "commands.h"

struct decoder {
    const char *extension;
    int (*run)(int argc, char **argv);
};

static const struct decoder decoders[] = {
#define DECODER(name, ext) {ext, w3dc_decode_##name},
    W3DC_DECODERS(DECODER)
#undef DECODER
    {NULL, NULL},
};

static void usage(FILE *out)
{
    fputs("usage: w3dc decode FILE [OPTIONS]\n\n"
          "Dumps a stream as text; the format follows from the extension:\n", out);
    for (const struct decoder *d = decoders; d->extension; d++)
        fprintf(out, "  %s\n", d->extension);
    fputs("'w3dc decode FILE --help' tells the options of that format.\n", out);
}

int w3dc_cmd_decode(int argc, char **argv)
{
    const char *dot;
    if (argc < 2 || w3dc_cli_is_help(argv[1])) {
        usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    dot = strrchr(argv[1], '.');
    for (const struct decoder *d = decoders; dot && d->extension; d++)
        if (strcmp(dot, d->extension) == 0)
            return d->run(argc, argv);
    fprintf(stderr, "w3dc decode: %s: unknown extension\n", argv[1]);
    usage(stderr);
    return 2;
}
