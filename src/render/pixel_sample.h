/* pixel_sample.h - how prism_render takes the samples of one pixel: the
 * option checks, the stratification, each sample's eye ray and wavelength
 * jitter, and the integrator call. Shared by the frame (render.c) and the
 * inspector (trace_pixel.c), so a pixel's ray tree is the rendered one. */
#ifndef PRISM_PIXEL_SAMPLE_H
#define PRISM_PIXEL_SAMPLE_H

#include "../math/color.h"
#include "../math/ray.h"
#include "../scene/scene.h"
#include "camera.h"
#include "whitted.h"

/* Size, spp, depth and wavelength limits, and a prepared scene. */
prism_status render_options_check(const scene *s, const prism_render_options *opt, prism_error *err);
/* Strata per axis: samples per pixel = strata^2 (1 with compat). */
int pixel_strata(const prism_render_options *opt);
/* The integrator settings of a frame (no recorder). */
whitted render_integrator(const scene *s, const prism_render_options *opt);
/* Sample k's eye ray, and in *integ base's settings for it (its
 * wavelength jitter and light strata). */
ray pixel_sample_setup(const whitted *base, const camera *cam, const prism_render_options *opt, int strata, int px,
                       int py, int k, whitted *integ);
/* pixel_sample_setup of pixels x0 .. x0+lanes-1 of row py into r[i] and
 * integ[i]: one call for a packet's eye rays. */
void pixel_sample_setup_row(const whitted *base, const camera *cam, const prism_render_options *opt, int strata,
                            int x0, int lanes, int py, int k, ray *r, whitted *integ);
/* pixel_sample_setup_row where integ[i] hold base's settings already (a
 * packet's, copied once): only each sample's own (its wavelength jitter
 * and light strata) are written. The rays' directions are made in SIMD
 * lanes, the same bits as pixel_sample_setup's. */
struct packet_rays;
void pixel_sample_row(const whitted *base, const camera *cam, const prism_render_options *opt, int strata, int x0,
                      int lanes, int py, int k, ray *r, whitted *integ);
/* pixel_sample_row, with the rays also written into lanes lane0 ..
 * lane0 + lanes - 1 of pr (origins and directions; lane0 + lanes <= 8):
 * a packet's eye rays as the packet queries read them. */
void pixel_sample_row_lanes(const whitted *base, const camera *cam, const prism_render_options *opt, int strata,
                            int x0, int lanes, int py, int k, ray *r, whitted *integ, struct packet_rays *pr,
                            int lane0);
/* sample_1d_keyed(pixel[i], key) into out[i] for i < n (n <= 8; the other
 * lanes get finite values), in SIMD lanes where the packet kernels run
 * AVX2: the same bits. kind: -1 as pixel_sample_row takes it; for tests 0
 * scalar, 1 AVX2 (the caller checks the CPU has it). */
void pixel_jitter_lanes(const uint64_t pixel[8], uint64_t key, int n, double out[8], int kind);
/* Radiance of sample k (0 .. strata^2-1) of pixel (px, py), py from the top. */
rgb pixel_sample_radiance(const whitted *base, const camera *cam, const prism_render_options *opt, int strata,
                          int px, int py, int k);

#endif
