/* disk.c - the unit disk, radius 1 about the origin in the plane z = 0: the
 * visible surface of an area light. The plane's test (plane.c, hit point
 * snapped onto z = 0) cut to the disk. */
#include <stdbool.h>

#include "shape.h"

aabb disk_bounds(void)
{
    aabb b = {v3(-1, -1, 0), v3(1, 1, 0)};
    return b;
}

/* The normal is +z from both sides; uv = ((x+1)/2, (y+1)/2). */
bool disk_intersect(const ray *r, double t_max, shape_hit *hit)
{
    shape_hit h;
    if (!plane_intersect(r, t_max, &h) || !(h.p.x * h.p.x + h.p.y * h.p.y <= 1))
        return false;
    h.u = 0.5 * (h.p.x + 1);
    h.v = 0.5 * (h.p.y + 1);
    *hit = h;
    return true;
}
