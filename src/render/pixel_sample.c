/* pixel_sample.c - one pixel sample as prism_render takes it (pixel_sample.h). */
#include "pixel_sample.h"

#include <float.h>
#include <math.h>
#include <pthread.h>
#include <string.h>
#ifdef __x86_64__
#include <immintrin.h>
#endif

#include "../base/error.h"
#include "environment.h"
#include "sampler.h"
#include "scene_packet_lanes.h"
#include "scene_trace_packet.h"
#include "whitted_lanes.h"

prism_status render_options_check(const scene *s, const prism_render_options *opt, prism_error *err)
{
    if (opt->width <= 0 || opt->height <= 0 || opt->width > 65536 || opt->height > 65536)
        return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0, "image size %dx%d is outside 1..65536",
                               opt->width, opt->height);
    if ((double)opt->width * opt->height > (double)(1 << 28))
        return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0,
                               "image of %dx%d pixels is over the limit of 2^28 pixels (3 GiB of film)", opt->width,
                               opt->height);
    if (opt->spp < 1 || opt->spp > 65536)
        return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0, "samples per pixel %d outside 1..65536", opt->spp);
    if (opt->max_depth < 0 || opt->max_depth > 64)
        return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0, "depth %d outside 0..64", opt->max_depth);
    if (opt->light_samples < 0 || opt->light_samples > LIGHT_SAMPLES_MAX)
        return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0, "light samples %d outside 1..%d", opt->light_samples,
                               LIGHT_SAMPLES_MAX);
    if (opt->n_wavelengths < 1 || opt->n_wavelengths > 64)
        return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0, "wavelengths %d outside 1..64", opt->n_wavelengths);
    if (!s->accel)
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, NULL, 0, 0, "scene was not prepared");
    return PRISM_OK;
}

int pixel_strata(const prism_render_options *opt)
{
    return opt->compat ? 1 : (int)fmax(1, floor(sqrt((double)opt->spp) + 0.5));
}

int prism_pixel_sample_count(const prism_render_options *opt)
{
    int n = pixel_strata(opt);
    return n * n;
}

/* sample_key(k, dim) of the first samples, the same for every pixel:
 * computed once per process. */
enum { KEYED_SAMPLES = 256, KEYED_DIMS = 3 };
static uint64_t sample_keys[KEYED_SAMPLES][KEYED_DIMS];
static pthread_once_t sample_keys_once = PTHREAD_ONCE_INIT;

static void sample_keys_init(void)
{
    for (uint32_t k = 0; k < KEYED_SAMPLES; k++)
        for (uint32_t d = 0; d < KEYED_DIMS; d++)
            sample_keys[k][d] = sample_key(k, d);
}

static uint64_t key_of(int k, int dim)
{
    return k < KEYED_SAMPLES ? sample_keys[k][dim] : sample_key((uint32_t)k, (uint32_t)dim);
}

/* Does anything of this render read the per-sample wavelength jitter? The
 * spectral bundles (--spectral, dispersive materials) and the rain do. */
static bool reads_lambda_jitter(const scene *s, const prism_render_options *opt)
{
    if (opt->spectral || s->n_media)
        return true;
    for (size_t i = 0; i < s->n_materials; i++)
        if (s->materials[i].disp.kind != DISPERSION_NONE)
            return true;
    return false;
}

whitted render_integrator(const scene *s, const prism_render_options *opt)
{
    whitted w = {0};
    w.s = s;
    w.max_depth = opt->max_depth;
    w.min_weight = opt->min_weight;
    w.n_wavelengths = opt->n_wavelengths;
    w.caustics = opt->caustics != 0;
    w.course_ties = opt->compat != 0;
    w.light.per_light = opt->light_samples > 0 ? opt->light_samples : LIGHT_SAMPLES_DEFAULT;
    w.light.n_samples = (uint32_t)prism_pixel_sample_count(opt);
    w.lambda_jitter_used = reads_lambda_jitter(s, opt);
    w.background_only = environment_is_background(s);
    w.lanes_serving = whitted_lanes_serving(s);
    w.dims_none = !whitted_dims_by_distance(s);
    pthread_once(&sample_keys_once, sample_keys_init); /* before any pixel_sample_radiance */
    return w;
}

/* What every pixel's sample k of a frame shares: read once for a row. */
typedef struct {
    int W, H, n, k;
    bool compat;
    uint64_t key[KEYED_DIMS]; /* sample_key(k, dim) */
} sample_frame;

static sample_frame sample_frame_of(const prism_render_options *opt, int strata, int k)
{
    sample_frame f = {opt->width, opt->height, strata, k, opt->compat != 0, {key_of(k, 0), key_of(k, 1), key_of(k, 2)}};
    return f;
}

static inline __attribute__((always_inline)) ray setup(const whitted *base, const camera *cam, const sample_frame *f,
                                                        int px, int py, whitted *integ)
{
    const int W = f->W, H = f->H, n = f->n, k = f->k;
    uint64_t pixel_id = (uint64_t)py * (uint64_t)W + (uint64_t)px;
    int sx = k % n, sy = k / n;
    double jx, jy;
    if (f->compat) {
        jx = 0, jy = 0; /* the course renderer: the pixel's lower-left corner */
    } else if (n == 1) {
        jx = jy = 0.5; /* one sample: the pixel centre */
    } else {
        jx = (sx + sample_1d_keyed(pixel_id, f->key[0])) / n;
        jy = (sy + sample_1d_keyed(pixel_id, f->key[1])) / n;
    }
    /* y counted from the bottom row, as the camera expects */
    double x = (px + jx) / W;
    double y = ((H - 1 - py) + jy) / H;
    ray r = camera_ray(cam, x, y);
    /* Each sample jitters its own wavelength bundle: a copy of the
     * integrator settings carries it (no shared mutable state). */
    *integ = *base;
    integ->lambda_jitter = base->lambda_jitter_used ? sample_1d_keyed(pixel_id, f->key[2]) : 0;
    integ->light.pixel = pixel_id;
    integ->light.sample = (uint32_t)k;
    return r;
}

ray pixel_sample_setup(const whitted *base, const camera *cam, const prism_render_options *opt, int strata, int px,
                       int py, int k, whitted *integ)
{
    sample_frame f = sample_frame_of(opt, strata, k);
    return setup(base, cam, &f, px, py, integ);
}

void pixel_sample_setup_row(const whitted *base, const camera *cam, const prism_render_options *opt, int strata,
                            int x0, int lanes, int py, int k, ray *r, whitted *integ)
{
    for (int i = 0; i < lanes; i++)
        integ[i] = *base;
    pixel_sample_row(base, cam, opt, strata, x0, lanes, py, k, r, integ);
}

/* sample_1d_mixed(pm[i], key) for the 8 lanes: splitmix64's multiplies by
 * constants as 32-bit halves (AVX2 has no 64-bit multiply), the 53 high
 * bits to double in two exact halves and the exact scaling by 2^-53, so each
 * lane has sample_1d_keyed's bits. */
#ifdef __x86_64__
__attribute__((target("avx2"))) static void jitter_avx2(const uint64_t pm[SCENE_PACKET_SIZE], uint64_t key,
                                                         double out[SCENE_PACKET_SIZE])
{
    /* a * c mod 2^64 for a constant c: lo*lo + ((hi*lo + lo*hi) << 32) */
#define MUL64(a, c)                                                                                                   \
    _mm256_add_epi64(_mm256_mul_epu32(a, _mm256_set1_epi64x((long long)(c))),                                       \
                     _mm256_slli_epi64(_mm256_add_epi64(_mm256_mul_epu32(_mm256_srli_epi64(a, 32),                   \
                                                                         _mm256_set1_epi64x((long long)(c))),       \
                                                        _mm256_mul_epu32(a, _mm256_set1_epi64x((long long)((c) >> 32)))), \
                                       32))
    const __m256i k = _mm256_set1_epi64x((long long)key);
    const __m256i exp52 = _mm256_set1_epi64x(0x4330000000000000ll); /* 2^52 as a double's bits */
    const __m256d two52 = _mm256_set1_pd(4503599627370496.0), two32 = _mm256_set1_pd(4294967296.0);
    for (int g = 0; g < SCENE_PACKET_SIZE; g += 4) {
        __m256i z = _mm256_xor_si256(_mm256_loadu_si256((const __m256i *)(pm + g)), k);
        z = _mm256_add_epi64(z, _mm256_set1_epi64x((long long)0x9e3779b97f4a7c15ull));
        z = _mm256_xor_si256(z, _mm256_srli_epi64(z, 30));
        z = MUL64(z, 0xbf58476d1ce4e5b9ull);
        z = _mm256_xor_si256(z, _mm256_srli_epi64(z, 27));
        z = MUL64(z, 0x94d049bb133111ebull);
        z = _mm256_xor_si256(z, _mm256_srli_epi64(z, 31));
        __m256i h = _mm256_srli_epi64(z, 11); /* < 2^53 */
        /* each 32-bit half exactly (2^52 + half - 2^52), then hi 2^32 + lo: exact */
        __m256d lo = _mm256_sub_pd(
            _mm256_castsi256_pd(_mm256_or_si256(_mm256_and_si256(h, _mm256_set1_epi64x(0xffffffffll)), exp52)), two52);
        __m256d hi = _mm256_sub_pd(_mm256_castsi256_pd(_mm256_or_si256(_mm256_srli_epi64(h, 32), exp52)), two52);
        __m256d v = _mm256_add_pd(_mm256_mul_pd(hi, two32), lo);
        _mm256_storeu_pd(out + g, _mm256_mul_pd(v, _mm256_set1_pd(1.0 / 9007199254740992.0)));
    }
#undef MUL64
}

/* The same for the 8 lanes in one register: AVX-512DQ multiplies 64-bit
 * lanes and converts them to double (exactly: the 53 bits fit). */
__attribute__((target("avx512f,avx512dq"))) static void jitter_avx512(const uint64_t pm[SCENE_PACKET_SIZE],
                                                                       uint64_t key, double out[SCENE_PACKET_SIZE])
{
    __m512i z = _mm512_xor_si512(_mm512_loadu_si512(pm), _mm512_set1_epi64((long long)key));
    z = _mm512_add_epi64(z, _mm512_set1_epi64((long long)0x9e3779b97f4a7c15ull));
    z = _mm512_xor_si512(z, _mm512_srli_epi64(z, 30));
    z = _mm512_mullo_epi64(z, _mm512_set1_epi64((long long)0xbf58476d1ce4e5b9ull));
    z = _mm512_xor_si512(z, _mm512_srli_epi64(z, 27));
    z = _mm512_mullo_epi64(z, _mm512_set1_epi64((long long)0x94d049bb133111ebull));
    z = _mm512_xor_si512(z, _mm512_srli_epi64(z, 31));
    __m512d v = _mm512_cvtepu64_pd(_mm512_srli_epi64(z, 11));
    _mm512_storeu_pd(out, _mm512_mul_pd(v, _mm512_set1_pd(1.0 / 9007199254740992.0)));
}
#endif

/* The kinds in order of preference; each but the scalar one runs the camera
 * kernel of its width beside it (packet_camera_avx2, _avx512: the same bits). */
enum { JITTER_SCALAR, JITTER_AVX2, JITTER_AVX512 };

/* The best kind this CPU runs (PRISM_PACKET_AVX512=0 keeps AVX2, as for the
 * packet kernels). */
static int jitter_kind_best = JITTER_SCALAR;
static pthread_once_t jitter_kind_once = PTHREAD_ONCE_INIT;

static void jitter_kind_choose(void)
{
    if (!packet_kernels_use_avx2())
        return;
    jitter_kind_best = packet_cpu_runs_avx512() ? JITTER_AVX512 : JITTER_AVX2;
}

static int jitter_best_kind(void)
{
    pthread_once(&jitter_kind_once, jitter_kind_choose);
    return jitter_kind_best;
}

/* out[i] = sample_1d_mixed(pm[i], key) for i < n (all 8 lanes with AVX2). */
static void jitter_lanes(int kind, const uint64_t pm[SCENE_PACKET_SIZE], uint64_t key, int n,
                         double out[SCENE_PACKET_SIZE])
{
#ifdef __x86_64__
    if (kind == JITTER_AVX512) {
        jitter_avx512(pm, key, out);
        return;
    }
    if (kind == JITTER_AVX2) {
        jitter_avx2(pm, key, out);
        return;
    }
#endif
    (void)kind;
    for (int i = 0; i < SCENE_PACKET_SIZE; i++)
        out[i] = i < n ? sample_1d_mixed(pm[i], key) : 0;
}

void pixel_jitter_lanes(const uint64_t pixel[SCENE_PACKET_SIZE], uint64_t key, int n, double out[SCENE_PACKET_SIZE],
                        int kind)
{
    uint64_t pm[SCENE_PACKET_SIZE];
    for (int i = 0; i < SCENE_PACKET_SIZE; i++)
        pm[i] = sample_pixel_mul(pixel[i]);
    jitter_lanes(kind < 0 ? jitter_best_kind() : kind, pm, key, n, out);
}

void pixel_packet_frame(pixel_packet *pp, const whitted *base, const camera *cam, const prism_render_options *opt,
                        int strata, int lanes, ray *r, whitted *integ, packet_rays *pr)
{
    pp->base = base;
    pp->n = strata, pp->lanes = lanes;
    pp->W = opt->width, pp->H = opt->height;
    pp->jitter_kind = jitter_best_kind();
    packet_camera_in *in = &pp->in;
    for (int c = 0; c < 3; c++)
        in->look[c] = (&cam->look.x)[c], in->u[c] = (&cam->u.x)[c], in->v[c] = (&cam->v.x)[c];
    in->n = strata;
    in->W = opt->width, in->H = opt->height;
    in->mode = opt->compat ? CAMERA_CORNER : strata == 1 ? CAMERA_CENTRE : CAMERA_JITTER;
    pp->jitters = in->mode == CAMERA_JITTER || base->lambda_jitter_used;
    /* in->jitter: every lane written by each sample in CAMERA_JITTER, read in no other mode */
    for (int lane = 0; lane < lanes; lane++) {
        r[lane].org = cam->eye;
        integ[lane].lambda_jitter = 0;
    }
    const double eye[3] = {cam->eye.x, cam->eye.y, cam->eye.z};
    for (int c = 0; c < 3; c++)
        for (int i = 0; i < SCENE_PACKET_SIZE; i++)
            pr->o[c][i] = eye[c];
    for (int i = 0; i < SCENE_PACKET_SIZE; i++)
        pr->tmax[i] = INFINITY;
}

void pixel_packet_at(pixel_packet *pp, int x0, int nx, int y0, int ny, whitted *integ)
{
    /* x0 + u as x0's double plus u's (exact: integers below 2^53), the
     * row's once a row: no conversion a lane */
    static const double column[SCENE_PACKET_SIZE] = {0, 1, 2, 3, 4, 5, 6, 7};
    packet_camera_in *in = &pp->in;
    pp->lanes = nx * ny, pp->nx = nx;
    const double xd = x0;
    int lane = 0;
    for (int v = 0; v < ny; v++) {
        const uint64_t row_id = (uint64_t)(y0 + v) * (uint64_t)pp->W + (uint64_t)x0;
        const double row = pp->H - 1 - (y0 + v);
        for (int u = 0; u < nx; u++, lane++) {
            in->px[lane] = xd + column[u], in->row[lane] = row;
            integ[lane].light.pixel = row_id + (uint64_t)u;
        }
    }
    /* Lanes past the block are lane 0 again, its pixel and so its jitter:
     * the kernel makes them lane 0's ray, as packet_rays_complete would. */
    for (; lane < SCENE_PACKET_SIZE; lane++)
        in->px[lane] = in->px[0], in->row[lane] = in->row[0];
    if (pp->jitters) /* only the jitter lanes read pixel_mul (a --compat or one-sample frame draws none) */
        for (int i = 0; i < SCENE_PACKET_SIZE; i++)
            pp->pixel_mul[i] = sample_pixel_mul(integ[i < pp->lanes ? i : 0].light.pixel);
}

void pixel_packet_begin(pixel_packet *pp, const whitted *base, const camera *cam, const prism_render_options *opt,
                        int strata, int x0, int nx, int y0, int ny, ray *r, whitted *integ, packet_rays *pr)
{
    pixel_packet_frame(pp, base, cam, opt, strata, nx * ny, r, integ, pr);
    pixel_packet_at(pp, x0, nx, y0, ny, integ);
}

void pixel_packet_sample(pixel_packet *pp, int k, ray *r, whitted *integ, packet_rays *pr)
{
    const int n = pp->n, lanes = pp->lanes;
    packet_camera_in *in = &pp->in;
    if (in->mode == CAMERA_JITTER) {
        jitter_lanes(pp->jitter_kind, pp->pixel_mul, key_of(k, 0), SCENE_PACKET_SIZE, in->jitter[0]);
        jitter_lanes(pp->jitter_kind, pp->pixel_mul, key_of(k, 1), SCENE_PACKET_SIZE, in->jitter[1]);
    }
    in->sx = k % n, in->sy = k / n;
    if (pp->jitter_kind == JITTER_AVX512)
        packet_camera_avx512(in, pr->d);
    else if (pp->jitter_kind != JITTER_SCALAR)
        packet_camera_avx2(in, pr->d);
    else
        packet_camera_sse2(in, pr->d);
    for (int i = 0; i < lanes; i++) {
        r[i].dir = v3(pr->d[0][i], pr->d[1][i], pr->d[2][i]);
        integ[i].light.sample = (uint32_t)k;
    }
    if (pp->base->lambda_jitter_used) {
        double lambda_jitter[SCENE_PACKET_SIZE];
        jitter_lanes(pp->jitter_kind, pp->pixel_mul, key_of(k, 2), lanes, lambda_jitter);
        for (int i = 0; i < lanes; i++)
            integ[i].lambda_jitter = lambda_jitter[i];
    }
}

void pixel_sample_row(const whitted *base, const camera *cam, const prism_render_options *opt, int strata, int x0,
                      int lanes, int py, int k, ray *r, whitted *integ)
{
    pixel_sample_row_lanes(base, cam, opt, strata, x0, lanes, py, k, r, integ, NULL, 0);
}

void pixel_sample_row_lanes(const whitted *base, const camera *cam, const prism_render_options *opt, int strata,
                            int x0, int lanes, int py, int k, ray *r, whitted *integ, packet_rays *pr, int lane0)
{
    for (int i0 = 0; i0 < lanes; i0 += SCENE_PACKET_SIZE) {
        int m = lanes - i0 < SCENE_PACKET_SIZE ? lanes - i0 : SCENE_PACKET_SIZE;
        pixel_packet pp;
        packet_rays own;
        pixel_packet_begin(&pp, base, cam, opt, strata, x0 + i0, m, py, 1, r + i0, integ + i0, &own);
        pixel_packet_sample(&pp, k, r + i0, integ + i0, &own);
        for (int c = 0; c < 3 && pr; c++)
            for (int i = 0; i < m; i++)
                pr->o[c][lane0 + i] = own.o[c][i], pr->d[c][lane0 + i] = own.d[c][i];
    }
}

/* The clamp of one component: c > 0 ? min(c, FLT_MAX) : 0, NaN to 0. */
static inline float film_value(double c) { return (float)(c > 0 ? (c < FLT_MAX ? c : FLT_MAX) : 0); }

void pixel_store_row(float *dst, const rgb *sum, int n, double scale)
{
    const double *c = &sum[0].r; /* rgb is three doubles, no padding: the row's components in order */
    _Static_assert(sizeof(rgb) == 3 * sizeof(double), "rgb packs its three doubles");
    int m = 3 * n, j = 0;
#ifdef __x86_64__
    /* max(c, 0) is maxpd's "c > 0 ? c : 0" (its second operand where c is
     * NaN or either zero), then minpd's "c < FLT_MAX ? c : FLT_MAX": the
     * scalar rule's results; cvtpd2ps rounds as the cast does. */
    const __m128d s = _mm_set1_pd(scale), zero = _mm_setzero_pd(), top = _mm_set1_pd(FLT_MAX);
    for (; j + 4 <= m; j += 4) {
        __m128d a = _mm_min_pd(_mm_max_pd(_mm_mul_pd(_mm_loadu_pd(c + j), s), zero), top);
        __m128d b = _mm_min_pd(_mm_max_pd(_mm_mul_pd(_mm_loadu_pd(c + j + 2), s), zero), top);
        _mm_storeu_ps(dst + j, _mm_movelh_ps(_mm_cvtpd_ps(a), _mm_cvtpd_ps(b)));
    }
#endif
    for (; j < m; j++)
        dst[j] = film_value(c[j] * scale);
}

#ifdef __x86_64__
/* pixel_store_row's rule four components an instruction (vmaxpd and vminpd
 * take their operands as maxpd and minpd do), a row at a time. */
__attribute__((target("avx"))) static void store_rows_avx(float *dst, size_t stride, const rgb *sum, int nx, int ny,
                                                         double scale)
{
    const __m256d s = _mm256_set1_pd(scale), zero = _mm256_setzero_pd(), top = _mm256_set1_pd(FLT_MAX);
    const int m = 3 * nx;
    for (int v = 0; v < ny; v++, dst += stride) {
        const double *c = &sum[v * nx].r;
        int j = 0;
        for (; j + 4 <= m; j += 4)
            _mm_storeu_ps(dst + j, _mm256_cvtpd_ps(_mm256_min_pd(
                                       _mm256_max_pd(_mm256_mul_pd(_mm256_loadu_pd(c + j), s), zero), top)));
        for (; j < m; j++)
            dst[j] = film_value(c[j] * scale);
    }
}
#endif

void pixel_packet_store(const pixel_packet *pp, float *dst, size_t stride, const rgb *sum, double scale)
{
    const int nx = pp->nx, ny = pp->lanes / pp->nx;
#ifdef __x86_64__
    if (pp->jitter_kind != JITTER_SCALAR) {
        store_rows_avx(dst, stride, sum, nx, ny, scale);
        return;
    }
#endif
    for (int v = 0; v < ny; v++)
        pixel_store_row(dst + (size_t)v * stride, sum + v * nx, nx, scale);
}

rgb pixel_sample_radiance(const whitted *base, const camera *cam, const prism_render_options *opt, int strata,
                          int px, int py, int k)
{
    whitted integ;
    ray r = pixel_sample_setup(base, cam, opt, strata, px, py, k, &integ);
    return opt->spectral ? whitted_radiance_spectral(&integ, &r) : whitted_radiance(&integ, &r, 0, rgb_gray(1), -1);
}
