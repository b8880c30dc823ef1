/* test_ply.c - the PLY loader (scene/ply.c): ascii and binary (both byte
 * orders), polygon fans, normals and uvs, and malformed files that must give
 * PRISM_ERR_PARSE naming the file (and the line for ascii). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "prism.h"
#include "scene/mesh.h"
#include "scene/mesh_io.h"

static prism_error fresh_err(void)
{
    prism_error e;
    memset(&e, 0, sizeof e);
    return e;
}

static const char ascii_quad[] = "ply\n"
                                 "format ascii 1.0\n"
                                 "comment a unit square as one quad, and a triangle\n"
                                 "element vertex 5\n"
                                 "property float x\n"
                                 "property float y\n"
                                 "property float z\n"
                                 "element face 2\n"
                                 "property list uchar int vertex_indices\n"
                                 "end_header\n"
                                 "0 0 0\n"
                                 "1 0 0\n"
                                 "1 1 0\n"
                                 "0 1 0\n"
                                 "0.5 0.5 2.5e-1\n"
                                 "4 0 1 2 3\n"
                                 "3 4 1 0\n";

static void test_ascii_quad_is_fan_triangulated_in_order(void **state)
{
    (void)state;
    prism_error err = fresh_err();
    mesh *m = NULL;
    assert_int_equal(ply_parse("quad.ply", ascii_quad, sizeof ascii_quad - 1, &m, &err), PRISM_OK);
    assert_int_equal(m->n_vertices, 5);
    /* Quad 0 1 2 3 -> (0 1 2) (0 2 3); then the triangle (4 1 0): 3 triangles. */
    assert_int_equal(m->n_triangles, 3);
    const uint32_t want[9] = {0, 1, 2, 0, 2, 3, 4, 1, 0};
    for (int i = 0; i < 9; i++)
        assert_int_equal(m->indices[i], want[i]);
    assert_true(m->positions[3 * 4 + 2] == 0.25f);
    assert_null(m->normals);
    assert_null(m->uvs);
    mesh_free(m);
}

/* Appends v in the given byte order. */
static size_t put(unsigned char *p, const void *v, size_t n, int big)
{
    for (size_t i = 0; i < n; i++)
        p[i] = ((const unsigned char *)v)[big ? n - 1 - i : i];
    return n;
}

/* A binary file: 4 vertices with x y z nx ny nz u v (float), one quad with
 * uchar count and int indices. */
static size_t make_binary(unsigned char *buf, int big, int n_faces_claimed, int bad_index, float x0)
{
    char hdr[512];
    int len = snprintf(hdr, sizeof hdr,
                       "ply\nformat %s 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                       "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
                       "property float u\nproperty float v\nelement face %d\n"
                       "property list uchar int vertex_indices\nend_header\n",
                       big ? "binary_big_endian" : "binary_little_endian", n_faces_claimed);
    memcpy(buf, hdr, (size_t)len);
    size_t n = (size_t)len;
    const float p[4][3] = {{x0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
    for (int i = 0; i < 4; i++) {
        for (int a = 0; a < 3; a++)
            n += put(buf + n, &p[i][a], 4, big);
        float nrm[3] = {0, 0, 1}, uv[2] = {p[i][0], p[i][1]};
        for (int a = 0; a < 3; a++)
            n += put(buf + n, &nrm[a], 4, big);
        for (int a = 0; a < 2; a++)
            n += put(buf + n, &uv[a], 4, big);
    }
    unsigned char four = 4;
    n += put(buf + n, &four, 1, big);
    int32_t ix[4] = {0, 1, 2, bad_index ? 4 : 3};
    for (int i = 0; i < 4; i++)
        n += put(buf + n, &ix[i], 4, big);
    return n;
}

static void check_binary(int big)
{
    unsigned char buf[2048];
    size_t n = make_binary(buf, big, 1, 0, 0);
    prism_error err = fresh_err();
    mesh *m = NULL;
    assert_int_equal(ply_parse("bin.ply", (const char *)buf, n, &m, &err), PRISM_OK);
    assert_int_equal(m->n_vertices, 4);
    assert_int_equal(m->n_triangles, 2);
    const uint32_t want[6] = {0, 1, 2, 0, 2, 3};
    for (int i = 0; i < 6; i++)
        assert_int_equal(m->indices[i], want[i]);
    assert_true(m->positions[3 * 2] == 1.0f && m->positions[3 * 2 + 1] == 1.0f);
    assert_non_null(m->normals);
    assert_non_null(m->uvs);
    assert_true(m->normals[3 * 1 + 2] == 1.0f);
    assert_true(m->uvs[2 * 3] == 0.0f && m->uvs[2 * 3 + 1] == 1.0f);
    mesh_free(m);
}

static void test_binary_little_endian_reads_positions_normals_uvs(void **state)
{
    (void)state;
    check_binary(0);
}

static void test_binary_big_endian_reads_positions_normals_uvs(void **state)
{
    (void)state;
    check_binary(1);
}

static void expect_parse_error(const char *data, size_t n, const char *name, int want_line)
{
    prism_error err = fresh_err();
    mesh *m = NULL;
    assert_int_equal(ply_parse(name, data, n, &m, &err), PRISM_ERR_PARSE);
    assert_null(m);
    assert_string_equal(err.file, name);
    assert_true(err.msg[0] != 0);
    if (want_line)
        assert_int_equal(err.line, want_line);
    char buf[1200];
    prism_error_format(&err, buf, sizeof buf);
    assert_non_null(strstr(buf, name));
}

static void test_binary_index_out_of_range_is_parse_error(void **state)
{
    (void)state;
    unsigned char buf[2048];
    size_t n = make_binary(buf, 0, 1, 1, 0);
    expect_parse_error((const char *)buf, n, "oob.ply", 0);
}

static void test_binary_face_count_larger_than_file_is_parse_error(void **state)
{
    (void)state;
    unsigned char buf[2048];
    /* Claims 100000000 faces (at least 1.3 GB) in a file of under 1 kB. */
    size_t n = make_binary(buf, 0, 100000000, 0, 0);
    expect_parse_error((const char *)buf, n, "big.ply", 0);
}

static void test_binary_truncated_file_is_parse_error(void **state)
{
    (void)state;
    unsigned char buf[2048];
    size_t n = make_binary(buf, 0, 1, 0, 0);
    expect_parse_error((const char *)buf, n - 3, "cut.ply", 0);
}

static void test_binary_nan_coordinate_is_parse_error(void **state)
{
    (void)state;
    unsigned char buf[2048];
    size_t n = make_binary(buf, 0, 1, 0, NAN);
    expect_parse_error((const char *)buf, n, "nan.ply", 0);
}

static void test_ascii_nan_coordinate_reports_line(void **state)
{
    (void)state;
    char txt[sizeof ascii_quad + 8];
    strcpy(txt, ascii_quad);
    /* Header is 10 lines; vertex 2 ("1 1 0") is on line 13. */
    char *p = strstr(txt, "1 1 0\n");
    memcpy(p, "1 nan 0\n", 9);
    memcpy(p + 8, strstr(ascii_quad, "0 1 0\n"), strlen(strstr(ascii_quad, "0 1 0\n")) + 1);
    expect_parse_error(txt, strlen(txt), "nan.ply", 13);
}

static void test_ascii_index_out_of_range_reports_line(void **state)
{
    (void)state;
    char txt[sizeof ascii_quad];
    strcpy(txt, ascii_quad);
    /* Header lines 1-10, vertices 11-15, faces 16-17: "3 4 1 0" (line 17) becomes "3 9 1 0". */
    char *p = strstr(txt, "3 4 1 0");
    p[2] = '9';
    expect_parse_error(txt, strlen(txt), "oob.ply", 17);
}

static void test_ascii_truncated_file_is_parse_error(void **state)
{
    (void)state;
    size_t n = strlen(ascii_quad) - 6; /* cuts the last face short */
    expect_parse_error(ascii_quad, n, "cut.ply", 0);
}

static void test_missing_magic_and_end_header_are_parse_errors(void **state)
{
    (void)state;
    expect_parse_error("plx\nformat ascii 1.0\nend_header\n", 32, "magic.ply", 1);
    const char *h = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n";
    expect_parse_error(h, strlen(h), "nohdr.ply", 0);
}

static void test_load_from_file_names_the_path(void **state)
{
    (void)state;
    char path[] = "/tmp/prism_test_plyXXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    const char *bad = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                      "property float z\nend_header\n0 0\n";
    assert_int_equal(write(fd, bad, strlen(bad)), (ssize_t)strlen(bad));
    close(fd);
    char ply_path[64];
    snprintf(ply_path, sizeof ply_path, "%s.ply", path);
    assert_int_equal(rename(path, ply_path), 0);
    prism_error err = fresh_err();
    prism_mesh *m = NULL;
    assert_int_equal(prism_mesh_load(ply_path, &m, &err), PRISM_ERR_PARSE);
    assert_string_equal(err.file, ply_path);
    remove(ply_path);
    err = fresh_err();
    assert_int_equal(prism_mesh_load("/nonexistent/x.ply", &m, &err), PRISM_ERR_IO);
}

static void test_bunny_loads_with_documented_counts(void **state)
{
    (void)state;
    char path[1024];
    snprintf(path, sizeof path, "%s/data/meshes/bunny.ply", PRISM_SHARED_DIR);
    if (access(path, R_OK) != 0) {
        fprintf(stderr, "skipping: %s not found\n", path);
        skip();
    }
    prism_error err = fresh_err();
    prism_mesh *m = NULL;
    assert_int_equal(prism_mesh_load(path, &m, &err), PRISM_OK);
    /* Counts from shared/data/meshes/README.md. */
    assert_int_equal(prism_mesh_triangle_count(m), 69451);
    assert_int_equal(prism_mesh_vertex_count(m), 35947);
    prism_mesh_free(m);
}

/* A mesh of 500 vertices (x y z and an extra int property the reader
 * skips) and 700 faces of 3 to 6 corners, in either byte order. The
 * little-endian file takes the loader's fast paths, the big-endian one its
 * generic reader (a comment pads both headers to one length, so byte
 * offsets agree). corrupt: 0 none, 1 an index out of range in face 350,
 * 2 a NaN in vertex 250, 3 the file cut inside face 600. */
static size_t make_random(unsigned char *buf, int big, int corrupt)
{
    const int nv = 500, nf = 700;
    int len = sprintf((char *)buf,
                      "ply\nformat %s 1.0\ncomment %s\nelement vertex %d\nproperty float x\nproperty float y\n"
                      "property float z\nproperty int flags\nelement face %d\n"
                      "property list uchar int vertex_indices\nend_header\n",
                      big ? "binary_big_endian" : "binary_little_endian", big ? "pad" : "", nv, nf);
    size_t n = (size_t)len, cut = 0;
    uint32_t rng = 12345;
    for (int i = 0; i < nv; i++) {
        for (int a = 0; a < 3; a++) {
            rng = rng * 1664525u + 1013904223u;
            float v = (i == 250 && a == 1 && corrupt == 2) ? NAN : (float)(rng >> 8) / (1 << 24) - 0.5f;
            n += put(buf + n, &v, 4, big);
        }
        int32_t flags = i;
        n += put(buf + n, &flags, 4, big);
    }
    for (int f = 0; f < nf; f++) {
        if (f == 600)
            cut = n + 3;
        unsigned char k = (unsigned char)(3 + f % 4);
        n += put(buf + n, &k, 1, big);
        for (int j = 0; j < k; j++) {
            rng = rng * 1664525u + 1013904223u;
            int32_t ix = (int32_t)((rng >> 8) % (uint32_t)nv);
            if (corrupt == 1 && f == 350 && j == 2)
                ix = nv;
            n += put(buf + n, &ix, 4, big);
        }
    }
    return corrupt == 3 ? cut : n;
}

static void test_little_and_big_endian_read_alike(void **state)
{
    (void)state;
    static unsigned char le[64 * 1024], be[64 * 1024];
    size_t nle = make_random(le, 0, 0), nbe = make_random(be, 1, 0);
    assert_int_equal(nle, nbe);
    prism_error err = fresh_err();
    mesh *a = NULL, *b = NULL;
    assert_int_equal(ply_parse("r.ply", (const char *)le, nle, &a, &err), PRISM_OK);
    assert_int_equal(ply_parse("r.ply", (const char *)be, nbe, &b, &err), PRISM_OK);
    assert_int_equal(a->n_vertices, 500);
    /* Faces of 3..6 corners in turn: 1+2+3+4 triangles per 4 faces. */
    assert_int_equal(a->n_triangles, 175 * 10);
    assert_int_equal(b->n_triangles, a->n_triangles);
    assert_memory_equal(a->positions, b->positions, 3 * 500 * sizeof(float));
    assert_memory_equal(a->indices, b->indices, 3 * a->n_triangles * sizeof(uint32_t));
    mesh_free(a);
    mesh_free(b);
    /* Defects found mid-file give the same message at the same place. */
    for (int corrupt = 1; corrupt <= 3; corrupt++) {
        nle = make_random(le, 0, corrupt);
        nbe = make_random(be, 1, corrupt);
        prism_error e1 = fresh_err(), e2 = fresh_err();
        assert_int_equal(ply_parse("r.ply", (const char *)le, nle, &a, &e1), PRISM_ERR_PARSE);
        assert_int_equal(ply_parse("r.ply", (const char *)be, nbe, &b, &e2), PRISM_ERR_PARSE);
        char m1[1200], m2[1200];
        prism_error_format(&e1, m1, sizeof m1);
        prism_error_format(&e2, m2, sizeof m2);
        assert_string_equal(m1, m2);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ascii_quad_is_fan_triangulated_in_order),
        cmocka_unit_test(test_binary_little_endian_reads_positions_normals_uvs),
        cmocka_unit_test(test_binary_big_endian_reads_positions_normals_uvs),
        cmocka_unit_test(test_little_and_big_endian_read_alike),
        cmocka_unit_test(test_binary_index_out_of_range_is_parse_error),
        cmocka_unit_test(test_binary_face_count_larger_than_file_is_parse_error),
        cmocka_unit_test(test_binary_truncated_file_is_parse_error),
        cmocka_unit_test(test_binary_nan_coordinate_is_parse_error),
        cmocka_unit_test(test_ascii_nan_coordinate_reports_line),
        cmocka_unit_test(test_ascii_index_out_of_range_reports_line),
        cmocka_unit_test(test_ascii_truncated_file_is_parse_error),
        cmocka_unit_test(test_missing_magic_and_end_header_are_parse_errors),
        cmocka_unit_test(test_load_from_file_names_the_path),
        cmocka_unit_test(test_bunny_loads_with_documented_counts),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
