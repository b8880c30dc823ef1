/* adler32.h - the Adler-32 checksum a zlib stream ends with (RFC 1950),
 * the same value as zlib's adler32(), 16 bytes a step: the PNG writer sums
 * every filtered row, and zlib's own loop, a byte at a time, was an eighth
 * of a course image's write (callgrind). */
#ifndef PRISM_ADLER32_H
#define PRISM_ADLER32_H

#include <stddef.h>
#include <stdint.h>

/* The checksum of the bytes summed into adler (1 for none) followed by
 * p[0..n). */
uint32_t adler32_update(uint32_t adler, const unsigned char *p, size_t n);

#endif
