/* test_memory_limit.c - one memory budget for all decoded textures and meshes
 * of a scene (issue 22, item 6). Tiny generated 1-bit PNGs that decode to
 * 12 MiB of float texels each: under a lowered --memory-limit the texture
 * that crosses it is refused, before it is decoded, in one line naming it
 * (file: message, exit 2, the option to raise the limit), while a higher
 * limit renders; the cube map's faces and a mesh count too; the limit's
 * spellings; trace-pixel too; and the library's default (4 GiB or half the
 * machine). */
#include <png.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>

#include "cli/proc_util.h"
#include "prism.h"

static char dir[256];
static char err_text[65536];

static const char *in_dir(const char *name) { return pu_path_in(dir, name); }

/* A side x side 1-bit grey PNG of stripes: a few KiB that decode to side^2 * 12 bytes. */
static void write_1bit_png(const char *path, int side)
{
    FILE *fp = fopen(path, "wb");
    assert_non_null(fp);
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    png_infop info = png_create_info_struct(png);
    assert_int_equal(setjmp(png_jmpbuf(png)), 0);
    png_init_io(png, fp);
    png_set_IHDR(png, info, (png_uint_32)side, (png_uint_32)side, 1, PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_set_compression_level(png, 9);
    png_write_info(png, info);
    unsigned char *row = calloc((size_t)side / 8 + 1, 1);
    for (int y = 0; y < side; y++) {
        memset(row, (y / 16) & 1 ? 0xf0 : 0x0f, (size_t)side / 8);
        png_write_row(png, row);
    }
    png_write_end(png, NULL);
    png_destroy_write_struct(&png, &info);
    free(row);
    fclose(fp);
}

static void write_text(const char *path, const char *text)
{
    FILE *fp = fopen(path, "w");
    assert_non_null(fp);
    fputs(text, fp);
    fclose(fp);
}

static int setup(void **state)
{
    (void)state;
    pu_tempdir(dir, sizeof dir, "memlimit");
    if (!dir[0])
        return -1;
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    pu_rmtree(dir);
    return 0;
}

/* `cd dir && prism ARGS`; stderr into err_text; the child's peak RSS in *rss_kib. */
static int run(long *rss_kib, const char *fmt, ...)
{
    char args[2048], cmd[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(args, sizeof args, fmt, ap);
    va_end(ap);
    snprintf(cmd, sizeof cmd, "cd %s && exec %s %s", dir, PRISM_BIN, args);
    char errp[600];
    snprintf(errp, sizeof errp, "%s/stderr.txt", dir);
    char *argv[] = {"sh", "-c", cmd, NULL};
    pid_t pid = pu_spawn(argv, NULL, errp);
    int ws = 0;
    struct rusage ru;
    memset(&ru, 0, sizeof ru);
    pid_t r = wait4(pid, &ws, 0, &ru);
    if (rss_kib)
        *rss_kib = ru.ru_maxrss;
    snprintf(err_text, sizeof err_text, "%s", pu_slurp(errp));
    if (r != pid)
        return -1;
    return WIFEXITED(ws) ? WEXITSTATUS(ws) : 128 + WTERMSIG(ws);
}

static const char scene_text[] =
    "SBT-raytracer 1.0\n"
    "camera { position = (0,0,6); viewdir = (0,0,-1); updir = (0,1,0); }\n"
    "point_light { position = (0,4,6); color = (1,1,1); }\n"
    "translate(-2,0,0, sphere { material = { diffuse = map(\"t1.png\"); } })\n"
    "sphere { material = { diffuse = map(\"t2.png\"); } }\n"
    "translate(2,0,0, sphere { material = { diffuse = map(\"t3.png\"); } })\n";

/* 1024^2 texels * 12 bytes = 12 MiB a texture, 36 MiB for the three. */
static void test_the_texture_that_crosses_the_limit_is_named(void **state)
{
    (void)state;
    for (int i = 1; i <= 3; i++) {
        char name[16];
        snprintf(name, sizeof name, "t%d.png", i);
        write_1bit_png(in_dir(name), 1024);
    }
    write_text(in_dir("three.ray"), scene_text);
    long rss;
    /* 30 MiB holds two: the third crosses it, and is named. */
    int st = run(&rss, "render three.ray -w 32 -q --memory-limit 30M -o out.png");
    print_message("30M: status %d, peak RSS %ld KiB: %s", st, rss, err_text);
    assert_int_equal(st, 2);
    assert_int_equal(pu_count_lines(err_text), 1);
    assert_non_null(strstr(err_text, "prism: three.ray:6:"));
    assert_non_null(strstr(err_text, "texture \"t3.png\": a 1024 x 1024 texture takes 12 MiB decoded"));
    assert_non_null(strstr(err_text, "24 MiB of textures and meshes already loaded"));
    assert_non_null(strstr(err_text, "memory limit of 30 MiB"));
    assert_non_null(strstr(err_text, "--memory-limit"));
    assert_false(pu_exists(in_dir("out.png")));
    /* Refused from the header: the third texture was never decoded, so the
     * process stayed below what three decoded textures take. */
    if (!PU_SANITIZED)
        assert_true(rss < 36 * 1024 + 20 * 1024);
    /* A budget for all three renders. */
    st = run(&rss, "render three.ray -w 32 -q --memory-limit 40M -o out.png");
    print_message("40M: status %d, peak RSS %ld KiB %s\n", st, rss, err_text);
    assert_int_equal(st, 0);
    assert_true(pu_exists(in_dir("out.png")));
    /* prism info holds scenes to the same budget. */
    assert_int_equal(run(NULL, "info three.ray --memory-limit 20M"), 2);
    assert_non_null(strstr(err_text, "texture \"t2.png\""));
    assert_int_equal(run(NULL, "info three.ray --memory-limit 1G"), 0);
    /* So do the inspector's commands. */
    assert_int_equal(run(NULL, "trace-pixel three.ray 1 1 --memory-limit 20M"), 2);
    assert_non_null(strstr(err_text, "texture \"t2.png\""));
    assert_int_equal(run(NULL, "trace-pixel three.ray 16 16 --memory-limit 40M"), 0);
}

static void test_cube_map_faces_count_against_the_scene(void **state)
{
    (void)state;
    static const char *const faces[] = {"sky_posx.png", "sky_negx.png", "sky_posy.png",
                                        "sky_negy.png", "sky_posz.png", "sky_negz.png"};
    for (int i = 0; i < 6; i++)
        write_1bit_png(in_dir(faces[i]), 512); /* 3 MiB each */
    write_1bit_png(in_dir("t1.png"), 1024);
    write_text(in_dir("one.ray"), "SBT-raytracer 1.0\n"
                                  "camera { position = (0,0,6); viewdir = (0,0,-1); updir = (0,1,0); }\n"
                                  "point_light { position = (0,4,6); color = (1,1,1); }\n"
                                  "sphere { material = { diffuse = map(\"t1.png\"); } }\n");
    /* 12 MiB of texture and 3 MiB faces: the fourth face passes 22 MiB. */
    int st = run(NULL, "render one.ray -w 16 -q --cubemap sky_posx.png --memory-limit 22M -o sky.png");
    assert_int_equal(st, 2);
    assert_int_equal(pu_count_lines(err_text), 1);
    assert_non_null(strstr(err_text, "prism: sky_negy.png: a 512 x 512 texture takes 3 MiB decoded"));
    assert_non_null(strstr(err_text, "limit of 22 MiB"));
    assert_int_equal(run(NULL, "render one.ray -w 16 -q --cubemap sky_posx.png --memory-limit 32M -o sky.png"), 0);
}

static void test_meshes_count_too(void **state)
{
    (void)state;
    /* A grid of 20 x 20 quads: 441 vertices, 800 triangles, about 15 KiB as arrays. */
    char path[600];
    snprintf(path, sizeof path, "%s", in_dir("grid.obj"));
    FILE *fp = fopen(path, "w");
    assert_non_null(fp);
    for (int y = 0; y <= 20; y++)
        for (int x = 0; x <= 20; x++)
            fprintf(fp, "v %d %d 0\n", x, y);
    for (int y = 0; y < 20; y++)
        for (int x = 0; x < 20; x++) {
            int a = y * 21 + x + 1;
            fprintf(fp, "f %d %d %d %d\n", a, a + 1, a + 22, a + 21);
        }
    fclose(fp);
    assert_int_equal(run(NULL, "render grid.obj -w 16 -q --memory-limit 4K -o g.png"), 2);
    assert_int_equal(pu_count_lines(err_text), 1);
    assert_non_null(strstr(err_text, "prism: grid.obj: a mesh of 800 triangles takes"));
    assert_non_null(strstr(err_text, "more than the memory limit of 4 KiB"));
    assert_int_equal(run(NULL, "render grid.obj -w 16 -q --memory-limit 1M -o g.png"), 0);
    /* The same mesh named by a .ray scene: the mesh file is named, at its place in the scene. */
    write_text(in_dir("mesh.ray"), "SBT-raytracer 1.0\n"
                                   "camera { position = (10,10,40); viewdir = (0,0,-1); updir = (0,1,0); }\n"
                                   "point_light { position = (0,4,40); color = (1,1,1); }\n"
                                   "trimesh { file = \"grid.obj\"; }\n");
    assert_int_equal(run(NULL, "render mesh.ray -w 16 -q --memory-limit 4K -o m.png"), 2);
    assert_non_null(strstr(err_text, "prism: mesh.ray:4:"));
    assert_non_null(strstr(err_text, "mesh \"grid.obj\": a mesh of 800 triangles"));
}

static void test_limit_spellings(void **state)
{
    (void)state;
    static const char *const good[] = {"4G", "512M", "1.5G", "65536", "2GiB", "100k", "1t", "3MB"};
    for (size_t i = 0; i < sizeof good / sizeof good[0]; i++) {
        int st = run(NULL, "render -q -w 8 --memory-limit %s -o ok.png", good[i]);
        if (st != 0)
            print_error("--memory-limit %s: status %d: %s", good[i], st, err_text);
        assert_int_equal(st, 0);
    }
    static const char *const bad[] = {"0", "-1", "12X", "G", "0.5", "4 G", "inf", "1e30T"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        int st = run(NULL, "render -q -w 8 '--memory-limit=%s' -o bad.png", bad[i]);
        if (st != 2)
            print_error("--memory-limit %s: status %d: %s", bad[i], st, err_text);
        assert_int_equal(st, 2);
        assert_int_equal(pu_count_lines(err_text), 1);
        assert_non_null(strstr(err_text, "--memory-limit wants a size in bytes"));
    }
}

static void test_library_default_is_4_gib_or_half_the_machine(void **state)
{
    (void)state;
    double half = 0.5 * (double)sysconf(_SC_PHYS_PAGES) * (double)sysconf(_SC_PAGESIZE);
    double want = half < 4294967296.0 ? half : 4294967296.0;
    assert_true((double)prism_memory_limit() == (double)(size_t)want);
    prism_set_memory_limit(12345);
    assert_int_equal(prism_memory_limit(), 12345);
    prism_set_memory_limit(0);
    assert_true((double)prism_memory_limit() == (double)(size_t)want);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_texture_that_crosses_the_limit_is_named),
        cmocka_unit_test(test_cube_map_faces_count_against_the_scene),
        cmocka_unit_test(test_meshes_count_too),
        cmocka_unit_test(test_limit_spellings),
        cmocka_unit_test(test_library_default_is_4_gib_or_half_the_machine),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
