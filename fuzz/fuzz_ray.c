/* fuzz_ray.c - libFuzzer target for the .ray scene parser (scene/ray_parser.c,
 * ray_lexer.c): parse, prepare (object and mesh BVHs) and render a 4x4 image;
 * every pixel must be finite and non-negative (PRISM_FUZZ_PIXELS=0 in the
 * environment turns that check off, and PRISM_FUZZ_BVH=0 skips preparing
 * scenes with meshes, to fuzz the parser past known renderer or accelerator
 * bugs). Relative map()/file= paths resolve in fuzz/assets/, which holds tiny
 * textures and meshes. Built by fuzz/build.sh. */
#include <stdint.h>

#include "fuzz_common.h"
#include "scene/ray_parser.h"
#include "scene/scene.h"

#ifndef FUZZ_ASSETS_DIR
#define FUZZ_ASSETS_DIR ""
#endif

static int check_pixels = 1;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc, (void)argv;
    const char *e = getenv("PRISM_FUZZ_PIXELS");
    check_pixels = !(e && e[0] == '0');
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const char name[] = "fuzz.ray";
    prism_error err;
    memset(&err, 0, sizeof err);
    scene *s = NULL;
    prism_status st = ray_parse_buffer((const char *)data, size, name, FUZZ_ASSETS_DIR, &s, &err);
    if (st != PRISM_OK) {
        fuzz_check_error(st, &err, name);
        FUZZ_CHECK(s == NULL, "failed parse returned a scene");
        /* Every parse error of a text file points into it. */
        FUZZ_CHECK((err.line >= 1 && err.col >= 1) || st == PRISM_ERR_NOMEM, "error without a position: %s", err.msg);
        return 0;
    }
    FUZZ_CHECK(s != NULL, "OK without a scene");
    for (size_t i = 0; i < s->n_meshes; i++)
        fuzz_check_mesh(s->meshes[i]);
    FUZZ_CHECK(isfinite(s->camera.aspect) && s->camera.aspect > 0, "aspect %g", s->camera.aspect);
    if (s->n_meshes > 0 && !fuzz_bvh_enabled()) {
        scene_free(s);
        return 0;
    }
    st = scene_prepare(s, &err);
    if (st == PRISM_OK) {
        prism_render_options opt;
        prism_render_options_default(&opt);
        opt.width = 4;
        opt.height = 4;
        opt.max_depth = 3;
        opt.n_threads = 1;
        prism_image *img = NULL;
        st = prism_render(s, &opt, &img, &err);
        FUZZ_CHECK(st == PRISM_OK, "render failed: %s", err.msg);
        for (int i = 0; check_pixels && i < 3 * img->width * img->height; i++)
            FUZZ_CHECK(isfinite(img->pixels[i]) && img->pixels[i] >= 0, "pixel %d channel %d is %g", i / 3, i % 3,
                       (double)img->pixels[i]);
        prism_image_free(img);
    } else {
        FUZZ_CHECK(st == PRISM_ERR_NOMEM || st == PRISM_ERR_RANGE, "prepare failed with %d: %s", (int)st, err.msg);
    }
    scene_free(s);
    return 0;
}
