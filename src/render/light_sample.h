/* light_sample.h - the points a shading point sends its shadow rays to:
 * a point light's position, or for an area light stratified points over
 * its disk (distribution ray tracing: Cook, Porter and Carpenter, 1984).
 * Each sample stands for a point light of colour I_L / N at that point
 * with the light's distance attenuation, so a disk of radius 0 is exactly
 * the point light. The points of one pixel come from one scrambled 2D
 * Sobol' sequence: pixel sample s takes points s N .. s N + N - 1, so each
 * shading point's N samples are stratified and so are the S N of the whole
 * pixel. The scramble is a hash of (pixel, light): the same bytes for any
 * thread count or tile order. */
#ifndef PRISM_LIGHT_SAMPLE_H
#define PRISM_LIGHT_SAMPLE_H

#include <stdint.h>

#include "../scene/scene.h"

enum { LIGHT_SAMPLES_DEFAULT = 16, LIGHT_SAMPLES_MAX = 4096 };

typedef struct {
    uint64_t pixel;      /* the pixel's id (row-major index) */
    uint32_t sample;     /* this pixel sample's index, 0 .. n_samples-1 */
    uint32_t n_samples;  /* pixel samples taken in this pixel */
    int per_light;       /* samples per area light at each shading point (>= 1) */
} light_sampling;

/* Samples light li takes at a shading point: 1 unless it is an area light. */
int light_sample_count(const light *li, const light_sampling *ls);

/* Where sample k (0 <= k < light_sample_count) of light number light_index
 * lies: the light's position, or a point of its disk. */
vec3 light_sample_point(const light *li, uint32_t light_index, const light_sampling *ls, int k);

/* Sample k as a light of its own: li itself unless it is an area light,
 * else *scratch filled in as the point light of colour I_L / n at that
 * sample's point (same attenuation). */
const light *light_sample(const light *li, uint32_t light_index, const light_sampling *ls, int k, light *scratch);

/* The point of an area light's disk at (u, v) in [0,1)^2 (concentric map). */
vec3 light_disk_point(const light *li, double u, double v);

/* The unit square to the unit disk, area-preserving and keeping strata
 * compact (Shirley and Chiu's concentric map). Exposed for tests. */
void concentric_disk(double u, double v, double *x, double *y);

#endif
