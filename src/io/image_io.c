/* image_io.c - writing frames (binary PPM, PFM; PNG, OpenEXR and JPEG in
 * image_png.c, image_exr.c and image_jpeg.c) and reading PFM back. Every
 * write to a path goes to a temporary file in the target's directory and is
 * renamed into place, so a failed or interrupted write never leaves a
 * truncated image. Encoding from linear radiance to 8 bits is here too. */
#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#ifdef __x86_64__
#include <immintrin.h>
#endif

#include "../base/big_malloc.h"
#include "../base/error.h"
#include "image_io.h"

/* Frames of a megabyte or more are mapped on 2 MiB pages (big_map: zero,
 * like calloc): the renderer's threads first touch every pixel, and one
 * fault per 4 KiB page cost more than the render of a small course scene
 * spends on it (docs/performance.md, "Course scenes: many meshes"). The size
 * is rounded up to whole huge pages so the last one is huge too. */
#define IMAGE_MAP_MIN ((size_t)1 << 20)
#define IMAGE_MAP_UNIT ((size_t)2 << 20)

static size_t image_bytes(const prism_image *img) { return (size_t)img->width * (size_t)img->height * 3 * sizeof(float); }

static size_t image_map_bytes(size_t bytes) { return (bytes + IMAGE_MAP_UNIT - 1) / IMAGE_MAP_UNIT * IMAGE_MAP_UNIT; }

prism_image *prism_image_create(int width, int height)
{
    if (width <= 0 || height <= 0 || (size_t)width > SIZE_MAX / 3 / sizeof(float) / (size_t)height)
        return NULL;
    prism_image *img = malloc(sizeof *img);
    if (!img)
        return NULL;
    img->width = width;
    img->height = height;
    size_t bytes = image_bytes(img);
    if (bytes >= IMAGE_MAP_MIN && bytes <= SIZE_MAX - IMAGE_MAP_UNIT)
        img->pixels = big_map(image_map_bytes(bytes));
    else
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
    size_t bytes = image_bytes(img);
    if (bytes >= IMAGE_MAP_MIN && bytes <= SIZE_MAX - IMAGE_MAP_UNIT)
        big_map_free(img->pixels, image_map_bytes(bytes));
    else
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
/* threshold[256] is infinity and the buckets have 3 bytes to spare: the
 * AVX2 lookup reads 4 bytes at a bucket and the threshold past code 255. */
static float srgb_threshold[257];
static unsigned char srgb_bucket[(SRGB_ONE_BITS >> SRGB_BUCKET_SHIFT) + 1 + 3];
static bool srgb_avx2; /* the CPU has AVX2: rows are looked up 8 values at a time */
static pthread_once_t srgb_once = PTHREAD_ONCE_INIT;

static float float_of_bits(uint32_t b)
{
    float f;
    memcpy(&f, &b, 4);
    return f;
}

static unsigned char code_of_bits(uint32_t b) { return image_srgb_byte_exact(float_of_bits(b)); }

/* The least float bits in [0, SRGB_ONE_BITS] whose exact code is >= k (1 <=
 * k <= 255; code(0) = 0 < k <= 255 = code(1)): a bracket around the inverse
 * curve's value, widened by doubling steps until it holds, then bisection;
 * the same answer as bisecting all of [0, 1], with ~6 pow calls, not 30. */
static uint32_t srgb_least_bits(int k)
{
    double s = (k - 0.5) / 255, c = s <= 0.04045 ? s / 12.92 : pow((s + 0.055) / 1.055, 2.4);
    float g = (float)c;
    uint32_t guess;
    memcpy(&guess, &g, 4);
    if (guess > SRGB_ONE_BITS)
        guess = SRGB_ONE_BITS;
    uint32_t lo = guess, hi = guess; /* until code(lo) < k <= code(hi) */
    for (uint32_t step = 1; lo > 0 && code_of_bits(lo) >= k; step *= 2)
        lo = lo > step ? lo - step : 0;
    for (uint32_t step = 1; hi < SRGB_ONE_BITS && code_of_bits(hi) < k; step *= 2)
        hi = SRGB_ONE_BITS - hi > step ? hi + step : SRGB_ONE_BITS;
    while (hi - lo > 1) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (code_of_bits(mid) >= k)
            hi = mid;
        else
            lo = mid;
    }
    return hi;
}

static void srgb_table_init(void)
{
    srgb_threshold[0] = 0;
    for (int k = 1; k < 256; k++)
        srgb_threshold[k] = float_of_bits(srgb_least_bits(k));
    int k = 0;
    for (uint32_t i = 0; i <= SRGB_ONE_BITS >> SRGB_BUCKET_SHIFT; i++) {
        float start = float_of_bits(i << SRGB_BUCKET_SHIFT);
        while (k < 255 && start >= srgb_threshold[k + 1])
            k++;
        srgb_bucket[i] = (unsigned char)k;
    }
    srgb_threshold[256] = INFINITY;
#ifdef __x86_64__
    srgb_avx2 = __builtin_cpu_supports("avx2");
#endif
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

/* srgb_code of n values, 8 at a time: a lane outside (0, 1) is 255 from 1
 * up, else 0 (NaN too); inside, its bucket's code, then steps up while it
 * is at or above the next threshold, all lanes together (a step is rare:
 * a bucket spans little more than a code). The same bytes as srgb_code. */
#ifdef __x86_64__
__attribute__((target("avx2"))) static void srgb_row_avx2(const float *src, int n, unsigned char *row)
{
    const __m256i zero = _mm256_setzero_si256(), one_bits = _mm256_set1_epi32((int)SRGB_ONE_BITS);
    const __m256i byte = _mm256_set1_epi32(0xff), c255 = _mm256_set1_epi32(255);
    const __m256 one = _mm256_set1_ps(1);
    int i = 0;
    for (; i + 8 <= n; i += 8) {
        __m256 c = _mm256_loadu_ps(src + i);
        __m256i bits = _mm256_castps_si256(c);
        /* positive floats order as their bits, as signed integers too */
        __m256i inside = _mm256_and_si256(_mm256_cmpgt_epi32(bits, zero), _mm256_cmpgt_epi32(one_bits, bits));
        __m256i idx = _mm256_srli_epi32(_mm256_and_si256(bits, inside), SRGB_BUCKET_SHIFT);
        __m256i k = _mm256_and_si256(_mm256_i32gather_epi32((const int *)(const void *)srgb_bucket, idx, 1), byte);
        for (;;) {
            __m256 next = _mm256_i32gather_ps(srgb_threshold + 1, k, 4);
            __m256i up = _mm256_and_si256(_mm256_castps_si256(_mm256_cmp_ps(c, next, _CMP_GE_OQ)), inside);
            if (_mm256_testz_si256(up, up))
                break;
            k = _mm256_sub_epi32(k, up);
        }
        __m256i high = _mm256_and_si256(_mm256_castps_si256(_mm256_cmp_ps(c, one, _CMP_GE_OQ)), c255);
        k = _mm256_blendv_epi8(high, k, inside);
        __m128i w = _mm_packus_epi32(_mm256_castsi256_si128(k), _mm256_extracti128_si256(k, 1));
        _mm_storel_epi64((__m128i *)(void *)(row + i), _mm_packus_epi16(w, w));
    }
    for (; i < n; i++)
        row[i] = srgb_code(src[i]);
}
#endif

/* A row of width pixels as 8-bit RGB: sRGB codes, or with compat the
 * course renderer's clamp to [0,1] and floor(255 c), no transfer curve. */
void image_encode_floats(const float *src, int width, int compat, unsigned char *row)
{
    int n = width * 3;
    if (compat) {
        int i = 0;
#if defined(__SSE2__)
        /* The same doubles as below, two at a time: max(x, 0) gives 0 for NaN
         * (MAXPD returns its second operand), 255 v is exact in a double and
         * CVTTPD2DQ truncates as the cast does. */
        const __m128d zero = _mm_setzero_pd(), one = _mm_set1_pd(1), k255 = _mm_set1_pd(255);
        for (; i + 16 <= n; i += 16) {
            __m128i q[4];
            for (int j = 0; j < 4; j++) {
                __m128 x = _mm_loadu_ps(src + i + 4 * j);
                __m128d lo = _mm_cvtps_pd(x), hi = _mm_cvtps_pd(_mm_movehl_ps(x, x));
                lo = _mm_mul_pd(_mm_min_pd(_mm_max_pd(lo, zero), one), k255);
                hi = _mm_mul_pd(_mm_min_pd(_mm_max_pd(hi, zero), one), k255);
                q[j] = _mm_unpacklo_epi64(_mm_cvttpd_epi32(lo), _mm_cvttpd_epi32(hi));
            }
            __m128i w = _mm_packus_epi16(_mm_packs_epi32(q[0], q[1]), _mm_packs_epi32(q[2], q[3]));
            _mm_storeu_si128((__m128i *)(row + i), w);
        }
#endif
        for (; i < n; i++) {
            double v = src[i] > 0 ? (src[i] < 1 ? src[i] : 1) : 0;
            row[i] = (unsigned char)(255 * v);
        }
        return;
    }
    pthread_once(&srgb_once, srgb_table_init);
#ifdef __x86_64__
    if (srgb_avx2) {
        srgb_row_avx2(src, n, row);
        return;
    }
#endif
    for (int i = 0; i < n; i++)
        row[i] = srgb_code(src[i]);
}

static void encode_row(const prism_image *img, int y, int compat, unsigned char *row)
{
    image_encode_floats(img->pixels + (size_t)y * img->width * 3, img->width, compat, row);
}

void image_encode_row(const prism_image *img, int y, int compat, unsigned char *row) { encode_row(img, y, compat, row); }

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

/* Where a write stands: the first failing write's errno, kept before any
 * later call can overwrite errno (image_io.h). */
typedef image_sink sink;

static void sink_write(sink *k, const void *data, size_t n)
{
    if (k->failed_errno || n == 0)
        return;
    errno = 0;
    if (fwrite(data, 1, n, k->fp) != n)
        k->failed_errno = errno ? errno : EIO;
}

void image_sink_write(image_sink *k, const void *data, size_t n) { sink_write(k, data, n); }

static void sink_printf(sink *k, const char *fmt, int a, int b)
{
    char buf[64];
    int n = snprintf(buf, sizeof buf, fmt, a, b);
    sink_write(k, buf, (size_t)n);
}

static prism_status write_ppm(sink *k, const prism_image *img, int compat, prism_error *err, const char *path)
{
    unsigned char *row = malloc((size_t)img->width * 3);
    if (!row)
        return prism_set_error(err, PRISM_ERR_NOMEM, path, 0, 0, "out of memory encoding PPM");
    sink_printf(k, "P6\n%d %d\n255\n", img->width, img->height);
    for (int y = 0; y < img->height && !k->failed_errno; y++) {
        encode_row(img, y, compat, row);
        sink_write(k, row, (size_t)img->width * 3);
    }
    free(row);
    return PRISM_OK;
}

/* PFM: "PF", size, scale (negative = little endian), rows bottom to top. */
static prism_status write_pfm(sink *k, const prism_image *img)
{
    sink_printf(k, "PF\n%d %d\n-1.0\n", img->width, img->height);
    for (int y = img->height - 1; y >= 0 && !k->failed_errno; y--)
        sink_write(k, img->pixels + (size_t)y * img->width * 3, sizeof(float) * (size_t)img->width * 3);
    return PRISM_OK;
}

static const char *const format_names[] = {"png", "ppm", "pfm", "exr", "jpeg"};
enum { N_FORMATS = sizeof format_names / sizeof format_names[0] };

int prism_image_format_from_name(const char *path_or_name)
{
    if (!path_or_name)
        return -1;
    const char *ext = strchr(path_or_name, '.') || strchr(path_or_name, '/') ? extension(path_or_name) : path_or_name;
    for (int f = 0; f < N_FORMATS; f++)
        if (ext_is(ext, format_names[f]))
            return f;
    return ext_is(ext, "jpg") ? PRISM_FORMAT_JPEG : -1;
}

const char *prism_image_format_name(int format)
{
    return format >= 0 && format < N_FORMATS ? format_names[format] : "unknown";
}

int prism_image_format_known(const char *path) { return prism_image_format_from_name(path) >= 0; }

void prism_image_write_options_default(prism_image_write_options *wo)
{
    memset(wo, 0, sizeof *wo);
    wo->format = -1;
}

typedef struct {
    const prism_image *img;
    const prism_image_write_options *wo;
} image_encoding;

/* The image in wo->format (checked by the callers). */
static prism_status encode_image(image_sink *k, void *ctx, const char *name, prism_error *err)
{
    const image_encoding *c = ctx;
    const prism_image *img = c->img;
    const prism_image_write_options *wo = c->wo;
    switch (wo->format) {
    case PRISM_FORMAT_PNG: return image_write_png(k, img, wo->compat_quantize, wo->n_threads, name, err);
    case PRISM_FORMAT_PPM: return write_ppm(k, img, wo->compat_quantize, err, name);
    case PRISM_FORMAT_PFM: return write_pfm(k, img);
    case PRISM_FORMAT_EXR: return image_write_exr(k, img, wo->exr_float, name, err);
    default: return image_write_jpeg(k, img, wo->compat_quantize, wo->jpeg_quality ? wo->jpeg_quality : 90, name, err);
    }
}

prism_status image_encode_stream(FILE *fp, const char *name, image_encode_fn fn, void *ctx, prism_error *err)
{
    sink k = {fp, 0};
    prism_status st = fn(&k, ctx, name, err);
    if (st == PRISM_OK && !k.failed_errno && fflush(fp) != 0)
        k.failed_errno = errno ? errno : EIO;
    if (st == PRISM_OK && k.failed_errno)
        st = prism_set_error(err, PRISM_ERR_IO, name, 0, 0, "cannot write: %s", strerror(k.failed_errno));
    return st;
}

prism_status image_encode_file(const char *path, image_encode_fn fn, void *ctx, prism_error *err)
{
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
    prism_status st = image_encode_stream(fp, path, fn, ctx, err);
    if (fclose(fp) != 0 && st == PRISM_OK)
        st = prism_set_error(err, PRISM_ERR_IO, path, 0, 0, "cannot write: %s", strerror(errno));
    if (st == PRISM_OK && rename(tmp, path) != 0)
        st = prism_set_error(err, PRISM_ERR_IO, path, 0, 0, "cannot rename into place: %s", strerror(errno));
    if (st != PRISM_OK)
        remove(tmp);
    free(tmp);
    return st;
}

prism_status image_write_options_check(const prism_image_write_options *wo, const char *name, prism_error *err)
{
    if (wo->format < 0 || wo->format >= N_FORMATS)
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, name, 0, 0, "unknown image format %d", wo->format);
    if (wo->jpeg_quality < 0 || wo->jpeg_quality > 100)
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, name, 0, 0, "JPEG quality %d is outside 1..100",
                               wo->jpeg_quality);
    return PRISM_OK;
}

prism_status image_write_options_for(const char *path, const prism_image_write_options *wo,
                                     prism_image_write_options *out, prism_error *err)
{
    *out = *wo;
    if (out->format < 0)
        out->format = prism_image_format_from_name(path);
    if (out->format < 0 || out->format >= N_FORMATS)
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, path, 0, 0,
                               "unknown image format '.%s' (use .png, .ppm, .pfm, .exr or .jpg)", extension(path));
    return PRISM_OK;
}

prism_status prism_image_write_stream(const prism_image *img, FILE *fp, const char *name,
                                      const prism_image_write_options *wo, prism_error *err)
{
    if (!img || !fp || !wo)
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, name, 0, 0, "prism_image_write_stream: NULL argument");
    if (!name)
        name = "(stream)";
    prism_status st = image_write_options_check(wo, name, err);
    if (st != PRISM_OK)
        return st;
    image_encoding c = {img, wo};
    return image_encode_stream(fp, name, encode_image, &c, err);
}

prism_status prism_image_write_with(const prism_image *img, const char *path, const prism_image_write_options *wo,
                                    prism_error *err)
{
    if (!img || !path || !wo)
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, path, 0, 0, "prism_image_write_with: NULL argument");
    prism_image_write_options o;
    prism_status st = image_write_options_for(path, wo, &o, err);
    if (st == PRISM_OK)
        st = image_write_options_check(&o, path, err);
    if (st != PRISM_OK)
        return st;
    image_encoding c = {img, &o};
    return image_encode_file(path, encode_image, &c, err);
}

prism_status prism_image_write(const prism_image *img, const char *path, int compat, prism_error *err)
{
    prism_image_write_options wo;
    prism_image_write_options_default(&wo);
    wo.compat_quantize = compat;
    return prism_image_write_with(img, path, &wo, err);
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
                prism_image_free(img);
        }
    }
    fclose(fp);
    return st;
}
