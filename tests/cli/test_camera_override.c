/* test_camera_override.c - `prism render --eye --look-at --up --fov` (issue 22,
 * item 5) move the scene's camera as asked: a unit sphere at the origin, lit
 * by ambient light only, seen by a scene camera that looks away from it (a
 * black image); --look-at turns the camera to it (a disc at the image's
 * centre), --fov sets its size by the pinhole's law (the silhouette's radius
 * r = H/2 tan(asin(1/d)) / tan(fov/2)), --eye moves the camera (closer: a
 * larger disc), --up turns the picture. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "cli/proc_util.h"

static char dir[256];
static char err_text[1 << 16];

#define run(...) pu_prism_in(dir, NULL, err_text, sizeof err_text, __VA_ARGS__)

static int setup(void **state)
{
    (void)state;
    pu_tempdir(dir, sizeof dir, "camera");
    if (!dir[0])
        return -1;
    char p[400];
    snprintf(p, sizeof p, "%s/away.ray", dir);
    FILE *fp = fopen(p, "w");
    if (!fp)
        return -1;
    /* Eye at z = 5 looking towards +z: the sphere is behind the camera. */
    fputs("SBT-raytracer 1.0\n"
          "camera { position = (0,0,5); viewdir = (0,0,1); updir = (0,1,0); fov = 50; }\n"
          "ambient_light { color = (1,1,1); }\n"
          "sphere { material = { ambient = (1,1,1); } }\n",
          fp);
    fclose(fp);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    pu_rmtree(dir);
    return 0;
}

typedef struct {
    int lit;             /* pixels with red > 128 */
    double cx, cy;       /* their centroid, pixels from the top left */
    int rows, cols;      /* rows and columns holding any */
} silhouette;

static silhouette measure(const char *name)
{
    char p[400];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    FILE *fp = fopen(p, "rb");
    assert_non_null(fp);
    int w, h, maxv;
    assert_int_equal(fscanf(fp, "P6 %d %d %d", &w, &h, &maxv), 3);
    fgetc(fp);
    unsigned char *px = malloc((size_t)w * h * 3);
    assert_int_equal(fread(px, 3, (size_t)w * h, fp), (size_t)w * h);
    fclose(fp);
    silhouette s = {0, 0, 0, 0, 0};
    int *row_has = calloc((size_t)h, sizeof *row_has), *col_has = calloc((size_t)w, sizeof *col_has);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            if (px[3 * ((size_t)y * w + x)] > 128) {
                s.lit++;
                s.cx += x + 0.5, s.cy += y + 0.5;
                row_has[y] = col_has[x] = 1;
            }
    for (int y = 0; y < h; y++)
        s.rows += row_has[y];
    for (int x = 0; x < w; x++)
        s.cols += col_has[x];
    if (s.lit)
        s.cx /= s.lit, s.cy /= s.lit;
    free(px);
    free(row_has);
    free(col_has);
    return s;
}

/* The silhouette's radius in pixels for an image H high. */
static double expected_radius(int height, double dist, double fov_deg)
{
    return 0.5 * height * tan(asin(1.0 / dist)) / tan(0.5 * fov_deg * M_PI / 180);
}

static void test_overrides_move_the_camera(void **state)
{
    (void)state;
    assert_int_equal(run("render away.ray -q -w 120 -H 96 -o away.ppm"), 0);
    assert_int_equal(measure("away.ppm").lit, 0);

    /* Turned to the sphere: a disc at the centre, the scene's fov 50. */
    assert_int_equal(run("render away.ray -q -w 120 -H 96 --look-at 0,0,0 -o look.ppm"), 0);
    silhouette s = measure("look.ppm");
    assert_true(s.lit > 0);
    assert_true(fabs(s.cx - 60) < 0.5 && fabs(s.cy - 48) < 0.5);
    double r50 = expected_radius(96, 5, 50);
    print_message("fov 50: %d rows, %d columns; expected diameter %.1f\n", s.rows, s.cols, 2 * r50);
    assert_true(fabs(s.rows - 2 * r50) <= 2 && fabs(s.cols - 2 * r50) <= 2);

    /* --fov 30: larger by tan(25) / tan(15). */
    assert_int_equal(run("render away.ray -q -w 120 -H 96 --look-at 0,0,0 --fov 30 -o fov.ppm"), 0);
    s = measure("fov.ppm");
    double r30 = expected_radius(96, 5, 30);
    print_message("fov 30: %d rows; expected %.1f\n", s.rows, 2 * r30);
    assert_true(fabs(s.rows - 2 * r30) <= 2);

    /* --eye at distance 3 on the x axis, looking at the sphere. */
    assert_int_equal(run("render away.ray -q -w 120 -H 96 --eye 3,0,0 --look-at 0,0,0 -o eye.ppm"), 0);
    s = measure("eye.ppm");
    double r3 = expected_radius(96, 3, 50);
    print_message("eye at 3: %d rows; expected %.1f\n", s.rows, 2 * r3);
    assert_true(fabs(s.rows - 2 * r3) <= 2);
    assert_true(fabs(s.cx - 60) < 0.5 && fabs(s.cy - 48) < 0.5);

    /* Off-centre: looking at (0,1,0) puts the sphere below the centre; with
     * up = -y the picture turns over and it is above. */
    assert_int_equal(run("render away.ray -q -w 120 -H 96 --look-at 0,1,0 -o high.ppm"), 0);
    assert_true(measure("high.ppm").cy > 48 + 5);
    assert_int_equal(run("render away.ray -q -w 120 -H 96 --look-at 0,1,0 --up 0,-1,0 -o flip.ppm"), 0);
    assert_true(measure("flip.ppm").cy < 48 - 5);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_overrides_move_the_camera),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
