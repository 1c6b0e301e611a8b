#include "cli.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

int w3dc_cli_read_file(const char *path, unsigned char **data, size_t *size)
{
    FILE *f = fopen(path, "rb");
    unsigned char *buf = NULL;
    long len;
    if (!f)
        goto fail;
    if (fseek(f, 0, SEEK_END) != 0 || (len = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0)
        goto fail;
    buf = malloc((size_t)len + 1);
    if (!buf)
        goto fail;
    if (fread(buf, 1, (size_t)len, f) != (size_t)len)
        goto fail;
    buf[len] = 0;
    fclose(f);
    *data = buf;
    *size = (size_t)len;
    return 0;
fail:
    fprintf(stderr, "w3dc: %s: %s\n", path, errno ? strerror(errno) : "read failed");
    free(buf);
    if (f)
        fclose(f);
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
