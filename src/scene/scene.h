/* scene.h - the scene model: camera, lights, materials, textures and objects.
 * Built by the parsers and the default scene, read by the renderer. Shapes
 * are unit shapes placed by transforms; a mesh object refers to a mesh.
 * Intersection of the whole scene is in render/scene_trace.c. */
#ifndef PRISM_SCENE_H
#define PRISM_SCENE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <time.h>

#include "prism.h"
#include "../base/error.h"
#include "../base/memory_budget.h"
#include "../math/color.h"
#include "../math/transform.h"
#include "../optics/dispersion.h"
#include "../optics/interface.h"
#include "../geometry/shape.h"
#include "mesh.h"

/* ---- textures ---- */
typedef enum { TEX_IMAGE, TEX_CHECKER } texture_kind;

typedef struct {
    texture_kind kind;
    int width, height;  /* TEX_IMAGE */
    float *texels;      /* TEX_IMAGE: linear-as-stored RGB, 3 per texel, top row first */
    rgb even, odd;      /* TEX_CHECKER: colours of the two squares */
    double checks_per_unit; /* TEX_CHECKER: squares per unit of (u,v) */
} texture;

/* Bilinear lookup, u right, v up (v = 0 is the bottom row), wrapping. */
rgb texture_lookup(const texture *t, double u, double v);

/* ---- materials ---- */
/* fresnel_mode (constant kr/kt, Schlick, exact) is in optics/interface.h. */

/* Which rules shade the surface (docs/scene-format.md, "Renderer
 * semantics"): the course renderer's (render/course_model.h, the default of
 * .ray files) or the physically based ones. */
typedef enum {
    SHADING_COURSE,
    SHADING_PHYSICAL
} shading_model;

typedef enum {
    TRANSMIT_DISTANCE, /* kt^distance inside the medium (course format, Beer-Lambert) */
    TRANSMIT_SURFACE   /* constant kt at each surface crossing (lecture's Whitted) */
} transmission_model;

/* Material colour fields, indexable for textures. */
enum { MAT_KE, MAT_KA, MAT_KS, MAT_KD, MAT_KR, MAT_KT, MAT_N_COLORS };
enum { MAT_SHININESS, MAT_INDEX, MAT_N_SCALARS };

typedef struct {
    rgb color[MAT_N_COLORS];              /* ke ka ks kd kr kt */
    double scalar[MAT_N_SCALARS];         /* shininess (raw Phong exponent), index (interior IOR) */
    int color_map[MAT_N_COLORS];          /* texture id or -1 */
    int scalar_map[MAT_N_SCALARS];        /* texture id or -1 (luminance; shininess x128) */
    double index_outside;                 /* IOR of the medium the surface faces; 1 = air */
    shading_model model;
    fresnel_mode fresnel;
    transmission_model transmission;
    dispersion disp;                      /* n(lambda) of the interior; kind NONE = constant index */
    int line;                             /* scene file line of its `material` assignment; 0 unknown */
} material;

/* A material with every field at the course's defaults (black, shininess 0, index 1). */
material material_default(void);

/* ---- lights ---- */
typedef enum {
    LIGHT_POINT,
    LIGHT_DIRECTIONAL,
    LIGHT_SPOT, /* a point light limited to a cone, with a soft edge */
    LIGHT_BEAM, /* a collimated beam through a round or rectangular aperture; invisible */
    LIGHT_AREA  /* a disk of `radius` about position, facing `normal`; render/light_sample.h */
} light_kind;

typedef struct {
    light_kind kind;
    rgb color;      /* point, spot: intensity; directional, beam: irradiance across the light */
    vec3 position;  /* point, spot; beam: centre of the aperture */
    vec3 direction; /* directional, spot, beam: unit, the way the light travels */
    double atten_const, atten_linear, atten_quad; /* point, spot: f = min(1, 1/(a + b d + c d^2)) */
    double angular_radius; /* directional: visible sun disk, radians; 0 = invisible */
    double cos_outer, cos_inner; /* spot: cosines of the cone's half angle and of where its edge starts */
    double beam_radius;    /* beam: radius of a round aperture; 0 = the slit below */
    double slit_w, slit_h; /* beam: a rectangular aperture, slit_w along slit_u, slit_h across */
    vec3 slit_u;           /* beam: unit, perpendicular to direction */
    double radius;  /* area: the disk's radius (the course's bottom_radius) */
    vec3 normal;    /* area: unit normal of the disk's plane (docs/scene-format.md) */
} light;

/* ---- camera ---- */
typedef struct {
    vec3 position;
    vec3 look;   /* view direction (raw, may be non-unit: course semantics) */
    vec3 up;     /* up vector (raw) */
    double fov_deg; /* full vertical angle; <= 0 means image-plane height 1 at unit distance */
    double aspect;  /* width / height */
} camera_desc;

/* ---- objects ---- */
typedef enum {
    OBJ_SPHERE,
    OBJ_BOX,
    OBJ_SQUARE,
    OBJ_PLANE,
    OBJ_CYLINDER,
    OBJ_CONE,
    OBJ_MESH,
    OBJ_TORUS,   /* the course's torus: TORUS_MAJOR, TORUS_MINOR about +y */
    OBJ_QUADRIC, /* quadric[] = A..J, clipped to QUADRIC_BOX */
    OBJ_DISK     /* the visible surface of an area light: unit disk at z = 0 */
} object_kind;

typedef struct {
    object_kind kind;
    transform xf;       /* object -> world */
    uint32_t material;  /* index into scene->materials */
    bool capped;        /* cylinder, cone */
    double r_bottom, r_top, height; /* cone */
    uint32_t mesh;      /* OBJ_MESH: index into scene->meshes */
    int line;           /* scene file line of the object's keyword; 0 unknown (inspector) */
    double quadric[10]; /* OBJ_QUADRIC: A..J of geometry/shape.h */
    bool light_surface; /* an area light's disk: seen by rays, casts no shadow */
    bool xf_identity;   /* xf is exactly the identity, both ways (set by scene_prepare) */
} object;

struct prism_scene {
    camera_desc camera;
    rgb ambient;          /* sum of ambient lights */
    rgb background;       /* colour of escaping rays without an environment */
    light *lights;        size_t n_lights, cap_lights;
    material *materials;  size_t n_materials, cap_materials;
    texture *textures;    size_t n_textures, cap_textures;
    object *objects;      size_t n_objects, cap_objects;
    mesh **meshes;        size_t n_meshes, cap_meshes;
    int cubemap[6];       /* texture ids of +x -x +y -y +z -z, or -1 */
    bool has_cubemap;
    struct scene_accel_s *accel; /* top-level acceleration, built by scene_prepare */
    uint32_t *accel_ids;  /* BVH leaf index -> object id */
    /* Rain (scene/rain.h): media, their phase-function tables, and how many lights the
     * media's per-light tables were built for. */
    struct rain_medium *media; size_t n_media, cap_media;
    struct droplet_phase **phase_cache; size_t n_phase_cache;
    size_t n_lights_prepared;
    prism_scene_timings timings; /* filled by the loaders and scene_prepare */
    struct mesh_build_ahead *build_ahead; /* meshes' trees being built during the parse (mesh_build_ahead.h) */
    memory_budget budget; /* decoded textures and meshes, against prism_memory_limit() */
};

typedef struct prism_scene scene;

/* Monotonic wall seconds, for the loaders' timings. */
static inline double scene_clock(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* "sphere", "box", ...: the format's keyword for a kind. */
const char *object_kind_name(object_kind k);

scene *scene_create(void);
void scene_free(scene *s);
/* Append helpers; each returns the new index or -1 when out of memory. */
int scene_add_material(scene *s, const material *m);
int scene_add_light(scene *s, const light *l); /* an area light also adds its disk object */
int scene_add_object(scene *s, const object *o);
int scene_add_mesh(scene *s, mesh *m);        /* takes ownership */
/* The bytes of a mesh's arrays, and taking them from s's budget for the file
 * path (PRISM_ERR_LIMIT with err filled when they do not fit). */
size_t mesh_memory_bytes(const mesh *m);
prism_status scene_take_mesh_memory(scene *s, const mesh *m, const char *path, prism_error *err);
int scene_add_texture(scene *s, texture *t);  /* takes ownership of t->texels */

/* Builds acceleration structures after the last add; calling it again after
 * changing objects' transforms rebuilds the top level. */
prism_status scene_prepare(scene *s, prism_error *err);

#endif
