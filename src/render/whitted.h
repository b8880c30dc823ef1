/* whitted.h - the recursive integrator (Whitted 1980; Ray Tracing II,
 * "Recursive Ray Tracing"): local shading with shadow rays, then mirror
 * reflection and Snell refraction, cut at a depth limit and once a path's
 * weight is negligible. */
#ifndef PRISM_WHITTED_H
#define PRISM_WHITTED_H

#include "../math/color.h"
#include "../math/ray.h"
#include "../scene/scene.h"
#include "light_sample.h"
#include "scene_trace.h"
#include "scene_trace_packet.h"

typedef struct {
    const scene *s;
    int max_depth;       /* reflected/refracted generations allowed */
    double min_weight;   /* a child ray whose weight is below this is not traced */
    trace_stats *stats;
    int n_wavelengths;   /* bundle size where a path meets a dispersive interface (0 = 16) */
    double lambda_jitter;/* in [0,1): shared offset of the bundle's strata, per pixel sample */
    struct prism_ray_tree *tree; /* the inspector's recorder (ray_tree.h); NULL in renders */
    bool caustics;       /* shadow rays stop at glass: its light comes as photons (sppm.h) */
    light_sampling light;/* which pixel sample this is, for the area lights' strata */
    bool course_ties;    /* --compat: triangles decided as the course renderer does (scene_trace) */
    bool lambda_jitter_used; /* pixel_sample.h: the render reads lambda_jitter (else it is not drawn) */
    /* Found ahead by the renderer's eye packets (render.c, scene_trace_packet.h):
     * shadow rays' answers (scene_trace.h); NULL otherwise. (The eye ray's
     * surface comes as whitted_radiance_hit's argument.) */
    const shadow_ahead *shadows_ahead;
    /* The environment is the background colour alone (no cube map, no
     * visible sun): set by render_integrator; false asks environment.c. */
    bool background_only;
    /* Which hits the shading lanes serve (whitted_lanes.h: whitted_lanes_serving),
     * the same for a whole render: set by render_integrator, so the switches
     * (whitted_shading_lanes, packet_force_sse2) apply from the next render
     * on; 0 (LANES_ASK) asks for each packet. */
    unsigned char lanes_serving;
    /* No path's medium dims it (whitted_dims_by_distance false): the waves
     * leave transmittance out. Set by render_integrator; false asks each hit. */
    bool dims_none;
} whitted;

/* Radiance arriving along r (dir unit length). depth is r's generation (0
 * for eye rays), weight its contribution to the pixel so far, medium the
 * object whose inside r travels through (-1 for air). The path is RGB until
 * it meets a dispersive interface, where it continues as a bundle of
 * wavelengths whose radiance is turned back into RGB (optics/spectrum.h). */
rgb whitted_radiance(const whitted *w, const ray *r, int depth, rgb weight, int medium);

/* whitted_radiance(w, r, 0, (1,1,1), -1) for an eye ray whose surface the
 * caller has found already: si is what scene_trace(s, r, RAY_CAMERA,
 * w->course_ties, ...) gives for r, NULL when it finds none. */
rgb whitted_radiance_hit(const whitted *w, const ray *r, const surface_interaction *si);

/* whitted_radiance_hit(&w[i], &r[i], found bit i ? &si[i] : NULL) into
 * out[i] for lanes 0 .. n-1 of an eye packet: the hits the course lanes
 * serve (course_lanes.h: matte course materials, no child rays) shaded
 * eight at a time, each light's shadow rays as one packet of pk (the eye
 * packets' scene; NULL: one by one), the others one by one; the same bits.
 * Every w[i] shares the scene and the settings (only shadows_ahead may
 * differ). */
void whitted_radiance_hits(const whitted w[SCENE_PACKET_SIZE], const packet_scene *pk,
                           const ray r[SCENE_PACKET_SIZE], const surface_interaction si[SCENE_PACKET_SIZE],
                           unsigned found, int n, rgb out[SCENE_PACKET_SIZE]);

/* The same path traced spectrally from the start: a bundle of wavelengths
 * at the eye (`--spectral`). */
rgb whitted_radiance_spectral(const whitted *w, const ray *r);

/* ---- packets of eye hits (render.c) ---- */

/* Does whitted_radiance_packet serve paths of w: RGB, no recorder, no
 * caustics, no rain, no counters (and not switched off)? */
bool whitted_packet_serves(const whitted *w);

/* Whether whitted_radiance_packet serves where it would. Process-wide; for
 * tests and measurements. Default: 1. */
void whitted_packet_recursion(int on);

/* whitted_radiance_hit(&w[i], &r[i], found bit i ? &si[i] : NULL) into
 * out[i] for each lane i in active (lanes 0 .. n-1), with the eye packet's
 * hits si (and w[i].shadows_ahead, one array: NULL in every lane or
 * w[0].shadows_ahead + i) as given: the recursion's mirror and
 * refracted rays traced generation by generation as packets
 * (scene_trace_packet); the same bits. Every w[i] must be served
 * (whitted_packet_serves) and share the scene and the settings. rays and
 * hits: the same rays and hits also as arrays, as whitted_shadows_ahead
 * takes them (either NULL: read from r, si). */
struct packet_finish;
void whitted_radiance_packet(const whitted w[SCENE_PACKET_SIZE], const packet_scene *pk,
                             const ray r[SCENE_PACKET_SIZE], const struct packet_rays *rays,
                             const surface_interaction si[SCENE_PACKET_SIZE], const struct packet_finish *hits,
                             unsigned found, unsigned active, rgb out[SCENE_PACKET_SIZE]);

/* Tests: what the packet recursion's waves (after the eye packet's) did
 * since counting was turned on: waves traced, those whose hits came back
 * as arrays (scene_trace_packet_hits), those whose rays are not in lanes
 * 0 .. n-1 (a ray keeps its eye lane), groups of four consecutive hits the
 * shading lanes read from those arrays, other groups (read lane by lane),
 * hits the scalar code shaded where the lanes serve the scene, waves whose
 * shadow rays went ahead (whitted_shadows_ahead).
 * Process-wide; off by default (a relaxed load a wave); turning it on
 * zeroes the counts. */
typedef struct {
    long waves, waves_arrays, waves_gapped, lane_rows, lane_gathers, scalar_hits, waves_ahead;
} whitted_wave_counts;
void whitted_wave_counting(int on);
whitted_wave_counts whitted_wave_counted(void);

/* The shadow rays local shading will ask for first at the hits si (bit i
 * of found) of rays r, towards the point or directional light light_index
 * (from the side the light is on), set up as shading sets them up and
 * traced as one packet into ahead[i]; shading takes each (shadow_ahead_for)
 * instead of computing it again. Where this guesses that shading traces no
 * ray, shading still does whatever it does. ahead[i].si must be NULL on
 * entry. rays and hits: the same rays and hits also as arrays (rays as
 * scene_trace_packet_lanes reads them, hits as scene_trace_packet_hits
 * writes them; either NULL: read from r and si). */
void whitted_shadows_ahead(const scene *s, const packet_scene *pk, int light_index, const ray r[SCENE_PACKET_SIZE],
                           const struct packet_rays *rays, const surface_interaction si[SCENE_PACKET_SIZE],
                           const struct packet_finish *hits, unsigned found, shadow_ahead ahead[SCENE_PACKET_SIZE]);

/* Whether a path of s may travel inside an object whose material dims it
 * by distance (kt^distance): some such object lets rays in (its material
 * transmissive, or a mesh's vertex materials may be). Else the waves'
 * transmittance is 1 everywhere. */
bool whitted_dims_by_distance(const scene *s);

/* Whether the waves' secondary hits send their shadow rays towards light
 * light_index ahead as packets too (whitted_shadows_ahead), as they do where
 * that measured faster: a point light, the set-up in lanes, a scene of
 * spheres and squares only (packet_scene.analytic). */
bool whitted_secondary_shadows_pay(const scene *s, const packet_scene *pk, int light_index);

/* 1: the packets' shading set-up lane by lane in scalar code; 0 (default):
 * in SIMD lanes (AVX2) where the CPU and the packet scene have them. The
 * same bits either way. Process-wide; for tests and measurements. */
void whitted_lanes_scalar(int on);

#endif
