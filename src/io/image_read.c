/* image_read.c - decoding PNG (8 and 16 bit) and BMP files into float RGB
 * through stb_image, which is compiled here and only here, with static
 * linkage so that no other module's copy can clash. The container is checked
 * first for what stb would trust blindly (chunk lengths, pixel data the file
 * must hold, sizes its bytes cannot encode). The writers are in image_io.c
 * (and image_png.c, image_exr.c, image_jpeg.c). */
#include "image_read.h"

#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../base/error.h"
#include "../base/file_read.h"

#define STBI_MAX_DIMENSIONS IMAGE_MAX_SIDE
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

/* Limits against hostile files: the file size, the texel count (12 bytes of
 * floats each: 64 Mi texels = 768 MiB), and the texels a file of its size can
 * hold at all (1-bit pixels deflated at zlib's best ratio, 1032:1, give 8256
 * per byte; an uncompressed BMP holds far fewer). */
#define IMAGE_MAX_FILE_BYTES (1 << 30)
#define IMAGE_MAX_TEXELS ((size_t)1 << 26)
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

/* Records an error about the image file path and returns its code. */
static prism_status image_error(prism_error *err, prism_status code, const char *path, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
static prism_status image_error(prism_error *err, prism_status code, const char *path, const char *fmt, ...)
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
 * *w, *h from the header when it knows the format; PRISM_OK when it looks
 * fine, else the error with *err filled. */
static prism_status check_container(const char *path, unsigned char *d, size_t *size, int *w, int *h, prism_error *err)
{
    static const unsigned char png_sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    size_t n = *size;
    *w = *h = 0;
    if (n >= 8 && memcmp(d, png_sig, 8) == 0) {
        size_t at = 8;
        while (at < n) {
            if (n - at < 12)
                return image_error(err, PRISM_ERR_PARSE, path,
                                 "PNG chunk at byte offset %zu is cut short by the end of the file", at);
            uint32_t len = be32(d + at);
            if (len > n - at - 12)
                return image_error(err, PRISM_ERR_PARSE, path,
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
        if ((compression == 0 || compression == 3) && bpp >= 1 && bpp <= 32 && bw > 0 && bw <= IMAGE_MAX_SIDE &&
            bh <= IMAGE_MAX_SIDE) {
            uint64_t need = (uint64_t)offset + (((uint64_t)bw * bpp + 31) / 32) * 4 * (uint64_t)bh;
            if (need > n)
                return image_error(err, PRISM_ERR_PARSE, path,
                                 "BMP pixel data of %lld x %lld at %u bits needs the file to reach byte offset "
                                       "%llu, but it ends at byte offset %zu",
                                       (long long)bw, (long long)bh, bpp, (unsigned long long)need, n);
        }
    }
    return PRISM_OK;
}

prism_status image_read_rgb(const char *path, memory_budget *budget, int *width, int *height, float **texels_out,
                            prism_error *err)
{
    *width = *height = 0;
    *texels_out = NULL;
    char *text = NULL;
    size_t size = 0;
    prism_status st = read_regular_file(path, "texture", IMAGE_MAX_FILE_BYTES, &text, &size, err);
    if (st != PRISM_OK)
        return st;
    unsigned char *file = (unsigned char *)text;
    int w = 0, h = 0, comp = 0;
    st = check_container(path, file, &size, &w, &h, err);
    if (st != PRISM_OK) {
        free(file);
        return st;
    }
    /* The header's own dimensions, checked before stb (which calls anything
     * above STBI_MAX_DIMENSIONS an unknown image). */
    if (w > IMAGE_MAX_SIDE || h > IMAGE_MAX_SIDE) {
        free(file);
        return prism_set_error(err, PRISM_ERR_RANGE, path, 0, 0,
                        "expected a texture of at most %d x %d texels, found %d x %d", IMAGE_MAX_SIDE,
                        IMAGE_MAX_SIDE, w, h);
    }
    if (!stbi_info_from_memory(file, (int)size, &w, &h, &comp)) {
        free(file);
        return image_error(err, PRISM_ERR_IO, path, "expected a PNG or BMP image, found %s", stb_reason());
    }
    if (w <= 0 || h <= 0 || w > IMAGE_MAX_SIDE || h > IMAGE_MAX_SIDE ||
        (size_t)w * (size_t)h > IMAGE_MAX_TEXELS || (double)w * h > (double)TEXELS_PER_FILE_BYTE * (double)size) {
        free(file);
        return prism_set_error(err, PRISM_ERR_RANGE, path, 0, 0,
                        "expected a texture of at most %d x %d and %zu texels that its %zu bytes can hold, found "
                        "%d x %d", IMAGE_MAX_SIDE, IMAGE_MAX_SIDE, IMAGE_MAX_TEXELS, size, w, h);
    }
    size_t bytes = (size_t)w * (size_t)h * 3 * sizeof(float);
    char what[64];
    snprintf(what, sizeof what, "a %d x %d texture", w, h);
    if ((st = memory_budget_take(budget, bytes, path, what, err)) != PRISM_OK) {
        free(file);
        return st;
    }
    int is16 = stbi_is_16_bit_from_memory(file, (int)size);
    void *data = is16 ? (void *)stbi_load_16_from_memory(file, (int)size, &w, &h, &comp, 3)
                      : (void *)stbi_load_from_memory(file, (int)size, &w, &h, &comp, 3);
    free(file);
    if (!data) {
        memory_budget_give(budget, bytes);
        return image_error(err, PRISM_ERR_IO, path, "cannot decode image: %s", stb_reason());
    }
    size_t n = (size_t)w * (size_t)h * 3;
    float *texels = malloc(n * sizeof *texels);
    if (!texels) {
        stbi_image_free(data);
        memory_budget_give(budget, bytes);
        return prism_set_error(err, PRISM_ERR_NOMEM, path, 0, 0, "out of memory for a %d x %d texture", w, h);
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
    *width = w;
    *height = h;
    *texels_out = texels; /* stb gives the top row first for both formats */
    return PRISM_OK;
}
