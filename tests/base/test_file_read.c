/* test_file_read.c - reading input files whole (base/file_read.h): the
 * mapped view gives read_regular_file's bytes and NUL for every size around
 * page boundaries (where it must fall back to reading), the empty file, and
 * the same refusals and messages (missing file, directory, FIFO, too large). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "base/file_read.h"

static char dir[64];

static int make_dir(void **state)
{
    (void)state;
    strcpy(dir, "/tmp/prism_file_read_XXXXXX");
    return mkdtemp(dir) ? 0 : -1;
}

static int remove_dir(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    return system(cmd) == 0 ? 0 : -1;
}

static void write_file(const char *path, const char *data, size_t n)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(data, 1, n, f), n);
    assert_int_equal(fclose(f), 0);
}

/* Sizes around one and two pages, and some in between. */
static void view_matches_read(void **state)
{
    (void)state;
    long page = sysconf(_SC_PAGESIZE);
    assert_true(page > 0);
    size_t p = (size_t)page;
    size_t sizes[] = {0, 1, 2, 100, p - 1, p, p + 1, 2 * p - 1, 2 * p, 2 * p + 1, 3 * p + 17, 300000};
    char *src = malloc(300001);
    assert_non_null(src);
    for (size_t i = 0; i < 300001; i++)
        src[i] = (char)('a' + (i * 7) % 26);
    char path[128];
    snprintf(path, sizeof path, "%s/f.txt", dir);
    int mapped = 0, read_back = 0;
    for (size_t k = 0; k < sizeof sizes / sizeof sizes[0]; k++) {
        size_t n = sizes[k];
        write_file(path, src, n);
        char *buf;
        size_t got;
        assert_int_equal(read_regular_file(path, "scene", 1 << 20, &buf, &got, NULL), PRISM_OK);
        file_view v;
        assert_int_equal(file_view_open(path, "scene", 1 << 20, &v, NULL), PRISM_OK);
        assert_int_equal(v.size, n);
        assert_int_equal(got, n);
        assert_memory_equal(v.data, src, n);
        assert_memory_equal(buf, src, n);
        assert_int_equal(v.data[n], '\0');
        /* a mapping only where the last page has room for the NUL */
        assert_int_equal(v.mapped, n > 0 && n % p != 0);
        mapped += v.mapped, read_back += !v.mapped;
        file_view_close(&v);
        assert_null(v.data);
        free(buf);
    }
    assert_true(mapped > 0 && read_back > 0);
    free(src);
}

static void refusals(void **state)
{
    (void)state;
    char path[128];
    prism_error err = {0};
    file_view v;
    snprintf(path, sizeof path, "%s/missing.ray", dir);
    assert_int_equal(file_view_open(path, "scene", 100, &v, &err), PRISM_ERR_IO);
    assert_non_null(strstr(err.msg, "cannot open scene file"));
    assert_null(v.data);

    memset(&err, 0, sizeof err);
    assert_int_equal(file_view_open(dir, "mesh", 100, &v, &err), PRISM_ERR_IO);
    assert_non_null(strstr(err.msg, "expected a regular file as mesh"));

    snprintf(path, sizeof path, "%s/fifo", dir);
    assert_int_equal(mkfifo(path, 0600), 0);
    memset(&err, 0, sizeof err);
    assert_int_equal(file_view_open(path, "scene", 100, &v, &err), PRISM_ERR_IO); /* refused, not blocked on */
    assert_non_null(strstr(err.msg, "expected a regular file"));

    snprintf(path, sizeof path, "%s/big.ray", dir);
    char data[101];
    memset(data, 'x', sizeof data);
    write_file(path, data, sizeof data);
    memset(&err, 0, sizeof err);
    assert_int_equal(file_view_open(path, "scene", 100, &v, &err), PRISM_ERR_RANGE);
    assert_non_null(strstr(err.msg, "at most 100 bytes, found 101"));
    assert_null(v.data);
    assert_int_equal(file_view_open(path, "scene", 101, &v, &err), PRISM_OK);
    assert_true(v.mapped);
    file_view_close(&v);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(view_matches_read),
        cmocka_unit_test(refusals),
    };
    return cmocka_run_group_tests(tests, make_dir, remove_dir);
}
