/* file_read.c - reading an input file whole, the one way every loader does. */
#include "file_read.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "big_malloc.h"
#include "error.h"

prism_status read_regular_file(const char *path, const char *what, size_t max_bytes, char **data, size_t *size,
                               prism_error *err)
{
    *data = NULL;
    *size = 0;
    /* O_NONBLOCK: opening a FIFO that has no writer would block right here,
     * before the file type can be checked. It changes nothing for a regular file. */
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0)
        return prism_set_error(err, PRISM_ERR_IO, path, 0, 0, "cannot open %s file: %s", what, strerror(errno));
    struct stat sb;
    if (fstat(fd, &sb) != 0 || !S_ISREG(sb.st_mode)) {
        close(fd);
        return prism_set_error(err, PRISM_ERR_IO, path, 0, 0, "expected a regular file as %s", what);
    }
    if (sb.st_size < 0 || (unsigned long long)sb.st_size > max_bytes) {
        close(fd);
        return prism_set_error(err, PRISM_ERR_RANGE, path, 0, 0, "expected a %s file of at most %zu bytes, found %lld",
                               what, max_bytes, (long long)sb.st_size);
    }
    size_t n = (size_t)sb.st_size, got = 0;
    char *buf = big_malloc(n + 1);
    if (!buf) {
        close(fd);
        return prism_set_error(err, PRISM_ERR_NOMEM, path, 0, 0, "out of memory reading the %s file", what);
    }
    while (got < n) {
        ssize_t k = read(fd, buf + got, n - got);
        if (k < 0 && errno == EINTR)
            continue;
        if (k <= 0)
            break;
        got += (size_t)k;
    }
    close(fd);
    if (got != n) {
        free(buf);
        return prism_set_error(err, PRISM_ERR_IO, path, 0, 0, "read error in the %s file after %zu of %zu bytes",
                               what, got, n);
    }
    buf[n] = '\0';
    *data = buf;
    *size = n;
    return PRISM_OK;
}
