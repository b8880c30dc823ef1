/* fuzz_texture.c - libFuzzer target for texture loading (scene/texture.c and
 * the stb_image PNG/BMP decoders it compiles): the input is written to an
 * in-memory file (memfd) and loaded by path, as a scene's map("...") would;
 * the texels must be in [0, 1] and bilinear lookups finite. Built by fuzz/build.sh. */
#define _GNU_SOURCE
#include <stdint.h>
#include <sys/mman.h>
#include <unistd.h>

#include "fuzz_common.h"
#include "scene/scene.h"
#include "scene/texture.h"

static int g_fd = -1; /* the memfd, reused across inputs */

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (g_fd < 0) {
        g_fd = memfd_create("prism-fuzz-texture", 0);
        FUZZ_CHECK(g_fd >= 0, "memfd_create failed");
    }
    FUZZ_CHECK(ftruncate(g_fd, 0) == 0 && lseek(g_fd, 0, SEEK_SET) == 0, "cannot reset the memfd");
    for (size_t done = 0; done < size;) {
        ssize_t k = write(g_fd, data + done, size - done);
        FUZZ_CHECK(k > 0, "write to memfd failed");
        done += (size_t)k;
    }
    char path[64];
    snprintf(path, sizeof path, "/proc/self/fd/%d", g_fd);
    scene *s = scene_create();
    FUZZ_CHECK(s != NULL, "scene_create");
    prism_error err;
    memset(&err, 0, sizeof err);
    int id = texture_load(s, path, &err);
    if (id < 0) {
        fuzz_check_error(err.code, &err, path);
    } else {
        const texture *t = &s->textures[id];
        FUZZ_CHECK(t->kind == TEX_IMAGE && t->width >= 1 && t->height >= 1 && t->width <= TEXTURE_MAX_SIDE &&
                       t->height <= TEXTURE_MAX_SIDE,
                   "texture %d x %d", t->width, t->height);
        size_t n = (size_t)t->width * (size_t)t->height * 3;
        for (size_t i = 0; i < n; i++)
            FUZZ_CHECK(t->texels[i] >= 0 && t->texels[i] <= 1, "texel %zu = %g", i / 3, (double)t->texels[i]);
        static const double uv[][2] = {{0, 0},     {1, 1},      {0.5, 0.5},  {-0.25, 3.75}, {1e9, -1e9},
                                       {1e-300, 1}, {0.999999, 0}, {-1e-17, 0.5}, {123.456, -7.89}};
        for (size_t i = 0; i < sizeof uv / sizeof uv[0]; i++) {
            rgb c = texture_lookup(t, uv[i][0], uv[i][1]);
            FUZZ_CHECK(isfinite(c.r) && isfinite(c.g) && isfinite(c.b) && c.r >= 0 && c.r <= 1, "lookup (%g, %g)",
                       uv[i][0], uv[i][1]);
        }
    }
    scene_free(s);
    return 0;
}
