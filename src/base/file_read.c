/* file_read.c - reading an input file whole, the one way every loader does. */
#include "file_read.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "big_malloc.h"
#include "error.h"

/* Opens path for reading if it is a regular file of at most max_bytes: its
 * descriptor in *fd_out and its size. */
static prism_status open_regular(const char *path, const char *what, size_t max_bytes, int *fd_out, size_t *size,
                                 prism_error *err)
{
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
    *size = (size_t)sb.st_size;
    *fd_out = fd;
    return PRISM_OK;
}

/* read_regular_file's reading, from fd (closed here) of n bytes. */
static prism_status read_open(int fd, const char *path, const char *what, size_t n, char **data, size_t *size,
                              prism_error *err)
{
    size_t got = 0;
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

prism_status read_regular_file(const char *path, const char *what, size_t max_bytes, char **data, size_t *size,
                               prism_error *err)
{
    *data = NULL;
    *size = 0;
    size_t n = 0;
    int fd = -1;
    prism_status st = open_regular(path, what, max_bytes, &fd, &n, err);
    if (st)
        return st;
    return read_open(fd, path, what, n, data, size, err);
}

prism_status file_view_open(const char *path, const char *what, size_t max_bytes, file_view *v, prism_error *err)
{
    v->data = NULL;
    v->size = 0;
    v->mapped = false;
    size_t n = 0;
    int fd = -1;
    prism_status st = open_regular(path, what, max_bytes, &fd, &n, err);
    if (st)
        return st;
    /* The page cache's own pages, prefaulted in one call: no fresh pages to
     * zero and no copy (trimesh1's 1.2 MB: read() 3.3 ms on this VM, a
     * mapping 0.1 ms). The last page's bytes past the end read as zeros, so
     * data[n] is the NUL read_regular_file appends, unless n fills its last
     * page (then, and for an empty file, the file is read as before). */
    long page = sysconf(_SC_PAGESIZE);
    if (n > 0 && page > 0 && n % (size_t)page != 0) {
        void *p = mmap(NULL, n, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
        if (p != MAP_FAILED) {
            close(fd);
            v->data = p;
            v->size = n;
            v->mapped = true;
            return PRISM_OK;
        }
    }
    char *buf = NULL;
    st = read_open(fd, path, what, n, &buf, &v->size, err);
    v->data = buf;
    return st;
}

void file_view_close(file_view *v)
{
    if (v->mapped)
        munmap((void *)v->data, v->size);
    else
        free((void *)v->data);
    v->data = NULL;
    v->size = 0;
    v->mapped = false;
}
