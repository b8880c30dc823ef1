/* accel_fixtures.h - what the accel tests share: a small random generator,
 * triangle soups, and the benchmark meshes' reader (the tests link accel
 * only, so they read shared/data/meshes themselves). Static: each test
 * program includes it once. */
#ifndef PRISM_TESTS_ACCEL_FIXTURES_H
#define PRISM_TESTS_ACCEL_FIXTURES_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>


typedef struct {
    uint64_t s;
} rng;
static double rnd(rng *r)
{
    r->s ^= r->s << 13;
    r->s ^= r->s >> 7;
    r->s ^= r->s << 17;
    return (double)(r->s >> 11) * (1.0 / 9007199254740992.0);
}

typedef struct {
    float *pos;
    uint32_t *idx;
    size_t nv, nt;
} soup;

static void soup_free(soup *s)
{
    free(s->pos);
    free(s->idx);
}

/* n random triangles in the unit cube, sizes between 0.01 and 0.2. */
static soup random_soup(size_t n, uint64_t seed)
{
    rng r = {seed};
    soup s = {malloc(9 * n * sizeof(float)), malloc(3 * n * sizeof(uint32_t)), 3 * n, n};
    for (size_t t = 0; t < n; t++) {
        double c[3] = {rnd(&r), rnd(&r), rnd(&r)}, size = 0.01 + 0.19 * rnd(&r);
        for (int v = 0; v < 3; v++) {
            for (int a = 0; a < 3; a++)
                s.pos[9 * t + 3 * v + a] = (float)(c[a] + size * (rnd(&r) - 0.5));
            s.idx[3 * t + v] = (uint32_t)(3 * t + v);
        }
    }
    return s;
}

/* The benchmark meshes' fixed layout (shared/data/meshes/README.md):
 * binary little-endian, float x y z, then uchar 3 + int indices. This
 * module's tests link accel only, so they read it themselves. */
static int read_bench_ply(const char *path, soup *s)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return 0;
    char line[256];
    size_t nv = 0, nt = 0;
    while (fgets(line, sizeof line, f)) {
        sscanf(line, "element vertex %zu", &nv);
        sscanf(line, "element face %zu", &nt);
        if (!strncmp(line, "end_header", 10))
            break;
    }
    s->pos = malloc(nv * 12);
    s->idx = malloc(nt * 12);
    s->nv = nv;
    s->nt = nt;
    int ok = fread(s->pos, 12, nv, f) == nv;
    for (size_t t = 0; ok && t < nt; t++) {
        unsigned char c;
        ok = fread(&c, 1, 1, f) == 1 && c == 3 && fread(s->idx + 3 * t, 4, 3, f) == 3;
    }
    fclose(f);
    return ok;
}


#endif
