/* sampler.h - deterministic per-pixel random numbers: a hash of (pixel,
 * sample, dimension), so every pixel's samples are the same whatever thread
 * or tile order renders it. No shared RNG state exists. */
#ifndef PRISM_SAMPLER_H
#define PRISM_SAMPLER_H

#include <stdint.h>

/* A 64-bit finalizer (splitmix64 / Stafford's mix13): full avalanche. */
static inline uint64_t hash_mix64(uint64_t z)
{
    z += 0x9e3779b97f4a7c15ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

/* The part of sample_1d's hash that does not depend on the pixel: the same
 * for every pixel of a frame, so it can be computed once per (sample, dim). */
static inline uint64_t sample_key(uint32_t sample, uint32_t dim)
{
    return hash_mix64(((uint64_t)sample << 32) | dim);
}

/* The part of sample_1d's hash that depends on the pixel alone: the same
 * for every sample and dimension of a pixel. */
#define SAMPLE_PIXEL_PRIME 0x100000001b3ull
static inline uint64_t sample_pixel_mul(uint64_t pixel) { return pixel * SAMPLE_PIXEL_PRIME; }

/* sample_1d(pixel, sample, dim) for pixel_mul = sample_pixel_mul(pixel),
 * key = sample_key(sample, dim). */
static inline double sample_1d_mixed(uint64_t pixel_mul, uint64_t key)
{
    uint64_t h = hash_mix64(pixel_mul ^ key);
    return (double)(h >> 11) * (1.0 / 9007199254740992.0);
}

/* sample_1d(pixel, sample, dim) for key = sample_key(sample, dim). */
static inline double sample_1d_keyed(uint64_t pixel, uint64_t key)
{
    return sample_1d_mixed(sample_pixel_mul(pixel), key);
}

/* Uniform in [0,1) from the 53 high bits of the hash. */
static inline double sample_1d(uint64_t pixel, uint32_t sample, uint32_t dim)
{
    return sample_1d_keyed(pixel, sample_key(sample, dim));
}

#endif
