#include "file.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

int w3dc_file_read(const char *path, size_t max, unsigned flags, unsigned char **data,
                   size_t *size, struct stat *st, const char **why)
{
    struct stat own;
    unsigned char *buf = NULL;
    size_t done = 0;
    /* O_NONBLOCK: a FIFO's open would wait for a writer (holding a pool
     * thread, or the loop, for good); only regular files are read. */
    int fd = open(path, O_RDONLY | O_CLOEXEC | O_NONBLOCK | (flags & W3DC_FILE_NOFOLLOW ? O_NOFOLLOW : 0));
    if (!st)
        st = &own;
    if (fd < 0 || fstat(fd, st) != 0) {
        *why = strerror(errno);
        goto fail;
    }
    if (!S_ISREG(st->st_mode)) {
        *why = "not a regular file";
        goto fail;
    }
    if ((unsigned long long)st->st_size > max) {
        *why = "larger than the limit";
        goto fail;
    }
    if (!(buf = malloc((size_t)st->st_size + 1))) {
        *why = "out of memory";
        goto fail;
    }
    while (done < (size_t)st->st_size) {
        ssize_t n = read(fd, buf + done, (size_t)st->st_size - done);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0) {
            *why = n < 0 ? strerror(errno) : "shorter than its size";
            goto fail;
        }
        done += (size_t)n;
    }
    close(fd);
    buf[done] = '\0';
    *data = buf;
    *size = done;
    return 0;
fail:
    free(buf);
    if (fd >= 0)
        close(fd);
    return -1;
}
