/* texture.c - texture lookup (bilinear, wrapping; procedural checker) and
 * PNG/BMP loading through stb_image, which is compiled here and only here,
 * with static linkage so that no other module's copy can clash.
 * Conventions: u right, v up, v = 0 the bottom row; texel (i, j) sits at
 * (u, v) = (i / (W-1), j / (H-1)), so the outer texels lie on the edges of
 * [0,1]^2: the course renderer's mapping (it matches ref/ simple/texture_map
 * at 54.9 dB, against 35.8 dB with centres at (i + 0.5) / W). Texel indices
 * wrap outside [0,1]. */
#include "texture.h"
#include "file_read.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define STBI_MAX_DIMENSIONS TEXTURE_MAX_SIDE
#define STBI_ONLY_PNG
#define STBI_ONLY_BMP
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#if defined(__GNUC__)
/* stb declares static functions it defines only for other configurations;
 * the warning comes at the end of the file, so it stays off for this file. */
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#endif
#include <stb_image.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

/* Index in [0, n) of integer i taken modulo n (i may be negative). */
static int wrap_index(double i, int n)
{
    double m = fmod(i, (double)n);
    if (m < 0)
        m += n;
    int k = (int)m;
    return k >= n ? n - 1 : k; /* m may round up to n for tiny negative i */
}

static rgb texel(const texture *t, int x, int row_from_bottom)
{
    const float *p = t->texels + 3 * ((size_t)(t->height - 1 - row_from_bottom) * (size_t)t->width + (size_t)x);
    return rgb_make(p[0], p[1], p[2]);
}

rgb texture_lookup(const texture *t, double u, double v)
{
    if (t->kind == TEX_CHECKER) {
        /* Parity of floor(u c) + floor(v c); fmod keeps huge or negative sums exact. */
        double sum = floor(u * t->checks_per_unit) + floor(v * t->checks_per_unit);
        return fmod(sum, 2.0) == 0 ? t->even : t->odd;
    }
    if (!t->texels || t->width <= 0 || t->height <= 0 || !isfinite(u) || !isfinite(v))
        return rgb_gray(0);
    /* Continuous texel coordinates: texel i at x = i. */
    double x = u * (t->width - 1), y = v * (t->height - 1);
    double x0 = floor(x), y0 = floor(y);
    double fx = x - x0, fy = y - y0;
    int xa = wrap_index(x0, t->width), xb = wrap_index(x0 + 1, t->width);
    int ya = wrap_index(y0, t->height), yb = wrap_index(y0 + 1, t->height);
    rgb c00 = texel(t, xa, ya), c10 = texel(t, xb, ya), c01 = texel(t, xa, yb), c11 = texel(t, xb, yb);
    rgb bottom = rgb_add(rgb_scale(c00, 1 - fx), rgb_scale(c10, fx));
    rgb top = rgb_add(rgb_scale(c01, 1 - fx), rgb_scale(c11, fx));
    return rgb_add(rgb_scale(bottom, 1 - fy), rgb_scale(top, fy));
}

/* Limits against hostile files: the file size, the texel count (12 bytes of
 * floats each: 64 Mi texels = 768 MiB), and the texels a file of its size can
 * hold at all (1-bit pixels deflated at zlib's best ratio, 1032:1, give 8256
 * per byte; an uncompressed BMP holds far fewer). */
#define TEXTURE_MAX_FILE_BYTES (1 << 30)
#define TEXTURE_MAX_TEXELS ((size_t)1 << 26)
#define TEXELS_PER_FILE_BYTE 8256

static uint32_t be32(const unsigned char *b)
{
    return (uint32_t)b[0] << 24 | (uint32_t)b[1] << 16 | (uint32_t)b[2] << 8 | b[3];
}
static uint32_t le32(const unsigned char *b)
{
    return (uint32_t)b[3] << 24 | (uint32_t)b[2] << 16 | (uint32_t)b[1] << 8 | b[0];
}
static uint16_t le16(const unsigned char *b) { return (uint16_t)(b[1] << 8 | b[0]); }

/* Records an error about the texture file path; returns -1 (no texture id). */
static int tex_error(prism_error *err, prism_status code, const char *path, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
static int tex_error(prism_error *err, prism_status code, const char *path, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    prism_set_error(err, code, path, 0, 0, "%s", msg);
    return -1;
}

/* stb's reason for the last failure; it may give none. */
static const char *stb_reason(void)
{
    const char *r = stbi_failure_reason();
    return r && r[0] ? r : "corrupt or unsupported data";
}

/* What stb would trust blindly: PNG chunk lengths (it reserves a chunk's
 * claimed size before reading it) and BMP pixel data that the file must hold
 * (it reads zeros past the end). Empty IDAT chunks are cut out of the buffer
 * (stb offsets a NULL pointer on a first one; they carry no data). Fills
 * *w, *h from the header when it knows the format; 0 when it looks fine, -1
 * with *err filled. */
static int check_container(const char *path, unsigned char *d, size_t *size, int *w, int *h, prism_error *err)
{
    static const unsigned char png_sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    size_t n = *size;
    *w = *h = 0;
    if (n >= 8 && memcmp(d, png_sig, 8) == 0) {
        size_t at = 8;
        while (at < n) {
            if (n - at < 12)
                return tex_error(err, PRISM_ERR_PARSE, path,
                                 "PNG chunk at byte offset %zu is cut short by the end of the file", at);
            uint32_t len = be32(d + at);
            if (len > n - at - 12)
                return tex_error(err, PRISM_ERR_PARSE, path,
                                 "PNG chunk at byte offset %zu claims %u bytes, but the file ends %zu bytes later",
                                       at, len, n - at - 12);
            if (at == 8 && memcmp(d + at + 4, "IHDR", 4) == 0 && len >= 8) {
                uint32_t pw = be32(d + at + 8), ph = be32(d + at + 12);
                *w = pw > INT32_MAX ? INT32_MAX : (int)pw;
                *h = ph > INT32_MAX ? INT32_MAX : (int)ph;
            }
            if (memcmp(d + at + 4, "IEND", 4) == 0)
                break;
            if (len == 0 && memcmp(d + at + 4, "IDAT", 4) == 0) {
                memmove(d + at, d + at + 12, n - at - 12);
                n -= 12;
                continue;
            }
            at += 12 + (size_t)len;
        }
        *size = n;
        return 0;
    }
    if (n >= 30 && d[0] == 'B' && d[1] == 'M') {
        uint32_t offset = le32(d + 10), hsz = le32(d + 14);
        int64_t bw, bh;
        unsigned bpp, compression = 0;
        if (hsz == 12) {
            bw = le16(d + 18), bh = le16(d + 20), bpp = le16(d + 24);
        } else {
            bw = (int32_t)le32(d + 18), bh = (int32_t)le32(d + 22), bpp = le16(d + 28);
            compression = n >= 34 ? le32(d + 30) : 0;
        }
        if (bh < 0)
            bh = -bh; /* top-down rows */
        *w = bw > INT32_MAX ? INT32_MAX : bw < 0 ? 0 : (int)bw;
        *h = bh > INT32_MAX ? INT32_MAX : (int)bh;
        /* Uncompressed (BI_RGB, BI_BITFIELDS): rows of w*bpp bits padded to 4 bytes. */
        if ((compression == 0 || compression == 3) && bpp >= 1 && bpp <= 32 && bw > 0 && bw <= TEXTURE_MAX_SIDE &&
            bh <= TEXTURE_MAX_SIDE) {
            uint64_t need = (uint64_t)offset + (((uint64_t)bw * bpp + 31) / 32) * 4 * (uint64_t)bh;
            if (need > n)
                return tex_error(err, PRISM_ERR_PARSE, path,
                                 "BMP pixel data of %lld x %lld at %u bits needs the file to reach byte offset "
                                       "%llu, but it ends at byte offset %zu",
                                       (long long)bw, (long long)bh, bpp, (unsigned long long)need, n);
        }
    }
    return 0;
}

int texture_load(scene *s, const char *path, prism_error *err)
{
    char *text = NULL;
    size_t size = 0;
    if (read_regular_file(path, "texture", TEXTURE_MAX_FILE_BYTES, &text, &size, err) != PRISM_OK)
        return -1;
    unsigned char *file = (unsigned char *)text;
    int w = 0, h = 0, comp = 0;
    if (check_container(path, file, &size, &w, &h, err) != 0) {
        free(file);
        return -1;
    }
    /* The header's own dimensions, checked before stb (which calls anything
     * above STBI_MAX_DIMENSIONS an unknown image). */
    if (w > TEXTURE_MAX_SIDE || h > TEXTURE_MAX_SIDE) {
        free(file);
        prism_set_error(err, PRISM_ERR_RANGE, path, 0, 0,
                        "expected a texture of at most %d x %d texels, found %d x %d", TEXTURE_MAX_SIDE,
                        TEXTURE_MAX_SIDE, w, h);
        return -1;
    }
    if (!stbi_info_from_memory(file, (int)size, &w, &h, &comp)) {
        free(file);
        return tex_error(err, PRISM_ERR_IO, path, "expected a PNG or BMP image, found %s", stb_reason());
    }
    if (w <= 0 || h <= 0 || w > TEXTURE_MAX_SIDE || h > TEXTURE_MAX_SIDE ||
        (size_t)w * (size_t)h > TEXTURE_MAX_TEXELS || (double)w * h > (double)TEXELS_PER_FILE_BYTE * (double)size) {
        free(file);
        prism_set_error(err, PRISM_ERR_RANGE, path, 0, 0,
                        "expected a texture of at most %d x %d and %zu texels that its %zu bytes can hold, found "
                        "%d x %d", TEXTURE_MAX_SIDE, TEXTURE_MAX_SIDE, TEXTURE_MAX_TEXELS, size, w, h);
        return -1;
    }
    int is16 = stbi_is_16_bit_from_memory(file, (int)size);
    void *data = is16 ? (void *)stbi_load_16_from_memory(file, (int)size, &w, &h, &comp, 3)
                      : (void *)stbi_load_from_memory(file, (int)size, &w, &h, &comp, 3);
    free(file);
    if (!data)
        return tex_error(err, PRISM_ERR_IO, path, "cannot decode image: %s", stb_reason());
    size_t n = (size_t)w * (size_t)h * 3;
    float *texels = malloc(n * sizeof *texels);
    if (!texels) {
        stbi_image_free(data);
        prism_set_error(err, PRISM_ERR_NOMEM, path, 0, 0, "out of memory for a %d x %d texture", w, h);
        return -1;
    }
    if (is16) {
        const uint16_t *d = data;
        for (size_t i = 0; i < n; i++)
            texels[i] = (float)(d[i] / 65535.0);
    } else {
        const unsigned char *d = data;
        for (size_t i = 0; i < n; i++)
            texels[i] = (float)(d[i] / 255.0);
    }
    stbi_image_free(data);
    texture t;
    memset(&t, 0, sizeof t);
    t.kind = TEX_IMAGE;
    t.width = w;
    t.height = h;
    t.texels = texels; /* stb gives the top row first for both formats */
    int id = scene_add_texture(s, &t);
    if (id < 0) {
        free(texels);
        prism_set_error(err, PRISM_ERR_NOMEM, path, 0, 0, "out of memory adding a texture");
    }
    return id;
}

void texture_cache_init(texture_cache *c) { memset(c, 0, sizeof *c); }

void texture_cache_free(texture_cache *c)
{
    for (size_t i = 0; i < c->n; i++)
        free(c->paths[i]);
    free(c->paths);
    free(c->ids);
    memset(c, 0, sizeof *c);
}

int texture_cache_load(texture_cache *c, scene *s, const char *path, prism_error *err)
{
    for (size_t i = 0; i < c->n; i++)
        if (strcmp(c->paths[i], path) == 0)
            return c->ids[i];
    if (c->n == c->cap) {
        size_t ncap = c->cap ? 2 * c->cap : 8;
        char **np = realloc(c->paths, ncap * sizeof *np);
        if (!np)
            goto nomem;
        c->paths = np;
        int *ni = realloc(c->ids, ncap * sizeof *ni);
        if (!ni)
            goto nomem;
        c->ids = ni;
        c->cap = ncap;
    }
    char *copy = strdup(path);
    if (!copy)
        goto nomem;
    int id = texture_load(s, path, err);
    if (id < 0) {
        free(copy);
        return -1;
    }
    c->paths[c->n] = copy;
    c->ids[c->n] = id;
    c->n++;
    return id;
nomem:
    prism_set_error(err, PRISM_ERR_NOMEM, path, 0, 0, "out of memory in the texture cache");
    return -1;
}
