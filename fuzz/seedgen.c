/* seedgen.c - writes small seed meshes for fuzz_ply and fuzz_obj from one of
 * the benchmark PLY files of shared/data/meshes (their layout is fixed, see
 * its README.md: binary_little_endian, float x y z, list uchar int). Takes
 * the first F faces, renumbers the vertices they use, and writes the subset
 * as ascii, binary little- and big-endian PLY (with normals and uv in one of
 * them) and as OBJ (plain, with v/vt/vn corners, with negative indices).
 * Usage: seedgen MESH.ply OUTDIR_PLY OUTDIR_OBJ [F]. Standalone C: the seeds
 * must not depend on the loaders they are for. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void put_be32(FILE *f, const void *p)
{
    const unsigned char *b = p;
    unsigned char r[4] = {b[3], b[2], b[1], b[0]};
    fwrite(r, 1, 4, f);
}

static FILE *open_out(const char *dir, const char *name)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "wb");
    if (!f) {
        perror(path);
        exit(1);
    }
    return f;
}

int main(int argc, char **argv)
{
    if (argc < 4) {
        fprintf(stderr, "usage: seedgen MESH.ply OUTDIR_PLY OUTDIR_OBJ [FACES]\n");
        return 2;
    }
    size_t want = argc > 4 ? (size_t)atol(argv[4]) : 24;
    FILE *in = fopen(argv[1], "rb");
    if (!in) {
        perror(argv[1]);
        return 1;
    }
    char line[512];
    size_t nv = 0, nf = 0;
    while (fgets(line, sizeof line, in)) {
        sscanf(line, "element vertex %zu", &nv);
        sscanf(line, "element face %zu", &nf);
        if (strncmp(line, "end_header", 10) == 0)
            break;
    }
    if (!nv || !nf) {
        fprintf(stderr, "seedgen: %s: no vertex or face counts\n", argv[1]);
        return 1;
    }
    float *pos = malloc(nv * 12);
    if (!pos || fread(pos, 12, nv, in) != nv) {
        fprintf(stderr, "seedgen: %s: short vertex data\n", argv[1]);
        return 1;
    }
    if (want > nf)
        want = nf;
    int32_t *tri = malloc(want * 12);
    int32_t *remap = malloc(nv * sizeof *remap);
    size_t *used = malloc(nv * sizeof *used);
    if (!tri || !remap || !used)
        return 1;
    memset(remap, 0xff, nv * sizeof *remap);
    size_t n_used = 0;
    for (size_t i = 0; i < want; i++) {
        unsigned char c;
        int32_t ix[3];
        if (fread(&c, 1, 1, in) != 1 || c != 3 || fread(ix, 4, 3, in) != 3) {
            fprintf(stderr, "seedgen: %s: unexpected face layout\n", argv[1]);
            return 1;
        }
        for (int k = 0; k < 3; k++) {
            if (ix[k] < 0 || (size_t)ix[k] >= nv)
                return 1;
            if (remap[ix[k]] < 0) {
                remap[ix[k]] = (int32_t)n_used;
                used[n_used++] = (size_t)ix[k];
            }
            tri[3 * i + k] = remap[ix[k]];
        }
    }
    fclose(in);

    static const char *const fmts[3] = {"ascii", "binary_little_endian", "binary_big_endian"};
    for (int fm = 0; fm < 3; fm++) {
        for (int attrs = 0; attrs < 2; attrs++) {
            char name[64];
            snprintf(name, sizeof name, "subset_%s%s.ply", fmts[fm], attrs ? "_nuv" : "");
            FILE *f = open_out(argv[2], name);
            fprintf(f, "ply\nformat %s 1.0\ncomment seed from %s\nelement vertex %zu\n", fmts[fm],
                    strrchr(argv[1], '/') ? strrchr(argv[1], '/') + 1 : argv[1], n_used);
            fprintf(f, "property float x\nproperty float y\nproperty float z\n");
            if (attrs)
                fprintf(f, "property float nx\nproperty float ny\nproperty float nz\nproperty float u\nproperty float v\n");
            fprintf(f, "element face %zu\nproperty list uchar int vertex_indices\nend_header\n", want);
            for (size_t i = 0; i < n_used; i++) {
                float v[8];
                memcpy(v, pos + 3 * used[i], 12);
                v[3] = 0, v[4] = 0, v[5] = 1, v[6] = (float)i / (float)n_used, v[7] = 0.5f;
                int nvals = attrs ? 8 : 3;
                for (int k = 0; k < nvals; k++) {
                    if (fm == 0)
                        fprintf(f, "%.9g%c", (double)v[k], k + 1 < nvals ? ' ' : '\n');
                    else if (fm == 1)
                        fwrite(&v[k], 4, 1, f);
                    else
                        put_be32(f, &v[k]);
                }
            }
            for (size_t i = 0; i < want; i++) {
                unsigned char c = 3;
                if (fm == 0) {
                    fprintf(f, "3 %d %d %d\n", tri[3 * i], tri[3 * i + 1], tri[3 * i + 2]);
                } else {
                    fwrite(&c, 1, 1, f);
                    for (int k = 0; k < 3; k++) {
                        if (fm == 1)
                            fwrite(&tri[3 * i + k], 4, 1, f);
                        else
                            put_be32(f, &tri[3 * i + k]);
                    }
                }
            }
            fclose(f);
        }
    }
    for (int style = 0; style < 3; style++) {
        static const char *const names[3] = {"subset_plain.obj", "subset_vtn.obj", "subset_negative.obj"};
        FILE *f = open_out(argv[3], names[style]);
        fprintf(f, "# seed from %s\no subset\n", argv[1]);
        for (size_t i = 0; i < n_used; i++) {
            const float *v = pos + 3 * used[i];
            fprintf(f, "v %.9g %.9g %.9g\n", (double)v[0], (double)v[1], (double)v[2]);
            if (style == 1)
                fprintf(f, "vt %.4f 0.5\nvn 0 0 1\n", (double)i / (double)n_used);
        }
        for (size_t i = 0; i < want; i++) {
            int32_t a = tri[3 * i] + 1, b = tri[3 * i + 1] + 1, c = tri[3 * i + 2] + 1;
            if (style == 0)
                fprintf(f, "f %d %d %d\n", a, b, c);
            else if (style == 1)
                fprintf(f, "f %d/%d/%d %d/%d/%d %d/%d/%d\n", a, a, a, b, b, b, c, c, c);
            else
                fprintf(f, "f %d %d %d\n", a - 1 - (int)n_used, b - 1 - (int)n_used, c - 1 - (int)n_used);
        }
        fclose(f);
    }
    free(pos);
    free(tri);
    free(remap);
    free(used);
    return 0;
}
