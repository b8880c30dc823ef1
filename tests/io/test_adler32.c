/* test_adler32.c - the PNG writer's Adler-32 (io/adler32.c) against zlib's
 * adler32(), bit for bit: every length 0..600 at every start offset 0..15,
 * random runs up to 70,000 bytes (past the lanes' 4 KiB runs and zlib's
 * 5552-byte blocks), runs of 0xff (the largest sums, for the lanes'
 * bounds), any starting value, and a run summed in pieces as one. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#include "io/adler32.h"

static uint64_t rng = 0x9e3779b97f4a7c15u;

static unsigned next_byte(void)
{
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return (unsigned)(rng >> 24) & 0xff;
}

/* n random bytes; the caller frees. */
static unsigned char *random_bytes(size_t n)
{
    unsigned char *buf = malloc(n);
    assert_non_null(buf);
    for (size_t i = 0; i < n; i++)
        buf[i] = (unsigned char)next_byte();
    return buf;
}

static uint32_t zlib_sum(uint32_t start, const unsigned char *p, size_t n)
{
    return (uint32_t)adler32_z(start, p, n);
}

static void test_lengths_and_offsets(void **state)
{
    (void)state;
    unsigned char *buf = random_bytes(616);
    for (size_t off = 0; off < 16; off++)
        for (size_t n = 0; off + n <= 616; n++)
            assert_int_equal(adler32_update(1, buf + off, n), zlib_sum(1, buf + off, n));
    free(buf);
}

static void test_long_runs(void **state)
{
    (void)state;
    enum { MAX = 70000 };
    unsigned char *buf = random_bytes(MAX);
    const size_t lens[] = {4095, 4096, 4097, 5551, 5552, 5553, 8192, 11104, 16385, 65536, MAX};
    for (size_t k = 0; k < sizeof lens / sizeof lens[0]; k++)
        assert_int_equal(adler32_update(1, buf, lens[k]), zlib_sum(1, buf, lens[k]));
    for (int r = 0; r < 200; r++) {
        size_t n = next_byte() << 8 | next_byte(), off = next_byte() & 15;
        if (off + n > MAX)
            n = MAX - off;
        assert_int_equal(adler32_update(1, buf + off, n), zlib_sum(1, buf + off, n));
    }
    /* all bytes 255: every lane at its largest */
    memset(buf, 0xff, MAX);
    for (size_t n = 1; n <= MAX; n = n * 3 + 7)
        assert_int_equal(adler32_update(1, buf, n), zlib_sum(1, buf, n));
    assert_int_equal(adler32_update(1, buf, MAX), zlib_sum(1, buf, MAX));
    free(buf);
}

static void test_any_start_and_pieces(void **state)
{
    (void)state;
    enum { N = 20000 };
    unsigned char *buf = random_bytes(N);
    /* starting values as a checksum can hold them: both halves below 65521 */
    const uint32_t starts[] = {1, 0, 65520u << 16 | 65520u, 12345u << 16 | 54321u, 65520u, 65520u << 16};
    for (size_t s = 0; s < sizeof starts / sizeof starts[0]; s++)
        for (size_t n = 0; n < N; n = n * 2 + 13)
            assert_int_equal(adler32_update(starts[s], buf, n), zlib_sum(starts[s], buf, n));
    uint32_t whole = adler32_update(1, buf, N), pieces = 1;
    for (size_t at = 0; at < N;) {
        size_t n = (next_byte() << 4) + next_byte() % 17;
        if (n > N - at)
            n = N - at;
        pieces = adler32_update(pieces, buf + at, n);
        at += n;
    }
    assert_int_equal(pieces, whole);
    assert_int_equal(whole, zlib_sum(1, buf, N));
    free(buf);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_lengths_and_offsets),
        cmocka_unit_test(test_long_runs),
        cmocka_unit_test(test_any_start_and_pieces),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
