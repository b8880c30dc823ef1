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
#include "scene_packet_lanes.h"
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
/* A packet's eye rays sample after sample (render_packet): the nx x ny
 * pixels from (x0, y0), lane i the pixel x0 + i % nx of row y0 + i / nx
 * (nx * ny <= 8). pixel_packet_begin sets up what every sample shares: the
 * rays' origins in r and in pr (every lane; tmax infinite), each integ[i]'s
 * pixel (integ[i] hold base's settings already); pixel_packet_sample then
 * writes sample k's directions into r and pr (lanes nx * ny .. 7 repeat
 * lane 0, as packet_rays_complete makes them) and its settings into integ:
 * the same bits as pixel_sample_setup of each pixel. base, and what r,
 * integ and pr point to, must stay in place between the calls. */
typedef struct pixel_packet {
    const whitted *base;
    int n, lanes, jitter_kind;
    int W, H;                                           /* the image's size */
    int nx;                                             /* the block's columns (pixel_packet_at) */
    bool jitters;                                       /* pixel_mul is read: jittered samples or wavelengths */
    _Alignas(32) uint64_t pixel_mul[SCENE_PACKET_SIZE]; /* sample_pixel_mul(py W + px) of each lane, if jitters */
    packet_camera_in in;                                /* the camera kernel's input, lane by lane */
} pixel_packet;
void pixel_packet_begin(pixel_packet *pp, const whitted *base, const camera *cam, const prism_render_options *opt,
                        int strata, int x0, int nx, int y0, int ny, ray *r, whitted *integ, struct packet_rays *pr);
void pixel_packet_sample(pixel_packet *pp, int k, ray *r, whitted *integ, struct packet_rays *pr);
/* pixel_packet_begin in two parts, for packets one after another that keep
 * r, integ and pr (render.c: a tile's packets). pixel_packet_frame writes
 * what every packet of the frame shares, once: the camera kernel's input,
 * the origins of r[0 .. lanes-1] and their integ's lambda_jitter 0, every
 * lane of pr's origins and tmax. pixel_packet_at then writes a packet's own
 * pixels (their ids, columns and rows, integ[i].light.pixel), and samples
 * follow as after pixel_packet_begin; nothing else may write what
 * pixel_packet_frame wrote in between (the packet queries and shading only
 * read r, pr and integ). nx * ny <= lanes. */
void pixel_packet_frame(pixel_packet *pp, const whitted *base, const camera *cam, const prism_render_options *opt,
                        int strata, int lanes, ray *r, whitted *integ, struct packet_rays *pr);
void pixel_packet_at(pixel_packet *pp, int x0, int nx, int y0, int ny, whitted *integ);
/* The film's values of the block pixel_packet_at set (pixel_store_row's):
 * its row v from dst + v * stride floats, pixel u of it from sum[v * nx +
 * u]; four components an AVX instruction where the packet kernels run
 * AVX2, else pixel_store_row's lanes. The same bits either way. */
void pixel_packet_store(const pixel_packet *pp, float *dst, size_t stride, const rgb *sum, double scale);
/* sample_1d_keyed(pixel[i], key) into out[i] for i < n (n <= 8; the other
 * lanes get finite values), in SIMD lanes where the packet kernels run
 * AVX2 (or AVX-512DQ): the same bits. kind: -1 as pixel_sample_row takes
 * it; for tests 0 scalar, 1 AVX2, 2 AVX-512 (the caller checks the CPU has
 * it). */
void pixel_jitter_lanes(const uint64_t pixel[8], uint64_t key, int n, double out[8], int kind);
/* The film's values of n pixels in a row: dst[3i + c] = (float)v for
 * v = sum[i]'s component c times scale, clamped as the film stores floats
 * (NaN and anything not above 0 is 0, anything not below FLT_MAX is
 * FLT_MAX). Two components an SSE2 instruction, the scalar rule's bits. */
void pixel_store_row(float *dst, const rgb *sum, int n, double scale);
/* Radiance of sample k (0 .. strata^2-1) of pixel (px, py), py from the top. */
rgb pixel_sample_radiance(const whitted *base, const camera *cam, const prism_render_options *opt, int strata,
                          int px, int py, int k);

#endif
