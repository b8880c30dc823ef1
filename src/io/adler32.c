/* adler32.c - see adler32.h. With s1 = 1 + the bytes' sum and s2 the sum
 * of s1 after each byte (both mod 65521), a run d[0..n) moves them to
 * s1 + sum d[i] and s2 + n s1 + sum (n - i) d[i]. In 16-byte chunks k
 * (i = 16k + j), n - i = 16 (m - 1 - k) + (16 - j): s2 gains 16 times the
 * sum over chunks of the bytes before each chunk, plus every chunk's bytes
 * weighted 16 .. 1. The lanes hold those sums for runs short enough that
 * no 32-bit lane overflows; the remainder is taken there. */
#include "adler32.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

enum { MOD = 65521 };

/* Chunks between two remainders: the bytes-before sum of a lane (two
 * lanes share a chunk's 16 bytes) is at most 255 * 8 * CHUNKS (CHUNKS - 1)
 * / 2, under 2^32 up to 2052 chunks; 256 (4 KiB) keeps it far below. */
enum { CHUNKS = 256 };

static uint32_t scalar(uint32_t s1, uint32_t s2, const unsigned char *p, size_t n)
{
    while (n) {
        size_t k = n < 5552 ? n : 5552; /* zlib's NMAX: s2 stays below 2^32 */
        n -= k;
        while (k--) {
            s1 += *p++;
            s2 += s1;
        }
        s1 %= MOD;
        s2 %= MOD;
    }
    return s2 << 16 | s1;
}

uint32_t adler32_update(uint32_t adler, const unsigned char *p, size_t n)
{
    uint32_t s1 = adler & 0xffff, s2 = adler >> 16;
#if defined(__SSE2__)
    const __m128i zero = _mm_setzero_si128();
    const __m128i w_lo = _mm_setr_epi16(16, 15, 14, 13, 12, 11, 10, 9);
    const __m128i w_hi = _mm_setr_epi16(8, 7, 6, 5, 4, 3, 2, 1);
    while (n >= 16) {
        size_t m = n / 16 < CHUNKS ? n / 16 : CHUNKS;
        n -= 16 * m;
        __m128i sum = zero, before = zero, weighted = zero; /* 32-bit lanes */
        for (size_t k = 0; k < m; k++, p += 16) {
            __m128i d = _mm_loadu_si128((const __m128i *)p);
            before = _mm_add_epi32(before, sum);
            sum = _mm_add_epi32(sum, _mm_sad_epu8(d, zero)); /* two 64-bit lanes of at most 2040 */
            weighted = _mm_add_epi32(weighted, _mm_madd_epi16(_mm_unpacklo_epi8(d, zero), w_lo));
            weighted = _mm_add_epi32(weighted, _mm_madd_epi16(_mm_unpackhi_epi8(d, zero), w_hi));
        }
        uint32_t a[4], b[4], w[4];
        _mm_storeu_si128((__m128i *)a, sum);
        _mm_storeu_si128((__m128i *)b, before);
        _mm_storeu_si128((__m128i *)w, weighted);
        uint64_t bytes = (uint64_t)a[0] + a[2];
        uint64_t t2 = s2 + 16 * (uint64_t)m * s1 + 16 * ((uint64_t)b[0] + b[2]) + w[0] + w[1] + w[2] + w[3];
        s1 = (uint32_t)((s1 + bytes) % MOD);
        s2 = (uint32_t)(t2 % MOD);
    }
#endif
    return scalar(s1, s2, p, n);
}
