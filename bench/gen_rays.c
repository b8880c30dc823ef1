/* gen_rays.c - benchmark ray sets for `prism trace-rays` (formats in
 * shared/formats/rays.md): primary rays from a camera framing the mesh,
 * diffuse (cosine-weighted) and shadow (to a point light) rays from the
 * primary hits; also compares two .hits/.occ files. Bench code: it links the
 * prism libraries and reads the mesh arrays through internal headers. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "prism.h"
#include "accel/mesh_bvh.h"
#include "scene/mesh.h"

typedef struct {
    float ox, oy, oz, tnear, dx, dy, dz, tfar;
} ray_rec;

static uint64_t rng = 0x853c49e6748fea9bull;
static double rnd(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (double)(rng >> 11) * (1.0 / 9007199254740992.0);
}

static int write_file(const char *path, const void *p, size_t n)
{
    FILE *f = fopen(path, "wb");
    if (!f || fwrite(p, 1, n, f) != n) {
        fprintf(stderr, "gen_rays: cannot write %s\n", path);
        if (f)
            fclose(f);
        return 1;
    }
    return fclose(f) != 0;
}

static void *read_file(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    rewind(f);
    void *p = malloc(len > 0 ? (size_t)len : 1);
    if (p && fread(p, 1, (size_t)len, f) != (size_t)len) {
        free(p);
        p = NULL;
    }
    fclose(f);
    *n = (size_t)len;
    return p;
}

/* compare A B: agreement per rays.md (hit/miss and t within 1e-4 relative). */
static int compare(const char *a, const char *b)
{
    size_t na, nb;
    unsigned char *pa = read_file(a, &na), *pb = read_file(b, &nb);
    if (!pa || !pb || na != nb) {
        fprintf(stderr, "compare: cannot read or sizes differ\n");
        return 1;
    }
    size_t bad = 0, n;
    if (strstr(a, ".occ")) {
        n = na;
        for (size_t i = 0; i < n; i++)
            bad += pa[i] != pb[i];
    } else {
        n = na / 8;
        for (size_t i = 0; i < n; i++) {
            float ta, tb;
            memcpy(&ta, pa + 8 * i, 4);
            memcpy(&tb, pb + 8 * i, 4);
            int ha = isfinite(ta), hb = isfinite(tb);
            if (ha != hb || (ha && fabsf(ta - tb) > 1e-4f * fmaxf(1.0f, fabsf(tb))))
                bad++;
        }
    }
    printf("mismatches=%zu of %zu\n", bad, n);
    free(pa);
    free(pb);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc == 4 && !strcmp(argv[1], "compare"))
        return compare(argv[2], argv[3]);
    if (argc < 3) {
        fprintf(stderr, "usage: gen_rays MESH OUTPREFIX [RES] [--inside]\n       gen_rays compare A B\n");
        return 2;
    }
    int res = argc > 3 ? atoi(argv[3]) : 512;
    int inside = argc > 4 && !strcmp(argv[4], "--inside");
    prism_error err;
    memset(&err, 0, sizeof err);
    prism_mesh *m;
    if (prism_mesh_load(argv[1], &m, &err)) {
        char msg[1200];
        prism_error_format(&err, msg, sizeof msg);
        fprintf(stderr, "gen_rays: %s\n", msg);
        return 1;
    }
    mesh_bvh_options o = {.spatial_splits = 0};
    prism_status st;
    mesh_bvh *bvh = mesh_bvh_build(m->positions, m->n_vertices, m->indices, m->n_triangles, &o, &st);
    if (!bvh)
        return 1;
    float lo[3], hi[3];
    mesh_bvh_bounds(bvh, lo, hi);
    double c[3], ext[3], diag = 0;
    for (int a = 0; a < 3; a++) {
        c[a] = 0.5 * (lo[a] + hi[a]);
        ext[a] = hi[a] - lo[a];
        diag += ext[a] * ext[a];
    }
    diag = sqrt(diag);
    /* Camera: outside, looking at the centre from the front-right-above, the
     * bounding sphere filling a 40 degree view; --inside: at the centre,
     * looking along the longest horizontal axis (Sponza's atrium). */
    double eye[3], look[3], up[3] = {0, 1, 0}, fov = 40 * M_PI / 180;
    if (inside) {
        int ax = ext[0] >= ext[2] ? 0 : 2;
        for (int a = 0; a < 3; a++) {
            eye[a] = c[a];
            look[a] = 0;
        }
        eye[1] = lo[1] + 0.3 * ext[1];
        eye[ax] = c[ax] - 0.35 * ext[ax];
        look[ax] = 1;
        look[1] = 0.1;
        fov = 70 * M_PI / 180;
    } else {
        double dir[3] = {0.5, 0.35, 0.8}, len = sqrt(0.25 + 0.35 * 0.35 + 0.64);
        double dist = 0.5 * diag / sin(fov / 2);
        for (int a = 0; a < 3; a++) {
            eye[a] = c[a] + dir[a] / len * dist;
            look[a] = -dir[a] / len;
        }
    }
    double ll = sqrt(look[0] * look[0] + look[1] * look[1] + look[2] * look[2]);
    for (int a = 0; a < 3; a++)
        look[a] /= ll;
    double right[3] = {look[1] * up[2] - look[2] * up[1], look[2] * up[0] - look[0] * up[2],
                       look[0] * up[1] - look[1] * up[0]};
    double rl = sqrt(right[0] * right[0] + right[1] * right[1] + right[2] * right[2]);
    for (int a = 0; a < 3; a++)
        right[a] /= rl;
    double upv[3] = {right[1] * look[2] - right[2] * look[1], right[2] * look[0] - right[0] * look[2],
                     right[0] * look[1] - right[1] * look[0]};
    double h = tan(fov / 2);
    size_t n = (size_t)res * res;
    ray_rec *prim = malloc(n * sizeof *prim), *diff = malloc(n * sizeof *diff), *shad = malloc(n * sizeof *shad);
    size_t nd = 0, ns = 0;
    double light[3] = {c[0] + 0.3 * ext[0], hi[1] + 0.5 * ext[1], c[2] + 0.2 * ext[2]};
    if (inside)
        light[1] = lo[1] + 0.8 * ext[1];
    for (int y = 0; y < res; y++)
        for (int x = 0; x < res; x++) {
            double sx = (2 * (x + 0.5) / res - 1) * h, sy = (1 - 2 * (y + 0.5) / res) * h;
            ray_rec *r = &prim[(size_t)y * res + x];
            float d[3];
            for (int a = 0; a < 3; a++)
                d[a] = (float)(look[a] + sx * right[a] + sy * upv[a]);
            *r = (ray_rec){(float)eye[0], (float)eye[1], (float)eye[2], 0, d[0], d[1], d[2], INFINITY};
            mesh_hit hit;
            float org[3] = {r->ox, r->oy, r->oz};
            if (!mesh_bvh_intersect(bvh, org, d, 0, INFINITY, &hit))
                continue;
            const uint32_t *ix = m->indices + 3 * (size_t)hit.prim;
            const float *A = m->positions + 3 * ix[0], *B = m->positions + 3 * ix[1], *C = m->positions + 3 * ix[2];
            double e1[3], e2[3], p[3], nrm[3];
            for (int a = 0; a < 3; a++) {
                e1[a] = B[a] - A[a];
                e2[a] = C[a] - A[a];
                p[a] = org[a] + (double)hit.t * d[a];
            }
            nrm[0] = e1[1] * e2[2] - e1[2] * e2[1];
            nrm[1] = e1[2] * e2[0] - e1[0] * e2[2];
            nrm[2] = e1[0] * e2[1] - e1[1] * e2[0];
            double nl = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
            if (!(nl > 0))
                continue;
            double facing = nrm[0] * d[0] + nrm[1] * d[1] + nrm[2] * d[2];
            for (int a = 0; a < 3; a++)
                nrm[a] = (facing > 0 ? -nrm[a] : nrm[a]) / nl;
            /* Leave the surface by a small multiple of the scene size; both tracers see the same rays. */
            double q[3];
            for (int a = 0; a < 3; a++)
                q[a] = p[a] + nrm[a] * 1e-5 * diag;
            /* Cosine-weighted direction about nrm (Malley's method). */
            double u1 = rnd(), u2 = rnd(), rr = sqrt(u1), phi = 2 * M_PI * u2;
            double lx = rr * cos(phi), ly = rr * sin(phi), lz = sqrt(fmax(0, 1 - u1));
            double t1[3] = {fabs(nrm[0]) > 0.9 ? 0 : 1, fabs(nrm[0]) > 0.9 ? 1 : 0, 0};
            double b1[3] = {nrm[1] * t1[2] - nrm[2] * t1[1], nrm[2] * t1[0] - nrm[0] * t1[2],
                            nrm[0] * t1[1] - nrm[1] * t1[0]};
            double bl = sqrt(b1[0] * b1[0] + b1[1] * b1[1] + b1[2] * b1[2]);
            for (int a = 0; a < 3; a++)
                b1[a] /= bl;
            double b2[3] = {nrm[1] * b1[2] - nrm[2] * b1[1], nrm[2] * b1[0] - nrm[0] * b1[2],
                            nrm[0] * b1[1] - nrm[1] * b1[0]};
            ray_rec *dr = &diff[nd++];
            *dr = (ray_rec){(float)q[0], (float)q[1], (float)q[2], 0,
                            (float)(lx * b1[0] + ly * b2[0] + lz * nrm[0]),
                            (float)(lx * b1[1] + ly * b2[1] + lz * nrm[1]),
                            (float)(lx * b1[2] + ly * b2[2] + lz * nrm[2]), INFINITY};
            ray_rec *sr = &shad[ns++];
            *sr = (ray_rec){(float)q[0], (float)q[1], (float)q[2], 0, (float)(light[0] - q[0]),
                            (float)(light[1] - q[1]), (float)(light[2] - q[2]), 0.9999f};
        }
    char path[1024];
    int rc = 0;
    snprintf(path, sizeof path, "%s.primary.rays", argv[2]);
    rc |= write_file(path, prim, n * sizeof *prim);
    snprintf(path, sizeof path, "%s.diffuse.rays", argv[2]);
    rc |= write_file(path, diff, nd * sizeof *diff);
    snprintf(path, sizeof path, "%s.shadow.rays", argv[2]);
    rc |= write_file(path, shad, ns * sizeof *shad);
    printf("%s: %zu primary, %zu diffuse, %zu shadow rays\n", argv[2], n, nd, ns);
    free(prim);
    free(diff);
    free(shad);
    mesh_bvh_free(bvh);
    prism_mesh_free(m);
    return rc;
}
