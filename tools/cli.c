#include "cli.h"

#include <errno.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "file.h"

int w3dc_cli_read_file(const char *path, unsigned char **data, size_t *size)
{
    const char *why;
    if (w3dc_file_read(path, SIZE_MAX - 1, 0, data, size, NULL, &why) == 0)
        return 0;
    fprintf(stderr, "w3dc: %s: %s\n", path, why);
    return -1;
}

int w3dc_cli_write_file(const char *path, const void *data, size_t size)
{
    size_t n = strlen(path) + 16;
    char *tmp = malloc(n);
    FILE *f;
    if (!tmp)
        return -1;
    snprintf(tmp, n, "%s.tmp%ld", path, (long)getpid());
    f = fopen(tmp, "wb");
    if (!f || fwrite(data, 1, size, f) != size || fflush(f) != 0) {
        fprintf(stderr, "w3dc: %s: %s\n", tmp, strerror(errno));
        if (f)
            fclose(f);
        unlink(tmp);
        free(tmp);
        return -1;
    }
    fclose(f);
    if (rename(tmp, path) != 0) {
        fprintf(stderr, "w3dc: %s: %s\n", path, strerror(errno));
        unlink(tmp);
        free(tmp);
        return -1;
    }
    free(tmp);
    return 0;
}

int w3dc_cli_is_help(const char *arg)
{
    return strcmp(arg, "-h") == 0 || strcmp(arg, "--help") == 0;
}

FILE *w3dc_cli_open_output(const char *path)
{
    FILE *f;
    if (!path || strcmp(path, "-") == 0)
        return stdout;
    f = fopen(path, "w");
    if (!f)
        fprintf(stderr, "w3dc: %s: %s\n", path, strerror(errno));
    return f;
}
