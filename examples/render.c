/* render.c - the smallest program on libprism: loads a scene (or, without
 * one, the built-in Whitted scene), renders it and writes a PNG, through
 * include/prism.h only.
 *
 *   cc -std=c11 render.c $(pkg-config --cflags --libs prism) -o render
 *   ./render OUT.png [SCENE [WIDTH]]
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include <prism.h>

static int fail(const prism_error *err)
{
    char msg[1200];
    prism_error_format(err, msg, sizeof msg);
    fprintf(stderr, "render: %s\n", msg);
    return 1;
}

int main(int argc, char **argv)
{
    if (argc < 2 || argc > 4) {
        fprintf(stderr, "usage: %s OUT.png [SCENE [WIDTH]]\n", argv[0]);
        return 2;
    }
    const char *out = argv[1], *scene_path = argc > 2 ? argv[2] : NULL;
    int width = argc > 3 ? atoi(argv[3]) : 512;
    if (width < 1 || width > 65536) {
        fprintf(stderr, "render: WIDTH must be 1..65536\n");
        return 2;
    }

    prism_error err = {0};
    prism_scene *scene = NULL;
    prism_status st = scene_path ? prism_scene_load(scene_path, &scene, &err) : prism_scene_create_default(&scene, &err);
    if (st != PRISM_OK)
        return fail(&err);

    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = width;
    opt.height = (int)floor(width / prism_scene_aspect(scene) + 0.5); /* as the prism command does */
    if (opt.height < 1)
        opt.height = 1;

    prism_image *img = NULL;
    st = prism_render(scene, &opt, &img, &err);
    if (st == PRISM_OK)
        st = prism_image_write(img, out, 0, &err);
    prism_image_free(img);
    prism_scene_free(scene);
    return st == PRISM_OK ? 0 : fail(&err);
}
