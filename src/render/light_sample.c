/* light_sample.c - shadow-ray targets on lights (see light_sample.h).
 * Sources: Cook, Porter, Carpenter, "Distributed Ray Tracing" (SIGGRAPH
 * 1984); Kollig and Keller, "Efficient Multidimensional Sampling" (2002)
 * for the (0,2)-sequence of van der Corput and Sobol's second dimension
 * with a random digital shift; Shirley and Chiu, "A Low Distortion Map
 * Between Disk and Square" (1997). */
#include "light_sample.h"

#include <math.h>

#include "sampler.h"

#define PRISM_PI 3.14159265358979323846

int light_sample_count(const light *li, const light_sampling *ls)
{
    if (li->kind != LIGHT_AREA || !(li->radius > 0))
        return 1;
    return ls && ls->per_light > 0 ? ls->per_light : LIGHT_SAMPLES_DEFAULT;
}

static uint32_t reverse_bits(uint32_t i)
{
    i = (i << 16) | (i >> 16);
    i = ((i & 0x00ff00ffu) << 8) | ((i & 0xff00ff00u) >> 8);
    i = ((i & 0x0f0f0f0fu) << 4) | ((i & 0xf0f0f0f0u) >> 4);
    i = ((i & 0x33333333u) << 2) | ((i & 0xccccccccu) >> 2);
    return ((i & 0x55555555u) << 1) | ((i & 0xaaaaaaaau) >> 1);
}

/* Sobol's second dimension: the generator matrix is Pascal's triangle mod 2. */
static uint32_t sobol_second(uint32_t i)
{
    uint32_t r = 0;
    for (uint32_t v = 1u << 31; i; i >>= 1, v ^= v >> 1)
        if (i & 1)
            r ^= v;
    return r;
}

void concentric_disk(double u, double v, double *x, double *y)
{
    double a = 2 * u - 1, b = 2 * v - 1;
    if (a == 0 && b == 0) {
        *x = *y = 0;
        return;
    }
    double r, phi;
    if (fabs(a) > fabs(b)) {
        r = a;
        phi = (PRISM_PI / 4) * (b / a);
    } else {
        r = b;
        phi = PRISM_PI / 2 - (PRISM_PI / 4) * (a / b);
    }
    *x = r * cos(phi);
    *y = r * sin(phi);
}

vec3 light_sample_point(const light *li, uint32_t light_index, const light_sampling *ls, int k)
{
    if (li->kind != LIGHT_AREA || !(li->radius > 0))
        return li->position;
    int n = light_sample_count(li, ls);
    uint32_t s = ls ? ls->sample : 0;
    uint32_t j = s * (uint32_t)n + (uint32_t)k;
    uint64_t h = hash_mix64((ls ? ls->pixel : 0) * 0x9e3779b97f4a7c15ull ^ hash_mix64(0x6c696768ull + light_index));
    uint32_t su = (uint32_t)h, sv = (uint32_t)(h >> 32);
    /* The low bit of the 32 carries no stratum information; the +0.5 keeps
     * the point off the square's edges. */
    double u = ((reverse_bits(j) ^ su) + 0.5) * (1.0 / 4294967296.0);
    double v = ((sobol_second(j) ^ sv) + 0.5) * (1.0 / 4294967296.0);
    return light_disk_point(li, u, v);
}

vec3 light_disk_point(const light *li, double u, double v)
{
    double x, y;
    concentric_disk(u, v, &x, &y);
    /* Two unit vectors spanning the disk's plane. */
    vec3 nrm = li->normal;
    vec3 helper = fabs(nrm.x) < 0.9 ? v3(1, 0, 0) : v3(0, 1, 0);
    vec3 e1 = v3_normalize(v3_cross(helper, nrm)), e2 = v3_cross(nrm, e1);
    return v3_add(li->position, v3_add(v3_scale(e1, li->radius * x), v3_scale(e2, li->radius * y)));
}

const light *light_sample(const light *li, uint32_t light_index, const light_sampling *ls, int k, light *scratch)
{
    if (li->kind != LIGHT_AREA)
        return li;
    *scratch = *li;
    scratch->kind = LIGHT_POINT;
    scratch->position = light_sample_point(li, light_index, ls, k);
    scratch->color = rgb_scale(li->color, 1.0 / light_sample_count(li, ls));
    return scratch;
}
