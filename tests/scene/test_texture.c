/* test_texture.c - texture lookup (bilinear, wrapping, checker parity) against
 * hand-made textures, and PNG/BMP loading (scene/texture.h) of the course's
 * textures checked against independent decoders: a 24-bit BMP read by hand
 * and libpng's simplified API. Also the cube map face search of scene_load.c. */
#include <math.h>
#include <png.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>

#include "scene/scene.h"
#include "scene/texture.h"

#define SCENES PRISM_SHARED_DIR "/scenes/sbt/scenes"
/* Bilinear weights of 0.5/0.25 on float texels: exact; 1e-12 covers the double sums. */
#define TOL 1e-12

#define SKIP_IF_ABSENT(path)                                                                                 \
    do {                                                                                                     \
        struct stat st_;                                                                                     \
        if (stat(path, &st_) != 0) {                                                                         \
            print_message("skipped: %s is absent\n", path);                                                  \
            skip();                                                                                          \
        }                                                                                                    \
    } while (0)

static void assert_rgb_near(rgb c, double r, double g, double b)
{
    if (fabs(c.r - r) > TOL || fabs(c.g - g) > TOL || fabs(c.b - b) > TOL)
        print_error("got (%g,%g,%g), wanted (%g,%g,%g)\n", c.r, c.g, c.b, r, g, b);
    assert_true(fabs(c.r - r) <= TOL && fabs(c.g - g) <= TOL && fabs(c.b - b) <= TOL);
}

/* 2x2, top row first: A B / C D, each a distinct grey so that mixes are readable. */
static float texels_2x2[12] = {
    0.8f, 0.8f, 0.8f, /* A: top-left */
    0.4f, 0.4f, 0.4f, /* B: top-right */
    0.2f, 0.2f, 0.2f, /* C: bottom-left */
    0.1f, 0.1f, 0.1f, /* D: bottom-right */
};

static texture tex_2x2(void)
{
    texture t = {0};
    t.kind = TEX_IMAGE;
    t.width = 2, t.height = 2;
    t.texels = texels_2x2;
    return t;
}

#define A 0.8f
#define B 0.4f
#define C 0.2f
#define D 0.1f

static void test_lookup_at_corners_returns_texels_v_up(void **state)
{
    (void)state;
    texture t = tex_2x2();
    /* Texel i at u = i/(W-1): the corners of [0,1]^2 are the corner texels;
     * v = 0 is the bottom row (C D), v = 1 the top (A B). */
    assert_rgb_near(texture_lookup(&t, 0, 0), C, C, C);
    assert_rgb_near(texture_lookup(&t, 1, 0), D, D, D);
    assert_rgb_near(texture_lookup(&t, 0, 1), A, A, A);
    assert_rgb_near(texture_lookup(&t, 1, 1), B, B, B);
}

static void test_lookup_between_texels_is_bilinear(void **state)
{
    (void)state;
    texture t = tex_2x2();
    /* Half way between C and D; the centre of the image is the mean of all four;
     * u = 0.25 on the bottom row is 1/4 of the way from C to D. */
    double cd = ((double)C + D) / 2, all = ((double)A + B + C + D) / 4, q = 0.75 * C + 0.25 * (double)D;
    assert_rgb_near(texture_lookup(&t, 0.5, 0), cd, cd, cd);
    assert_rgb_near(texture_lookup(&t, 0.5, 0.5), all, all, all);
    assert_rgb_near(texture_lookup(&t, 0.25, 0), q, q, q);
}

static void test_lookup_wraps_texel_indices(void **state)
{
    (void)state;
    texture t = tex_2x2();
    /* x = u (W-1) = u: u = 2 is texel column 2 mod 2 = 0, u = -1 is column 1;
     * v = 3 is row 3 mod 2 = 1 (top); u = 1.5 mixes column 1 and column 2 mod 2 = 0. */
    assert_rgb_near(texture_lookup(&t, 2, 0), C, C, C);
    assert_rgb_near(texture_lookup(&t, -1, 0), D, D, D);
    assert_rgb_near(texture_lookup(&t, 0, 3), A, A, A);
    double cd = ((double)C + D) / 2;
    assert_rgb_near(texture_lookup(&t, 1.5, 0), cd, cd, cd);
}

static void test_checker_parity_of_floor_sum(void **state)
{
    (void)state;
    texture t = {0};
    t.kind = TEX_CHECKER;
    t.even = rgb_make(1, 0, 0);
    t.odd = rgb_make(0, 0, 1);
    t.checks_per_unit = 2;
    /* floor(2u) + floor(2v): (0.1,0.1) -> 0 even; (0.6,0.1) -> 1 odd; (0.6,0.6) -> 2 even;
     * (-0.1,0.1) -> -1 odd; (-0.1,-0.1) -> -2 even. */
    assert_rgb_near(texture_lookup(&t, 0.1, 0.1), 1, 0, 0);
    assert_rgb_near(texture_lookup(&t, 0.6, 0.1), 0, 0, 1);
    assert_rgb_near(texture_lookup(&t, 0.6, 0.6), 1, 0, 0);
    assert_rgb_near(texture_lookup(&t, -0.1, 0.1), 0, 0, 1);
    assert_rgb_near(texture_lookup(&t, -0.1, -0.1), 1, 0, 0);
}

/* Reads a 24-bit uncompressed BMP by hand: rows bottom-up, BGR, padded to 4 bytes. */
static unsigned char *read_bmp24(const char *path, int *w, int *h)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    unsigned char hdr[54];
    assert_int_equal(fread(hdr, 1, 54, f), 54);
    assert_true(hdr[0] == 'B' && hdr[1] == 'M');
    uint32_t off = hdr[10] | hdr[11] << 8 | hdr[12] << 16 | (uint32_t)hdr[13] << 24;
    *w = hdr[18] | hdr[19] << 8 | hdr[20] << 16 | hdr[21] << 24;
    *h = hdr[22] | hdr[23] << 8 | hdr[24] << 16 | hdr[25] << 24;
    assert_int_equal(hdr[28], 24);
    assert_true(*w > 0 && *h > 0);
    size_t stride = ((size_t)*w * 3 + 3) & ~(size_t)3;
    unsigned char *data = malloc(stride * (size_t)*h);
    assert_non_null(data);
    assert_int_equal(fseek(f, off, SEEK_SET), 0);
    assert_int_equal(fread(data, 1, stride * (size_t)*h, f), stride * (size_t)*h);
    fclose(f);
    return data;
}

static void check_bmp(const char *path)
{
    int w, h;
    unsigned char *raw = read_bmp24(path, &w, &h);
    size_t stride = ((size_t)w * 3 + 3) & ~(size_t)3;
    scene *s = scene_create();
    prism_error err = {0};
    int id = texture_load(s, path, &err);
    assert_true(id >= 0);
    const texture *t = &s->textures[id];
    assert_int_equal(t->kind, TEX_IMAGE);
    assert_int_equal(t->width, w);
    assert_int_equal(t->height, h);
    /* Every texel: stored top row first, RGB, value / 255 with no sRGB decoding. */
    size_t mismatches = 0;
    for (int y = 0; y < h; y++) {
        const unsigned char *row = raw + (size_t)(h - 1 - y) * stride;
        for (int x = 0; x < w; x++)
            for (int c = 0; c < 3; c++)
                if (t->texels[3 * ((size_t)y * w + x) + c] != (float)(row[3 * x + 2 - c] / 255.0))
                    mismatches++;
    }
    assert_int_equal(mismatches, 0);
    free(raw);
    scene_free(s);
}

static void test_bmp_load_matches_hand_decoded_file(void **state)
{
    (void)state;
    SKIP_IF_ABSENT(SCENES "/skin1.bmp");
    check_bmp(SCENES "/skin1.bmp");                 /* 256 x 256 */
    check_bmp(SCENES "/simple/checkerboard.bmp");   /* 542 x 538: rows padded */
}

static void test_png_load_matches_libpng(void **state)
{
    (void)state;
    const char *path = SCENES "/textry.png";
    SKIP_IF_ABSENT(path);
    png_image img;
    memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    assert_true(png_image_begin_read_from_file(&img, path));
    img.format = PNG_FORMAT_RGB;
    unsigned char *buf = malloc(PNG_IMAGE_SIZE(img));
    assert_non_null(buf);
    assert_true(png_image_finish_read(&img, NULL, buf, 0, NULL));
    scene *s = scene_create();
    prism_error err = {0};
    int id = texture_load(s, path, &err);
    assert_true(id >= 0);
    const texture *t = &s->textures[id];
    assert_int_equal(t->width, (int)img.width);
    assert_int_equal(t->height, (int)img.height);
    size_t n = (size_t)img.width * img.height * 3, mismatches = 0;
    for (size_t i = 0; i < n; i++)
        if (t->texels[i] != (float)(buf[i] / 255.0))
            mismatches++;
    assert_int_equal(mismatches, 0);
    free(buf);
    scene_free(s);
}

static void test_cache_loads_a_path_once(void **state)
{
    (void)state;
    const char *path = SCENES "/skin1.bmp";
    SKIP_IF_ABSENT(path);
    scene *s = scene_create();
    texture_cache c;
    texture_cache_init(&c);
    prism_error err = {0};
    int a = texture_cache_load(&c, s, path, &err), b = texture_cache_load(&c, s, path, &err);
    assert_true(a >= 0);
    assert_int_equal(a, b);
    assert_int_equal(s->n_textures, 1);
    texture_cache_free(&c);
    scene_free(s);
}

static void test_missing_and_non_image_files_fail(void **state)
{
    (void)state;
    scene *s = scene_create();
    prism_error err = {0};
    assert_int_equal(texture_load(s, "/nonexistent/tex.png", &err), -1);
    assert_int_equal(err.code, PRISM_ERR_IO);
    assert_string_equal(err.file, "/nonexistent/tex.png");
    /* A text file is not an image. */
    char path[] = "/tmp/prism_tex_XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    assert_int_equal(write(fd, "hello, world\n", 13), 13);
    close(fd);
    memset(&err, 0, sizeof err);
    assert_int_equal(texture_load(s, path, &err), -1);
    assert_int_equal(err.code, PRISM_ERR_IO);
    assert_true(err.msg[0] != '\0');
    unlink(path);
    assert_int_equal(s->n_textures, 0);
    scene_free(s);
}

static void put32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)v, p[1] = (unsigned char)(v >> 8), p[2] = (unsigned char)(v >> 16),
    p[3] = (unsigned char)(v >> 24);
}

static void test_absurd_dimensions_are_rejected(void **state)
{
    (void)state;
    /* A BMP header claiming 20000 x 1 texels (> 16384) with no pixel data. */
    unsigned char hdr[54] = {'B', 'M'};
    put32(hdr + 2, 54);
    put32(hdr + 10, 54);
    put32(hdr + 14, 40);
    put32(hdr + 18, 20000);
    put32(hdr + 22, 1);
    hdr[26] = 1;
    hdr[28] = 24;
    char path[] = "/tmp/prism_tex_XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    assert_int_equal(write(fd, hdr, sizeof hdr), (ssize_t)sizeof hdr);
    close(fd);
    scene *s = scene_create();
    prism_error err = {0};
    assert_int_equal(texture_load(s, path, &err), -1);
    assert_int_not_equal(err.code, PRISM_OK);
    assert_true(err.msg[0] != '\0');
    unlink(path);
    scene_free(s);
}

static void test_cubemap_finds_six_faces_from_one(void **state)
{
    (void)state;
    const char *dir = PRISM_SHARED_DIR "/scenes/sbt/cubemaps/cubemap_autumn";
    SKIP_IF_ABSENT(dir);
    scene *s = scene_create();
    prism_error err = {0};
    /* Any face will do: here -y. */
    assert_int_equal(prism_scene_set_cubemap(s, PRISM_SHARED_DIR "/scenes/sbt/cubemaps/cubemap_autumn/"
                                                                 "autumn_negative_y.png",
                                             &err),
                     PRISM_OK);
    assert_true(s->has_cubemap);
    assert_int_equal(s->n_textures, 6);
    /* Order +x -x +y -y +z -z: compare each face with the file loaded alone. */
    static const char *const names[6] = {"positive_x", "negative_x", "positive_y",
                                         "negative_y", "positive_z", "negative_z"};
    for (int f = 0; f < 6; f++) {
        char path[1024];
        snprintf(path, sizeof path, "%s/autumn_%s.png", dir, names[f]);
        int id = texture_load(s, path, &err);
        assert_true(id >= 0);
        const texture *a = &s->textures[s->cubemap[f]], *b = &s->textures[id];
        assert_int_equal(a->width, b->width);
        assert_int_equal(a->height, b->height);
        assert_memory_equal(a->texels, b->texels, (size_t)a->width * a->height * 3 * sizeof(float));
    }
    scene_free(s);
}

static void test_cubemap_name_without_face_fails(void **state)
{
    (void)state;
    scene *s = scene_create();
    prism_error err = {0};
    assert_int_not_equal(prism_scene_set_cubemap(s, "/tmp/sky.png", &err), PRISM_OK);
    assert_true(err.msg[0] != '\0');
    assert_false(s->has_cubemap);
    scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_lookup_at_corners_returns_texels_v_up),
        cmocka_unit_test(test_lookup_between_texels_is_bilinear),
        cmocka_unit_test(test_lookup_wraps_texel_indices),
        cmocka_unit_test(test_checker_parity_of_floor_sum),
        cmocka_unit_test(test_bmp_load_matches_hand_decoded_file),
        cmocka_unit_test(test_png_load_matches_libpng),
        cmocka_unit_test(test_cache_loads_a_path_once),
        cmocka_unit_test(test_missing_and_non_image_files_fail),
        cmocka_unit_test(test_absurd_dimensions_are_rejected),
        cmocka_unit_test(test_cubemap_finds_six_faces_from_one),
        cmocka_unit_test(test_cubemap_name_without_face_fails),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
