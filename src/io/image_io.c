/* image_io.c - writing frames (PNG via libpng, binary PPM, PFM) and reading
 * PFM back. Every write goes to a temporary file in the target's directory
 * and is renamed into place, so a failed or interrupted write never leaves a
 * truncated image. Encoding from linear radiance to 8 bits is here too. */
#include <errno.h>
#include <math.h>
#include <png.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../base/error.h"
#include "image_io.h"

prism_image *prism_image_create(int width, int height)
{
    if (width <= 0 || height <= 0 || (size_t)width > SIZE_MAX / 3 / sizeof(float) / (size_t)height)
        return NULL;
    prism_image *img = malloc(sizeof *img);
    if (!img)
        return NULL;
    img->width = width;
    img->height = height;
    img->pixels = calloc((size_t)width * height * 3, sizeof(float));
    if (!img->pixels) {
        free(img);
        return NULL;
    }
    return img;
}

void prism_image_free(prism_image *img)
{
    if (!img)
        return;
    free(img->pixels);
    free(img);
}

/* IEC 61966-2-1 sRGB transfer function. */
static double srgb_encode(double c)
{
    if (!(c > 0))
        return 0; /* also maps NaN to black */
    if (c >= 1)
        return 1;
    return c <= 0.0031308 ? 12.92 * c : 1.055 * pow(c, 1 / 2.4) - 0.055;
}

/* The 8-bit sRGB code of linear c: round(255 srgb(c)), the reference
 * definition, which costs a pow per channel. */
unsigned char image_srgb_byte_exact(float c) { return (unsigned char)floor(255 * srgb_encode(c) + 0.5); }

/* The same codes from tables: threshold[k] is the least float whose exact
 * code is >= k, found by bisection on float bit patterns (positive floats
 * order like their bits); bucket[] holds the code at the start of each run
 * of 2^15 floats (1/256 of an octave), from which a lookup steps up at most
 * a code or two. So the answer equals image_srgb_byte_exact for every float
 * (tests/io). A 1280x960 frame: 3.7M pow calls, ~50 ms serial after the
 * render threads are done, become a load and a compare each. */
#define SRGB_BUCKET_SHIFT 15
#define SRGB_ONE_BITS 0x3f800000u /* 1.0f */
static float srgb_threshold[256];
static unsigned char srgb_bucket[(SRGB_ONE_BITS >> SRGB_BUCKET_SHIFT) + 1];
static pthread_once_t srgb_once = PTHREAD_ONCE_INIT;

static float float_of_bits(uint32_t b)
{
    float f;
    memcpy(&f, &b, 4);
    return f;
}

static void srgb_table_init(void)
{
    srgb_threshold[0] = 0;
    for (int k = 1; k < 256; k++) {
        uint32_t lo = 0, hi = SRGB_ONE_BITS; /* code(0) = 0 < k <= 255 = code(1) */
        while (lo < hi) {
            uint32_t mid = lo + (hi - lo) / 2;
            if (image_srgb_byte_exact(float_of_bits(mid)) >= k)
                hi = mid;
            else
                lo = mid + 1;
        }
        srgb_threshold[k] = float_of_bits(lo);
    }
    int k = 0;
    for (uint32_t i = 0; i <= SRGB_ONE_BITS >> SRGB_BUCKET_SHIFT; i++) {
        float start = float_of_bits(i << SRGB_BUCKET_SHIFT);
        while (k < 255 && start >= srgb_threshold[k + 1])
            k++;
        srgb_bucket[i] = (unsigned char)k;
    }
}

/* The table lookup; the tables must be initialized (srgb_once). */
static unsigned char srgb_code(float c)
{
    if (!(c > 0))
        return 0; /* NaN too */
    if (c >= 1)
        return 255;
    uint32_t bits;
    memcpy(&bits, &c, 4);
    int k = srgb_bucket[bits >> SRGB_BUCKET_SHIFT];
    while (k < 255 && c >= srgb_threshold[k + 1])
        k++;
    return (unsigned char)k;
}

unsigned char image_srgb_byte(float c)
{
    pthread_once(&srgb_once, srgb_table_init);
    return srgb_code(c);
}

/* Row y of img as 8-bit RGB: sRGB codes, or with compat the course
 * renderer's clamp to [0,1] and floor(255 c), no transfer curve. */
static void encode_row(const prism_image *img, int y, int compat, unsigned char *row)
{
    const float *src = img->pixels + (size_t)y * img->width * 3;
    int n = img->width * 3;
    if (compat) {
        for (int i = 0; i < n; i++) {
            double v = src[i] > 0 ? (src[i] < 1 ? src[i] : 1) : 0;
            row[i] = (unsigned char)(255 * v);
        }
        return;
    }
    pthread_once(&srgb_once, srgb_table_init);
    for (int i = 0; i < n; i++)
        row[i] = srgb_code(src[i]);
}

static const char *extension(const char *path)
{
    const char *dot = strrchr(path, '.');
    const char *slash = strrchr(path, '/');
    return dot && (!slash || dot > slash) ? dot + 1 : "";
}

static int ext_is(const char *ext, const char *want)
{
    for (; *ext && *want; ext++, want++)
        if ((*ext | 0x20) != *want)
            return 0;
    return !*ext && !*want;
}

static prism_status write_png(FILE *fp, const prism_image *img, int compat, prism_error *err, const char *path)
{
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    png_infop info = png ? png_create_info_struct(png) : NULL;
    unsigned char *row = malloc((size_t)img->width * 3);
    if (!png || !info || !row) {
        png_destroy_write_struct(&png, &info);
        free(row);
        return prism_set_error(err, PRISM_ERR_NOMEM, path, 0, 0, "out of memory encoding PNG");
    }
    /* libpng reports errors by longjmp; everything it can fail on is behind this. */
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        free(row);
        return prism_set_error(err, PRISM_ERR_IO, path, 0, 0, "PNG encoding failed");
    }
    png_init_io(png, fp);
    png_set_IHDR(png, info, (png_uint_32)img->width, (png_uint_32)img->height, 8, PNG_COLOR_TYPE_RGB,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    if (!compat)
        png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
    /* zlib level 3 with the Sub filter: a third of the default's time (the
     * encoder runs alone after the render threads) for 4-17% larger files
     * (dragon 1280x960: 73 -> 42 ms, 178 -> 189 KB). */
    png_set_compression_level(png, 3);
    png_set_filter(png, 0, PNG_FILTER_SUB);
    png_write_info(png, info);
    for (int y = 0; y < img->height; y++) {
        encode_row(img, y, compat, row);
        png_write_row(png, row);
    }
    png_write_end(png, NULL);
    png_destroy_write_struct(&png, &info);
    free(row);
    return PRISM_OK;
}

static prism_status write_ppm(FILE *fp, const prism_image *img, int compat, prism_error *err, const char *path)
{
    unsigned char *row = malloc((size_t)img->width * 3);
    if (!row)
        return prism_set_error(err, PRISM_ERR_NOMEM, path, 0, 0, "out of memory encoding PPM");
    fprintf(fp, "P6\n%d %d\n255\n", img->width, img->height);
    for (int y = 0; y < img->height; y++) {
        encode_row(img, y, compat, row);
        fwrite(row, 1, (size_t)img->width * 3, fp);
    }
    free(row);
    return PRISM_OK;
}

/* PFM: "PF", size, scale (negative = little endian), rows bottom to top. */
static prism_status write_pfm(FILE *fp, const prism_image *img)
{
    fprintf(fp, "PF\n%d %d\n-1.0\n", img->width, img->height);
    for (int y = img->height - 1; y >= 0; y--)
        fwrite(img->pixels + (size_t)y * img->width * 3, sizeof(float), (size_t)img->width * 3, fp);
    return PRISM_OK;
}

static int format_of(const char *path)
{
    const char *ext = extension(path);
    return ext_is(ext, "png") ? 0 : ext_is(ext, "ppm") ? 1 : ext_is(ext, "pfm") ? 2 : -1;
}

int prism_image_format_known(const char *path) { return format_of(path) >= 0; }

prism_status prism_image_write(const prism_image *img, const char *path, int compat, prism_error *err)
{
    const char *ext = extension(path);
    int kind = format_of(path);
    if (kind < 0)
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, path, 0, 0,
                               "unknown image format '.%s' (use .png, .ppm or .pfm)", ext);
    size_t n = strlen(path) + 32;
    char *tmp = malloc(n);
    if (!tmp)
        return prism_set_error(err, PRISM_ERR_NOMEM, path, 0, 0, "out of memory");
    snprintf(tmp, n, "%s.tmp%ld", path, (long)getpid());
    FILE *fp = fopen(tmp, "wb");
    if (!fp) {
        prism_status st = prism_set_error(err, PRISM_ERR_IO, path, 0, 0, "cannot write: %s", strerror(errno));
        free(tmp);
        return st;
    }
    prism_status st = kind == 0   ? write_png(fp, img, compat, err, path)
                      : kind == 1 ? write_ppm(fp, img, compat, err, path)
                                  : write_pfm(fp, img);
    if (ferror(fp) && st == PRISM_OK)
        st = prism_set_error(err, PRISM_ERR_IO, path, 0, 0, "write failed: %s", strerror(errno));
    if (fclose(fp) != 0 && st == PRISM_OK)
        st = prism_set_error(err, PRISM_ERR_IO, path, 0, 0, "write failed: %s", strerror(errno));
    if (st == PRISM_OK && rename(tmp, path) != 0)
        st = prism_set_error(err, PRISM_ERR_IO, path, 0, 0, "cannot rename into place: %s", strerror(errno));
    if (st != PRISM_OK)
        remove(tmp);
    free(tmp);
    return st;
}

prism_status prism_image_read_pfm(const char *path, prism_image **out, prism_error *err)
{
    *out = NULL;
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return prism_set_error(err, PRISM_ERR_IO, path, 0, 0, "cannot open: %s", strerror(errno));
    char magic[3] = {0};
    int w = 0, h = 0;
    double scale = 0;
    prism_status st = PRISM_OK;
    if (fscanf(fp, "%2s %d %d %lf", magic, &w, &h, &scale) != 4 || strcmp(magic, "PF") != 0 || fgetc(fp) == EOF) {
        st = prism_set_error(err, PRISM_ERR_PARSE, path, 1, 1, "expected a colour PFM header 'PF W H scale'");
    } else if (w <= 0 || h <= 0 || w > 65536 || h > 65536 || !(scale < 0)) {
        st = prism_set_error(err, PRISM_ERR_RANGE, path, 1, 1,
                             "unsupported PFM: %dx%d, scale %g (little-endian, 1..65536 pixels wide/high)", w, h,
                             scale);
    } else {
        prism_image *img = prism_image_create(w, h);
        if (!img) {
            st = prism_set_error(err, PRISM_ERR_NOMEM, path, 0, 0, "out of memory");
        } else {
            for (int y = h - 1; y >= 0 && st == PRISM_OK; y--)
                if (fread(img->pixels + (size_t)y * w * 3, sizeof(float), (size_t)w * 3, fp) != (size_t)w * 3)
                    st = prism_set_error(err, PRISM_ERR_PARSE, path, 0, 0, "file ends before %dx%d pixels", w, h);
            if (st == PRISM_OK)
                *out = img;
            else
                free(img->pixels), free(img);
        }
    }
    fclose(fp);
    return st;
}
