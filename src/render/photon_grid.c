/* photon_grid.c - the photons' hash grid; see photon_grid.h. */
#include "photon_grid.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Cube coordinates are kept in 21 bits each (offset so that they are
 * positive): 2^20 cubes either side of the origin. */
#define GRID_BIAS (1 << 20)
#define GRID_MAX ((1 << 21) - 1)

void photon_grid_free(photon_grid *g)
{
    free(g->v);
    for (int a = 0; a < 3; a++)
        free(g->xyz[a]);
    free(g->table);
    memset(g, 0, sizeof *g);
}

static int64_t cube_of(double x, double inv_edge)
{
    double c = floor(x * inv_edge) + GRID_BIAS;
    return c < 1 ? 1 : (c > GRID_MAX ? GRID_MAX : (int64_t)c);
}

/* Never 0 (each coordinate is at least 1), so 0 marks an empty slot. */
static uint64_t pack(int64_t i, int64_t j, int64_t k) { return (uint64_t)i | (uint64_t)j << 21 | (uint64_t)k << 42; }

static size_t slot_of(uint64_t key, size_t mask)
{
    key ^= key >> 31;
    key *= 0x9e3779b97f4a7c15ull;
    key ^= key >> 29;
    return (size_t)key & mask;
}

typedef struct {
    uint64_t key;
    uint32_t index;
} keyed;

static int by_key(const void *a, const void *b)
{
    const keyed *x = a, *y = b;
    if (x->key != y->key)
        return x->key < y->key ? -1 : 1;
    return x->index < y->index ? -1 : (x->index > y->index); /* stable */
}

bool photon_grid_build(photon_grid *g, const photon *ph, size_t n, double edge)
{
    photon_grid_free(g);
    if (!(edge > 0) || n >= UINT32_MAX)
        return false;
    g->edge = edge, g->inv_edge = 1 / edge;
    keyed *k = malloc((n ? n : 1) * sizeof *k);
    g->v = malloc((n ? n : 1) * sizeof *g->v);
    for (int a = 0; a < 3; a++)
        g->xyz[a] = malloc((n ? n : 1) * sizeof *g->xyz[a]);
    size_t size = 16;
    while (size < 2 * n)
        size *= 2;
    g->table = calloc(size, sizeof *g->table);
    if (!k || !g->v || !g->xyz[0] || !g->xyz[1] || !g->xyz[2] || !g->table) {
        free(k);
        photon_grid_free(g);
        return false;
    }
    g->mask = size - 1, g->n = n;
    for (size_t i = 0; i < n; i++)
        k[i] = (keyed){pack(cube_of(ph[i].p[0], g->inv_edge), cube_of(ph[i].p[1], g->inv_edge),
                            cube_of(ph[i].p[2], g->inv_edge)),
                       (uint32_t)i};
    qsort(k, n, sizeof *k, by_key);
    for (size_t i = 0; i < n; i++) {
        gather_photon q = gather_photon_of(&ph[k[i].index]);
        g->v[i] = q;
        for (int a = 0; a < 3; a++)
            g->xyz[a][i] = q.p[a];
        if (i == 0 || k[i].key != k[i - 1].key) {
            size_t s = slot_of(k[i].key, g->mask);
            while (g->table[s].key)
                s = (s + 1) & g->mask;
            g->table[s] = (grid_cell){k[i].key, (uint32_t)i, 0};
        }
    }
    /* The runs' lengths, from the next run's start. */
    for (size_t i = 0; i < n;) {
        size_t s = slot_of(k[i].key, g->mask);
        while (g->table[s].key != k[i].key)
            s = (s + 1) & g->mask;
        size_t j = i + 1;
        while (j < n && k[j].key == k[i].key)
            j++;
        g->table[s].count = (uint32_t)(j - i);
        i = j;
    }
    free(k);
    return true;
}

static const grid_cell *find(const photon_grid *g, uint64_t key)
{
    for (size_t s = slot_of(key, g->mask);; s = (s + 1) & g->mask) {
        const grid_cell *c = &g->table[s];
        if (c->key == key)
            return c;
        if (c->key == 0)
            return NULL;
    }
}

size_t photon_grid_gather(const photon_grid *g, vec3 p, double r, size_t limit, photon_visit_fn visit, void *user)
{
    if (g->n == 0)
        return 0;
    const double q[3] = {p.x, p.y, p.z}, r2 = r * r;
    if (limit == 0)
        limit = SIZE_MAX;
    int64_t lo[3], hi[3];
    for (int a = 0; a < 3; a++)
        lo[a] = cube_of(q[a] - r, g->inv_edge), hi[a] = cube_of(q[a] + r, g->inv_edge);
    size_t found = 0;
    for (int64_t kz = lo[2]; kz <= hi[2]; kz++)
        for (int64_t ky = lo[1]; ky <= hi[1]; ky++)
            for (int64_t kx = lo[0]; kx <= hi[0]; kx++) {
                const grid_cell *c = find(g, pack(kx, ky, kz));
                if (!c)
                    continue;
                const uint32_t s = c->start, n = c->count;
                const float *x = g->xyz[0] + s, *y = g->xyz[1] + s, *z = g->xyz[2] + s;
                for (uint32_t i = 0; i < n; i++) {
                    double dx = x[i] - q[0], dy = y[i] - q[1], dz = z[i] - q[2];
                    if (dx * dx + dy * dy + dz * dz <= r2) {
                        visit(user, &g->v[s + i]);
                        if (++found == limit)
                            return found;
                    }
                }
            }
    return found;
}
