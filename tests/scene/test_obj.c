/* test_obj.c - the OBJ loader (scene/obj.c): negative indices, polygon fans
 * in file order, v/vt/vn de-indexing, and malformed files that must give
 * PRISM_ERR_PARSE with the file name, line and column. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "prism.h"
#include "scene/mesh.h"
#include "scene/mesh_io.h"

static mesh *parse_ok(const char *txt)
{
    prism_error err;
    memset(&err, 0, sizeof err);
    mesh *m = NULL;
    prism_status st = obj_parse("t.obj", txt, strlen(txt), &m, &err);
    if (st)
        fprintf(stderr, "%s:%d:%d: %s\n", err.file, err.line, err.col, err.msg);
    assert_int_equal(st, PRISM_OK);
    assert_non_null(m);
    return m;
}

static void test_negative_indices_count_back_from_last_vertex(void **state)
{
    (void)state;
    mesh *m = parse_ok("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4 -3 -2 -1\n");
    /* -1 is the 4th vertex (index 3): the quad is 0 1 2 3 -> (0 1 2) (0 2 3). */
    assert_int_equal(m->n_triangles, 2);
    const uint32_t want[6] = {0, 1, 2, 0, 2, 3};
    for (int i = 0; i < 6; i++)
        assert_int_equal(m->indices[i], want[i]);
    mesh_free(m);
}

static void test_pentagon_and_quad_fans_keep_file_order(void **state)
{
    (void)state;
    mesh *m = parse_ok("# comment\no thing\ng grp\ns 1\nusemtl x\n"
                       "v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\n"
                       "f 1 2 3 4 5\nf 5 4 3\n");
    /* Pentagon 0..4 -> (0 1 2) (0 2 3) (0 3 4), then (4 3 2). */
    assert_int_equal(m->n_triangles, 4);
    const uint32_t want[12] = {0, 1, 2, 0, 2, 3, 0, 3, 4, 4, 3, 2};
    for (int i = 0; i < 12; i++)
        assert_int_equal(m->indices[i], want[i]);
    assert_int_equal(m->n_vertices, 5);
    mesh_free(m);
}

static void test_vt_vn_indices_are_deindexed(void **state)
{
    (void)state;
    /* Two triangles share positions 1 and 3 but give vertex 1 different uvs. */
    mesh *m = parse_ok("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                       "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\n"
                       "vn 0 0 1\n"
                       "f 1/1/1 2/2/1 3/3/1\nf 1/5/1 3/3/1 4/4/1\n");
    assert_int_equal(m->n_triangles, 2);
    assert_non_null(m->uvs);
    assert_non_null(m->normals);
    /* Distinct (v, vt, vn): (1,1) (2,2) (3,3) (1,5) (4,4) -> 5 vertices. */
    assert_int_equal(m->n_vertices, 5);
    const float want_uv[6][2] = {{0, 0}, {1, 0}, {1, 1}, {0.5f, 0.5f}, {1, 1}, {0, 1}};
    const float want_p[6][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 0, 0}, {1, 1, 0}, {0, 1, 0}};
    for (int c = 0; c < 6; c++) {
        uint32_t v = m->indices[c];
        assert_true(m->uvs[2 * v] == want_uv[c][0] && m->uvs[2 * v + 1] == want_uv[c][1]);
        for (int a = 0; a < 3; a++)
            assert_true(m->positions[3 * v + a] == want_p[c][a]);
        assert_true(m->normals[3 * v + 2] == 1.0f);
    }
    /* Corner 3 of triangle 1 and corner 2 of triangle 0 are the same triple (3/3/1): shared. */
    assert_int_equal(m->indices[2], m->indices[4]);
    mesh_free(m);
}

static void test_v_double_slash_vn_form_reads_normals(void **state)
{
    (void)state;
    mesh *m = parse_ok("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 -1\nf 1//1 2//1 3//-1\n");
    assert_int_equal(m->n_triangles, 1);
    assert_null(m->uvs);
    assert_non_null(m->normals);
    assert_true(m->normals[3 * m->indices[2] + 2] == -1.0f);
    mesh_free(m);
}

static void expect_error(const char *txt, int line, int col)
{
    prism_error err;
    memset(&err, 0, sizeof err);
    mesh *m = NULL;
    assert_int_equal(obj_parse("bad.obj", txt, strlen(txt), &m, &err), PRISM_ERR_PARSE);
    assert_null(m);
    assert_string_equal(err.file, "bad.obj");
    assert_int_equal(err.line, line);
    if (col)
        assert_int_equal(err.col, col);
    assert_true(err.msg[0] != 0);
}

static void test_index_out_of_range_reports_line_and_column(void **state)
{
    (void)state;
    /* Line 4, "f 1 2 4": the token "4" starts at column 7; only 3 vertices exist. */
    expect_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", 4, 7);
    /* Negative past the first vertex, and index 0, are also out of range. */
    expect_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -4 1 2\n", 4, 3);
    expect_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", 4, 3);
    /* A vt index past the vt list. */
    expect_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/2 2/1 3/1\n", 5, 3);
}

static void test_nan_coordinate_reports_line(void **state)
{
    (void)state;
    expect_error("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", 2, 3);
    expect_error("v 0 0 0\nv 1 0 inf\n", 2, 7);
}

static void test_malformed_statements_are_parse_errors(void **state)
{
    (void)state;
    expect_error("v 0 0\n", 1, 0);                          /* too few coordinates */
    expect_error("v 0 0 0\nv 1 0 0\nf 1 2\n", 3, 0);        /* face with 2 vertices */
    expect_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", 4, 7); /* not a number */
    expect_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3q\n", 4, 8);
}

static void test_truncated_file_keeps_complete_statements(void **state)
{
    (void)state;
    /* OBJ has no counts: a file cut mid-line is an error only if the last
     * statement is malformed. "v 1 0" lacks z. */
    expect_error("v 0 0 0\nv 1 0", 2, 0);
}

static void test_crlf_lines_and_trailing_comments_parse(void **state)
{
    (void)state;
    mesh *m = parse_ok("v 0 0 0\r\nv 1 0 0 # x\r\nv 0 1 0\r\nf 1 2 3 # tri\r\n");
    assert_int_equal(m->n_triangles, 1);
    assert_true(m->positions[3] == 1.0f);
    mesh_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_negative_indices_count_back_from_last_vertex),
        cmocka_unit_test(test_pentagon_and_quad_fans_keep_file_order),
        cmocka_unit_test(test_vt_vn_indices_are_deindexed),
        cmocka_unit_test(test_v_double_slash_vn_form_reads_normals),
        cmocka_unit_test(test_index_out_of_range_reports_line_and_column),
        cmocka_unit_test(test_nan_coordinate_reports_line),
        cmocka_unit_test(test_malformed_statements_are_parse_errors),
        cmocka_unit_test(test_truncated_file_keeps_complete_statements),
        cmocka_unit_test(test_crlf_lines_and_trailing_comments_parse),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
