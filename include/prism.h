/* prism.h - the public API of libprism, a recursive (Whitted-style) ray tracer.
 * The `prism` command is a client of this header only. The library never
 * prints and never exits: every fallible call returns a prism_status and fills
 * a caller-owned prism_error. */
#ifndef PRISM_H
#define PRISM_H

#include <stddef.h>
#include <stdint.h>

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
    PRISM_ERR_INTERRUPTED  /* the render was cancelled */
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
PRISM_API void prism_scene_free(prism_scene *scene);
/* Width/height the scene's camera asks for (aspect ratio) given a width. */
PRISM_API double prism_scene_aspect(const prism_scene *scene);
/* Optional environment cube map: any one face file; the other five are found
 * by name (pos/neg/positive/negative + x/y/z). */
PRISM_API prism_status prism_scene_set_cubemap(prism_scene *scene, const char *face_path, prism_error *err);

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
    prism_progress_fn progress;
    void *progress_user;
    volatile int *cancel;    /* render stops (PRISM_ERR_INTERRUPTED) when *cancel becomes non-zero */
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
/* Writes by extension: .png (sRGB, 8 bit), .ppm (sRGB, 8 bit), .pfm (linear float).
 * compat_quantize: store floor(255*clamp(c)) without sRGB encoding, as the
 * course renderer does. The file appears whole or not at all (temp + rename). */
PRISM_API prism_status prism_image_write(const prism_image *img, const char *path, int compat_quantize,
                                         prism_error *err);
/* Whether prism_image_write knows the path's extension (so a CLI can refuse
 * before rendering). */
PRISM_API int prism_image_format_known(const char *path);
PRISM_API prism_status prism_image_read_pfm(const char *path, prism_image **out, prism_error *err);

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

typedef struct {
    size_t n_triangles;
    size_t n_references; /* triangle references in leaves (> n_triangles with spatial splits) */
    size_t n_nodes, n_leaves;
    int max_depth;
    double sah_cost;
    size_t bytes;        /* BVH plus triangle data */
} prism_accel_stats;
PRISM_API void prism_accel_get_stats(const prism_accel *accel, prism_accel_stats *stats);

#ifdef __cplusplus
}
#endif
#endif
