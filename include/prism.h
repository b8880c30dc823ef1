/* prism.h - the public API of libprism, a recursive (Whitted-style) ray tracer.
 * The `prism` command is a client of this header only. The library never
 * prints and never exits: every fallible call returns a prism_status and fills
 * a caller-owned prism_error. */
#ifndef PRISM_H
#define PRISM_H

#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

#if defined(__GNUC__)
#define PRISM_API __attribute__((visibility("default")))
#else
#define PRISM_API
#endif

#define PRISM_VERSION_MAJOR 0
#define PRISM_VERSION_MINOR 1
#define PRISM_VERSION_PATCH 0
#define PRISM_VERSION_STRING "0.1.0"

typedef enum {
    PRISM_OK = 0,
    PRISM_ERR_IO,          /* a file could not be read or written */
    PRISM_ERR_PARSE,       /* malformed input; file/line/col say where */
    PRISM_ERR_RANGE,       /* a number or size outside what is allowed */
    PRISM_ERR_NOMEM,       /* an allocation failed */
    PRISM_ERR_INVALID_ARG, /* a caller passed something meaningless */
    PRISM_ERR_INTERRUPTED, /* the render was cancelled */
    PRISM_ERR_LIMIT        /* an input would take the scene past the memory limit (prism_set_memory_limit) */
} prism_status;

/* Where and why a call failed. line/col are 1-based, 0 when not applicable.
 * Zero-initialize before use: the first error recorded wins. */
typedef struct {
    prism_status code;
    char file[512];
    int line, col;
    char msg[512];
} prism_error;

/* "file:line:col: msg" (or less when position is unknown) into buf. */
PRISM_API void prism_error_format(const prism_error *err, char *buf, size_t size);
PRISM_API const char *prism_status_string(prism_status s);
PRISM_API const char *prism_version(void);

/* ---- scenes ------------------------------------------------------------ */

typedef struct prism_scene prism_scene;

/* Whitted's 1980 scene: checkerboard floor, a glass and a mirror sphere. */
PRISM_API prism_status prism_scene_create_default(prism_scene **out, prism_error *err);
/* Loads a .ray scene, or a .ply/.obj mesh framed by a default camera and light. */
PRISM_API prism_status prism_scene_load(const char *path, prism_scene **out, prism_error *err);
/* Parses a .ray scene held in memory (standard input, a generator's output):
 * name is used in messages, files it names are found under base_dir ("" or
 * NULL: the working directory). */
PRISM_API prism_status prism_scene_load_ray_text(const char *text, size_t len, const char *name,
                                                 const char *base_dir, prism_scene **out, prism_error *err);
PRISM_API void prism_scene_free(prism_scene *scene);
/* Width/height the scene's camera asks for (aspect ratio) given a width. */
PRISM_API double prism_scene_aspect(const prism_scene *scene);
/* Optional environment cube map: any one face file; the other five are found
 * by name (pos/neg/positive/negative + x/y/z). */
PRISM_API prism_status prism_scene_set_cubemap(prism_scene *scene, const char *face_path, prism_error *err);

/* What a loaded scene holds (prism_scene_get_info). */
#define PRISM_MAX_OBJECT_KINDS 16
typedef struct {
    size_t n_objects;                        /* objects placed (a mesh object counts once) */
    size_t n_by_kind[PRISM_MAX_OBJECT_KINDS]; /* by kind; prism_object_kind_name(k) names kind k */
    size_t n_triangles;                      /* of all mesh objects */
    size_t n_lights;                         /* every light source, of any kind */
    size_t n_point_lights, n_directional_lights;
    size_t n_materials, n_textures;
    size_t n_unbounded;                      /* objects without finite bounds (planes) */
    double bounds_lo[3], bounds_hi[3];       /* world box of the bounded objects; lo > hi when none */
    size_t texture_bytes, mesh_bytes;        /* decoded texels and mesh arrays in memory */
    int has_ambient;                         /* a non-black ambient light */
    int has_emission;                        /* an object whose material emits (ke) */
    int has_cubemap;
    double eye[3], look[3], up[3];           /* the camera as the scene gives it (raw vectors) */
    double fov_deg;                          /* full vertical angle of the scene's frame */
    double aspect;                           /* width / height the scene asks for */
    size_t n_spot_lights, n_beam_lights, n_area_lights; /* the other kinds of n_lights */
} prism_scene_info;

PRISM_API void prism_scene_get_info(const prism_scene *scene, prism_scene_info *info);
/* "sphere", "box", ...; "object" for a kind without a name. */
PRISM_API const char *prism_object_kind_name(int kind);

/* Where a scene's loading went, in wall seconds (prism_scene_get_timings):
 * for `PRISM_TIMINGS=1 prism render` and benchmarks. parse excludes the
 * meshes and textures it builds; a built-in scene reports zeros. */
typedef struct {
    double read;     /* reading the scene file */
    double parse;    /* lexing and parsing */
    double meshes;   /* triangulation, normals, per-vertex materials of inline meshes; PLY/OBJ files */
    double textures; /* decoding texture and cube map images */
    double bvh;      /* the triangle BVHs */
    double prepare;  /* the object BVH and the rest of the scene's preparation */
} prism_scene_timings;

PRISM_API void prism_scene_get_timings(const prism_scene *scene, prism_scene_timings *out);

/* Camera overrides (prism_scene_set_view); each has_ flag says whether its
 * field is given. eye and look_at are points, up a direction; without
 * look_at the view direction is kept. fov_deg is the full angle the scene's
 * frame spans vertically (as the .ray format's fov), in (0, 180). */
typedef struct {
    int has_eye, has_look_at, has_up, has_fov;
    double eye[3], look_at[3], up[3];
    double fov_deg;
} prism_view;

/* Changes the scene's camera; PRISM_ERR_RANGE for a view that does not
 * exist (eye at look_at, up along the view, fov out of range). */
PRISM_API prism_status prism_scene_set_view(prism_scene *scene, const prism_view *view, prism_error *err);

/* ---- rendering --------------------------------------------------------- */

/* Called from render threads (serialized by the library) as tiles finish. */
typedef void (*prism_progress_fn)(void *user, int tiles_done, int tiles_total);

typedef struct {
    int width, height;       /* pixels */
    int spp;                 /* samples per pixel, rounded to a square for stratification */
    int max_depth;           /* recursion limit; 0 = eye rays and shadows only */
    double min_weight;       /* paths whose weight falls below this are cut (1/256) */
    int n_threads;           /* 0 = all cores */
    int compat;              /* course renderer: 1 ray through each pixel's lower-left corner */
    int spectral;            /* trace every path as a wavelength bundle, not only past dispersive surfaces */
    int n_wavelengths;       /* wavelengths per bundle (default 16, at most 64) */
    int light_samples;       /* shadow rays per area light at each shading point (default 16, at most 4096) */
    int region[4];           /* x0,y0,x1,y1 of the pixels to render; all zero = whole image */
    /* Caustics: light carried from the lights through mirrors and glass onto
     * diffuse surfaces, by spectral progressive photon mapping. Off by
     * default (the image is then exactly the Whitted one). With it on,
     * shadow rays no longer pass transmissive surfaces and progress counts
     * photon passes. */
    int caustics;
    long photons;            /* photons per pass (0 = 800000) */
    int passes;              /* photon passes (0 = 8) */
    double radius;           /* starting gather radius in scene units; 0 = from the scene's size and photons */
    double time_limit;       /* seconds; > 0 stops after the last whole pass that ends within it */
    prism_progress_fn progress;
    void *progress_user;
    const atomic_int *cancel; /* render stops (PRISM_ERR_INTERRUPTED) when *cancel becomes non-zero;
                               * any thread (or a signal handler) may set it while the render runs */
} prism_render_options;

PRISM_API void prism_render_options_default(prism_render_options *opt);

/* Linear RGB radiance, row-major from the top row, 3 floats per pixel. */
typedef struct {
    int width, height;
    float *pixels;
} prism_image;

PRISM_API prism_status prism_render(const prism_scene *scene, const prism_render_options *opt,
                                    prism_image **out, prism_error *err);
PRISM_API prism_image *prism_image_create(int width, int height);
PRISM_API void prism_image_free(prism_image *img);
/* Writes by extension: .png (sRGB, 8 bit), .ppm (sRGB, 8 bit), .pfm (linear
 * float), .exr (OpenEXR, linear half RGB), .jpg/.jpeg (sRGB, quality 90).
 * compat_quantize: store floor(255*clamp(c)) without sRGB encoding, as the
 * course renderer does. The file appears whole or not at all (temp + rename). */
PRISM_API prism_status prism_image_write(const prism_image *img, const char *path, int compat_quantize,
                                         prism_error *err);

/* Image file formats. */
typedef enum {
    PRISM_FORMAT_PNG = 0, /* sRGB, 8 bit */
    PRISM_FORMAT_PPM,     /* binary P6, sRGB, 8 bit */
    PRISM_FORMAT_PFM,     /* linear float RGB, little endian */
    PRISM_FORMAT_EXR,     /* OpenEXR: linear RGB, half (or float: exr_float), ZIP-compressed scan lines */
    PRISM_FORMAT_JPEG     /* JFIF, sRGB, 8 bit (jpeg_quality) */
} prism_image_format;

/* The format of a path's extension ("out.PNG") or of a bare name ("pfm"),
 * case-insensitive; -1 when unknown. */
PRISM_API int prism_image_format_from_name(const char *path_or_name);
/* "png", "ppm", ... ("unknown" for anything else). */
PRISM_API const char *prism_image_format_name(int format);
/* Whether prism_image_write knows the path's extension (so a CLI can refuse
 * before rendering). */
PRISM_API int prism_image_format_known(const char *path);

typedef struct {
    int format;          /* a prism_image_format, or -1: by the path's extension */
    int compat_quantize; /* 8-bit formats: floor(255*clamp(c)), no sRGB curve (the course's output) */
    int jpeg_quality;    /* JPEG: 1..100; 0 = 90 (from 90 up the colour is not subsampled) */
    int exr_float;       /* OpenEXR: 32-bit float channels (default 16-bit half) */
    int n_threads;       /* PNG: threads deflating (0 = all cores); the bytes do not depend on it */
} prism_image_write_options;

/* format -1, everything else 0. */
PRISM_API void prism_image_write_options_default(prism_image_write_options *wo);
/* Writes to path through a temporary file renamed into place: the file
 * appears whole or not at all, and no temporary file is left on any error.
 * A write error names its cause ("cannot write: No space left on device"). */
PRISM_API prism_status prism_image_write_with(const prism_image *img, const char *path,
                                              const prism_image_write_options *wo, prism_error *err);
/* Writes to an open stream (standard output, a pipe, a device) and flushes
 * it; wo->format must be set. name is used in error messages only. */
PRISM_API prism_status prism_image_write_stream(const prism_image *img, FILE *fp, const char *name,
                                                const prism_image_write_options *wo, prism_error *err);
PRISM_API prism_status prism_image_read_pfm(const char *path, prism_image **out, prism_error *err);
/* prism_render, then prism_image_write_stream (fp given; name for messages)
 * or prism_image_write_with (fp NULL: to path, whole or not at all), in one
 * pass where it can: a PNG's rows are encoded and deflated on the render's
 * threads as it finishes each band of them, so the float image is never
 * held whole (a few bands of it instead, and the deflated bytes). The same
 * bytes as the two calls. Other formats, and renders with caustics, take
 * the two calls. Nothing is written when the render fails or stops. */
PRISM_API prism_status prism_render_write(const prism_scene *scene, const prism_render_options *opt,
                                          const prism_image_write_options *wo, const char *path, FILE *fp,
                                          prism_error *err);

/* ---- meshes and the ray kernel (prism trace-rays) ----------------------- */

typedef struct prism_mesh prism_mesh;
/* .ply (ascii, binary little/big endian) or .obj; polygons fan-triangulated in file order. */
PRISM_API prism_status prism_mesh_load(const char *path, prism_mesh **out, prism_error *err);
PRISM_API void prism_mesh_free(prism_mesh *mesh);
PRISM_API size_t prism_mesh_triangle_count(const prism_mesh *mesh);
PRISM_API size_t prism_mesh_vertex_count(const prism_mesh *mesh);

typedef struct {
    int spatial_splits; /* SBVH: split references of triangles straddling a plane */
    int n_threads;      /* for the build; 0 = all cores */
} prism_bvh_options;

typedef struct prism_accel prism_accel;
PRISM_API prism_status prism_accel_build(const prism_mesh *mesh, const prism_bvh_options *opt,
                                         prism_accel **out, prism_error *err);
PRISM_API void prism_accel_free(prism_accel *accel);

/* Records of the ray-set files (shared/formats/rays.md). */
typedef struct {
    float ox, oy, oz, tnear, dx, dy, dz, tfar;
} prism_ray_record;
typedef struct {
    float t;       /* +inf on a miss */
    uint32_t prim; /* 0xffffffff on a miss */
} prism_hit_record;

PRISM_API void prism_accel_intersect(const prism_accel *accel, const prism_ray_record *rays, size_t n,
                                     prism_hit_record *hits, int n_threads);
PRISM_API void prism_accel_occluded(const prism_accel *accel, const prism_ray_record *rays, size_t n,
                                    uint8_t *occluded, int n_threads);

/* Packets for coherent rays (the camera rays of a tile, shadow rays from
 * nearby points towards one light): up to PRISM_PACKET_SIZE rays traced
 * together (AVX2 where the CPU has it, else ray by ray), the same answers as
 * the single-ray calls bit for bit. Bit i of active selects rays[i]; the
 * outputs of inactive rays are left untouched. Incoherent rays gain nothing:
 * trace those with the calls above. */
#define PRISM_PACKET_SIZE 8
PRISM_API void prism_accel_intersect_packet(const prism_accel *accel, const prism_ray_record *rays, unsigned active,
                                            prism_hit_record *hits);
PRISM_API void prism_accel_occluded_packet(const prism_accel *accel, const prism_ray_record *rays, unsigned active,
                                           uint8_t *occluded);
/* As prism_accel_intersect / _occluded, the records taken as packets of
 * consecutive ones (in array order: the rays of a scanline or of a tile
 * should be neighbours): 16 rays where the CPU has AVX-512, else
 * PRISM_PACKET_SIZE (prism_accel_packet_width). */
PRISM_API void prism_accel_intersect_packets(const prism_accel *accel, const prism_ray_record *rays, size_t n,
                                             prism_hit_record *hits, int n_threads);
PRISM_API void prism_accel_occluded_packets(const prism_accel *accel, const prism_ray_record *rays, size_t n,
                                            uint8_t *occluded, int n_threads);
/* As prism_accel_occluded, for incoherent rays (diffuse bounces, shadow rays
 * of scattered points): sorted by direction octant into streams of 32 rays
 * that traverse the BVH together, each ray tested on its own. */
/* As prism_accel_intersect, for incoherent rays: the rays' setup made for 16
 * rays at a time in vector lanes, the 16 down the tree's first levels
 * together, then each ray on its own; the same closest hits bit for bit. */
PRISM_API void prism_accel_intersect_stream(const prism_accel *accel, const prism_ray_record *rays, size_t n,
                                            prism_hit_record *hits, int n_threads);
PRISM_API void prism_accel_occluded_stream(const prism_accel *accel, const prism_ray_record *rays, size_t n,
                                           uint8_t *occluded, int n_threads);
/* The rays per packet of prism_accel_*_packets on this machine: 16, 8, or 1
 * (no packet kernel: ray by ray). */
PRISM_API int prism_accel_packet_width(const prism_accel *accel);

typedef struct {
    size_t n_triangles;
    size_t n_references; /* triangle references in leaves (> n_triangles with spatial splits) */
    size_t n_nodes, n_leaves;
    int max_depth;
    double sah_cost;
    size_t bytes;        /* BVH plus triangle data */
} prism_accel_stats;
PRISM_API void prism_accel_get_stats(const prism_accel *accel, prism_accel_stats *stats);


/* ---- the ray tree of one pixel sample (prism trace-pixel, prism serve) -- */

/* What made a ray. */
typedef enum {
    PRISM_RAY_EYE,        /* from the camera */
    PRISM_RAY_SHADOW,     /* towards a light (any-hit query, may pass transmissive blockers) */
    PRISM_RAY_REFLECTED,  /* mirror reflection */
    PRISM_RAY_REFRACTED,  /* Snell refraction (into or out of an object) */
    PRISM_RAY_TIR,        /* total internal reflection */
    PRISM_RAY_MEDIUM,     /* the part of its parent inside one rain box: the light its drops scatter in */
    PRISM_RAY_PHOTON      /* caustics (opt.caustics): a pixel's photon gather, or a segment of a photon's path */
} prism_ray_kind;

/* What a PRISM_RAY_PHOTON node is. */
typedef enum {
    PRISM_PHOTON_GATHER,  /* the pixel's caustic estimate at its visible point */
    PRISM_PHOTON_SEGMENT  /* one straight piece of a photon's path from a light to the gather */
} prism_photon_role;

/* One ray of the tree. Colours are linear RGB; a ray traced at a single
 * wavelength (dispersion, --spectral) carries its value in all three
 * channels of its own fields and its contribution in RGB. Vectors are world
 * space; directions are unit length, so t is a distance. */
typedef struct {
    prism_ray_kind kind;
    int parent;               /* index of the ray that spawned this one; -1 for eye rays */
    int depth;                /* reflection/refraction generation (eye and its shadow rays 0) */
    double wavelength;        /* nm; 0 for an RGB ray */
    double origin[3], direction[3];
    double weight[3];         /* the path's weight when this ray started (min_weight cut-off) */
    double factor[3];         /* the weight this ray's radiance gets in its parent (Fresnel R or T, kr, kt); 1 for eye rays */
    /* what it met; shadow rays: hit = 1 when something blocks or tints it */
    int hit;
    double t;                 /* distance to the hit; INFINITY on a miss; shadow rays: to the first blocker, or to the light */
    int object, material;     /* scene indices, -1 for none */
    int object_line, material_line; /* lines in the scene file (0: built-in or unknown) */
    const char *object_kind;  /* "sphere", "box", "square", "plane", "cylinder", "cone", "mesh", or "" */
    double point[3], geometric_normal[3], shading_normal[3]; /* normals as the shading uses them (towards the ray's side) */
    int entering;             /* the ray arrives from outside the surface */
    /* the interface at the hit (from the hit's reflected/refracted split) */
    double n1, n2;            /* index on the arriving side and beyond */
    double fresnel_r[3], fresnel_t[3]; /* reflection and transmission weights used */
    int tir;                  /* total internal reflection at the hit */
    double emission[3], ambient[3];    /* ke and ka * ambient at the hit */
    /* rain along the ray (1 and 0 without): what it lets through, and the
     * sunlight its drops scatter into the ray towards the ray's origin */
    double medium_transmittance, inscatter[3];
    /* shadow rays: the light and its local terms at the parent's hit point */
    int light;                /* index of the light, -1 for other rays */
    double transmittance[3];  /* light arriving through the shadow ray: 1 clear, 0 blocked */
    double diffuse[3], specular[3]; /* S * I_L * f_dist * kd (N.L) and ... ks (R.V)^n */
    double n_dot_l, r_dot_v, attenuation;
    /* bookkeeping: radiance is what the ray returned to its parent;
     * contribution is what this ray's own terms add to the sample, so the
     * contributions of all rays sum to the sample's colour */
    double radiance[3];
    double throughput[3];     /* factor from this ray's own terms to the sample */
    double contribution[3];
    /* PRISM_RAY_MEDIUM (also medium_transmittance: e^-tau of this box, and
     * inscatter: its drops' light as seen from its parent's origin) */
    double optical_depth;     /* tau over the segment */
    int medium_index, medium_samples; /* the rain box; its single-scattering samples */
    /* PRISM_RAY_PHOTON */
    prism_photon_role photon_role;
    long photon_index;        /* segment: the photon's index in its pass; gather: -1 */
    int photon_pass, photon_bounce; /* segment: its pass and bounce (0 leaves the light) */
    double photon_power[3];   /* segment: its power there, before the light's distance falloff (the light's
                                 power over the chance of choosing it; the estimate divides by photons emitted) */
    int gather_passes;        /* gather: passes, photons per pass */
    long photons_per_pass;
    double gather_radius, gather_photons, gather_flux[3]; /* the pixel's R, N and tau after the last pass */
    double gather_value[3];   /* tau / (pi R^2 N_emitted): what the caustics add to the pixel */
    double last_radius;       /* the last pass's gather radius, */
    long last_found;          /* photons found in it, */
    double last_flux[3];      /* their flux (the eye path's weight times kd times their power) */
    int paths_shown;          /* photon paths of the last pass recorded as segments below the gather */
    long paths_found;         /* photons of the last pass traced again that landed within last_radius (= last_found) */
} prism_ray_node;

typedef struct prism_ray_tree prism_ray_tree;

/* The ray tree of sample k of pixel (x, y), x from the left, y from the top,
 * as prism_render with the same options traces it (width, height, spp,
 * max_depth, min_weight, compat, spectral, n_wavelengths, and caustics with
 * photons, passes, radius; region, threads, progress and cancel are
 * ignored). k is in 0 .. prism_pixel_sample_count-1. With caustics the
 * pixel's photon gather (the same for each sample) is a PRISM_RAY_PHOTON
 * node: its passes are traced again for this one pixel, which takes as long
 * as the render's photon passes. */
PRISM_API prism_status prism_trace_pixel(const prism_scene *scene, const prism_render_options *opt, int x, int y,
                                         int k, prism_ray_tree **out, prism_error *err);
/* How many samples prism_render takes per pixel with these options. */
PRISM_API int prism_pixel_sample_count(const prism_render_options *opt);
PRISM_API size_t prism_ray_tree_count(const prism_ray_tree *tree);
PRISM_API const prism_ray_node *prism_ray_tree_node(const prism_ray_tree *tree, size_t i);
/* The sample's colour as the integrator returned it (before the film's
 * clamp); the nodes' contributions sum to it. */
PRISM_API void prism_ray_tree_radiance(const prism_ray_tree *tree, double rgb_out[3]);
/* Non-zero when the tree hit the recorder's size limit: rays past it were
 * traced but not recorded, so the sum rule does not hold. */
PRISM_API int prism_ray_tree_truncated(const prism_ray_tree *tree);
PRISM_API void prism_ray_tree_free(prism_ray_tree *tree);
PRISM_API const char *prism_ray_kind_name(prism_ray_kind kind);

/* ---- the scene's contents, for viewers ----------------------------------- */

typedef struct {
    const char *kind;         /* as prism_ray_node.object_kind */
    double to_world[12];      /* object -> world, row-major 3x4 (unit shape to placed shape) */
    int capped;               /* cylinder, cone */
    double r_bottom, r_top, height; /* cone */
    size_t n_triangles;       /* mesh */
    int line;                 /* in the scene file, 0 unknown */
    int material, material_line;
    double diffuse[3], specular[3], reflective[3], transmissive[3];
    double index;
} prism_object_info;

typedef struct {
    int directional;          /* 0: point light */
    double position[3], direction[3], color[3];
} prism_light_info;

typedef struct {
    double position[3], look[3], up[3];
    double fov_deg, aspect;
} prism_camera_info;

PRISM_API size_t prism_scene_object_count(const prism_scene *scene);
PRISM_API int prism_scene_object(const prism_scene *scene, size_t i, prism_object_info *out); /* 0 on success */
/* Up to max triangles of mesh object i from triangle first, 9 floats each
 * (three object-space vertices); returns how many were written. */
PRISM_API size_t prism_scene_mesh_triangles(const prism_scene *scene, size_t i, size_t first, size_t max,
                                            float *xyz);
PRISM_API size_t prism_scene_light_count(const prism_scene *scene);
PRISM_API int prism_scene_light(const prism_scene *scene, size_t i, prism_light_info *out);
PRISM_API void prism_scene_camera(const prism_scene *scene, prism_camera_info *out);

/* ---- memory ----------------------------------------------------------- */

/* The memory budget of one scene's decoded textures and meshes together.
 * Every load that adds to a scene (prism_scene_load, _load_ray_text,
 * prism_scene_set_cubemap) counts against its scene's total; a texture that
 * would pass the limit is refused from its header, before it is decoded, a
 * mesh once parsed, with PRISM_ERR_LIMIT naming the file. Process-wide, read
 * when a scene is created. 0 restores the default: 4 GiB, or half the
 * physical memory when that is less. */
PRISM_API void prism_set_memory_limit(size_t bytes);
PRISM_API size_t prism_memory_limit(void);

/* ---- threads ----------------------------------------------------------- */

/* The threads the library uses for n_threads = 0 (the online cores), or
 * `requested` when > 0; at most 256. */
PRISM_API int prism_thread_count(int requested);

/* The library's thread pool, for clients that schedule work of their own
 * around prism_render (the MPI front end): fn(ctx, job, worker) once for
 * every job < n_jobs on up to prism_thread_count(n_threads) threads, the
 * caller's among them (worker 0); returns when all jobs are done. worker is
 * dense from 0 and names the thread running the job. */
typedef void (*prism_job_fn)(void *ctx, size_t job, int worker);
PRISM_API void prism_parallel_for(size_t n_jobs, int n_threads, prism_job_fn fn, void *ctx);

#ifdef __cplusplus
}
#endif
#endif
