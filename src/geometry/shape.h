/* shape.h - ray intersection with the unit shapes of object space.
 * Each routine takes an object-space ray, accepts only hits with 0 < t < t_max,
 * and reports the hit point with its floating-point error box so that
 * secondary rays can leave without a scene epsilon. Placement (transforms),
 * materials and acceleration live above this layer. */
#ifndef PRISM_SHAPE_H
#define PRISM_SHAPE_H

#include <stdbool.h>

#include "../math/ray.h"
#include "../math/vec3.h"

typedef struct {
    double t;    /* ray parameter, units of |dir| */
    vec3 p;      /* object-space hit point */
    vec3 p_err;  /* absolute error bound on each component of p */
    vec3 n;      /* geometric normal, unit length; outward for closed shapes,
                    +z for square and plane */
    double u, v; /* surface parameters in [0,1] */
    int part;    /* which piece was hit: box face 0..5 (-x,+x,-y,+y,-z,+z), cap 1/2 vs side 0 */
} shape_hit;

/* An axis-aligned box. */
typedef struct {
    vec3 lo, hi;
} aabb;

static inline aabb aabb_empty(void)
{
    aabb b = {v3(INFINITY, INFINITY, INFINITY), v3(-INFINITY, -INFINITY, -INFINITY)};
    return b;
}
static inline aabb aabb_union(aabb a, aabb b) { aabb r = {v3_min(a.lo, b.lo), v3_max(a.hi, b.hi)}; return r; }
static inline aabb aabb_add_point(aabb a, vec3 p) { aabb r = {v3_min(a.lo, p), v3_max(a.hi, p)}; return r; }

/* The lecture's slab test (Ray Tracing II, "Ray-Box Intersection"): clips
 * (t_min, t_max) to the box. Deliberate answers: a ray parallel to a slab
 * (dir component 0) is inside iff its origin lies within the slab (inclusive);
 * an origin on a slab plane (0*inf) counts as inside; boxes entirely behind the
 * origin miss; NaN in the ray misses. The exit is widened by 1+2*gamma(3)
 * (pbrt-v4 Bounds3::IntersectP) so that rounding never loses a true hit.
 * On a hit, t0 and t1 receive the clipped interval. */
bool aabb_intersect(const aabb *box, const ray *r, double t_min, double t_max, double *t0, double *t1);

/* Unit shapes. All return false and leave *hit untouched on a miss. */
bool sphere_intersect(const ray *r, double t_max, shape_hit *hit);  /* radius 1 at the origin */
/* The same hit without its uv (0, 0): two libm calls fewer for the rays
 * that never look at them (shadows, candidates); sphere_uv adds them. */
bool sphere_intersect_geometry(const ray *r, double t_max, shape_hit *hit);
void sphere_uv(vec3 p, double *u, double *v);
/* From p on the unit sphere along d (not unit): the parameter at which the
 * line meets the sphere again, -2 p.d / d.d (<= 0 when d leaves at p). */
static inline double sphere_chord(vec3 p, vec3 d)
{
    return -2 * v3_dot(p, d) / v3_dot(d, d);
}
bool box_intersect(const ray *r, double t_max, shape_hit *hit);     /* the cube [-0.5,0.5]^3 */
/* box_intersect's t, n and part alone (the same bits; p, p_err, uv not
 * written): the any-hit test of shadow rays. */
bool box_intersect_side(const ray *r, double t_max, shape_hit *hit);
/* box_intersect's hit on face at t from its point p and error bound p_err
 * (as box_intersect makes them): the normal, uv and part added. For the
 * packet lanes (geometry/box_lanes.h), which compute t, face, p, p_err. */
void box_face_hit(int face, double t, vec3 p, vec3 p_err, shape_hit *hit);
bool square_intersect(const ray *r, double t_max, shape_hit *hit);  /* [-0.5,0.5]^2 at z=0, uv = (x+0.5, y+0.5) */
bool plane_intersect(const ray *r, double t_max, shape_hit *hit);   /* z=0, infinite, uv = (x, y) */
/* radius 1 about +z, z in [0,1]; capped adds the discs at z=0 and z=1 */
bool cylinder_intersect(const ray *r, bool capped, double t_max, shape_hit *hit);
/* cylinder_intersect's hit on part (0 side, 1 bottom, 2 top) at t from its
 * point and error bound (as cylinder_intersect makes them): normal, uv and
 * part added. For the packet lanes (geometry/cylinder_lanes.h). */
void cylinder_part_hit(int part, double t, vec3 p, vec3 p_err, shape_hit *hit);
/* along +z from radius r_bottom at z=0 to r_top at z=height; capped adds the end discs */
bool cone_intersect(const ray *r, double r_bottom, double r_top, double height, bool capped, double t_max,
                    shape_hit *hit);
/* The unit disk, radius 1 at z = 0, normal +z (an area light's surface). */
bool disk_intersect(const ray *r, double t_max, shape_hit *hit);
aabb disk_bounds(void);

/* The torus about +z: a tube of radius `minor` around the circle of radius
 * `major` at z = 0 (minor < major). uv: (angle around the axis, angle around
 * the tube from the outer equator) / 2 pi. */
bool torus_intersect(const ray *r, double major, double minor, double t_max, shape_hit *hit);
/* (|p|^2 + R^2 - r^2)^2 - 4 R^2 (x^2 + y^2): negative inside the tube. */
double torus_implicit(vec3 p, double major, double minor);
aabb torus_bounds(double major, double minor);
/* The course's `torus` (docs/scene-format.md): the same about +y, with
 * these radii; u runs around +y from +z toward +x. */
#define TORUS_MAJOR 0.5
#define TORUS_MINOR 0.25
bool unit_torus_intersect(const ray *r, double t_max, shape_hit *hit);
aabb unit_torus_bounds(void);

/* The quadric A x^2 + B y^2 + C z^2 + D xy + E xz + F yz + G x + H y + I z + J
 * = 0 with q[0..9] = A..J, clipped to QUADRIC_BOX: the part of the surface
 * inside the cube [-QUADRIC_BOX, QUADRIC_BOX]^3, an open surface where it
 * meets the cube. n is the gradient's direction (toward positive values);
 * uv: the box coordinates (x, y) mapped to [0,1]. */
#define QUADRIC_BOX 1.0
bool quadric_intersect(const ray *r, const double q[10], double t_max, shape_hit *hit);
double quadric_implicit(const double q[10], vec3 p);
aabb quadric_bounds(const double q[10]);
/* An ellipsoid inside the cube: a closed surface (others are cut open by it). */
bool quadric_is_closed(const double q[10]);

/* Object-space bounds of the unit shapes. */
aabb sphere_bounds(void);
aabb box_bounds(void);
aabb square_bounds(void);
aabb cylinder_bounds(void);
aabb cone_bounds(double r_bottom, double r_top, double height);

#endif
