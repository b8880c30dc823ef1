/* merge.c - region parts and `prism merge`. A part is a plain PFM of the
 * region's size (valid for any PFM reader) plus a text sidecar "<part>.region"
 * with the frame size, the region, the flags that change pixels and a hash of
 * the pixels, so that merge can refuse stale or foreign parts. Tiling is
 * checked on the grid the part edges induce. Format: docs/mpi.md. */
#include "merge.h"

#include "cli.h"
#include "output.h"

#include <errno.h>
#include <inttypes.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

enum { SIDECAR_VERSION = 2 };

typedef struct {
    int frame_w, frame_h; /* the whole image, pixels */
    int x0, y0, x1, y1;   /* the part: x0 <= x < x1, y0 <= y < y1 */
    int spp, depth, compat;  /* the flags that change pixels ... */
    double min_weight;
    int spectral, n_wavelengths;
    int light_samples;
    int caustics, passes; /* with caustics off these and the next two are 0 */
    long photons;
    double radius, time_limit;
    uint64_t hash;        /* FNV-1a 64 of the pixel floats, bottom row first (PFM order) */
} part_info;

/* The first error wins, as with the library's errors. */
static prism_status fail(prism_error *err, prism_status code, const char *file, const char *fmt, ...)
{
    if (err->code != PRISM_OK)
        return err->code;
    err->code = code;
    err->line = err->col = 0;
    snprintf(err->file, sizeof err->file, "%s", file ? file : "");
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err->msg, sizeof err->msg, fmt, ap);
    va_end(ap);
    return code;
}

int region_is_set(const prism_render_options *opt)
{
    return opt->region[0] || opt->region[1] || opt->region[2] || opt->region[3];
}

static int has_pfm_extension(const char *path)
{
    size_t n = strlen(path);
    return n >= 4 && path[n - 4] == '.' && (path[n - 3] | 0x20) == 'p' && (path[n - 2] | 0x20) == 'f' &&
           (path[n - 1] | 0x20) == 'm';
}

/* Hashes the pixels in the order the PFM stores them, so the hash is of the
 * file's pixel bytes whatever the in-memory layout. */
static uint64_t pixel_hash(const prism_image *img)
{
    uint64_t h = 0xcbf29ce484222325u;
    size_t row = (size_t)img->width * 3 * sizeof(float);
    for (int y = img->height - 1; y >= 0; y--) {
        const unsigned char *p = (const unsigned char *)(img->pixels + (size_t)y * img->width * 3);
        for (size_t i = 0; i < row; i++)
            h = (h ^ p[i]) * 0x100000001b3u;
    }
    return h;
}

static char *sidecar_path(const char *part)
{
    size_t n = strlen(part) + sizeof ".region";
    char *s = malloc(n);
    if (s)
        snprintf(s, n, "%s.region", part);
    return s;
}

static prism_status write_sidecar(const char *path, const part_info *p, prism_error *err)
{
    size_t n = strlen(path) + 32;
    char *tmp = malloc(n);
    if (!tmp)
        return fail(err, PRISM_ERR_NOMEM, path, "out of memory");
    snprintf(tmp, n, "%s.tmp%ld", path, (long)getpid());
    prism_status st = PRISM_OK;
    FILE *fp = fopen(tmp, "w");
    if (!fp) {
        st = fail(err, PRISM_ERR_IO, path, "cannot write: %s", strerror(errno));
    } else {
        /* %a: the weight exactly, so equal flags compare equal */
        fprintf(fp,
                "prism-region %d\nframe %d %d\nregion %d %d %d %d\nspp %d\ndepth %d\nmin-weight %a\n"
                "spectral %d\nwavelengths %d\ncompat %d\nlight-samples %d\ncaustics %d %ld %d %a %a\n"
                "fnv1a64 %016" PRIx64 "\n",
                SIDECAR_VERSION, p->frame_w, p->frame_h, p->x0, p->y0, p->x1, p->y1, p->spp, p->depth,
                p->min_weight, p->spectral, p->n_wavelengths, p->compat, p->light_samples, p->caustics, p->photons,
                p->passes, p->radius, p->time_limit, p->hash);
        int bad = ferror(fp);
        if (fclose(fp) != 0 || bad)
            st = fail(err, PRISM_ERR_IO, path, "write failed: %s", strerror(errno));
        if (st == PRISM_OK && rename(tmp, path) != 0)
            st = fail(err, PRISM_ERR_IO, path, "cannot rename into place: %s", strerror(errno));
        if (st != PRISM_OK)
            remove(tmp);
    }
    free(tmp);
    return st;
}

prism_status region_write(const prism_image *img, const prism_render_options *opt,
                          const prism_image_write_options *wo, const char *path, prism_error *err)
{
    if (!region_is_set(opt) || !has_pfm_extension(path)) {
        prism_image_write_options defaults;
        prism_image_write_options_default(&defaults);
        defaults.compat_quantize = opt->compat;
        return prism_image_write_with(img, path, wo ? wo : &defaults, err);
    }
    part_info p = {opt->width,     opt->height,       opt->region[0],        opt->region[1],
                   opt->region[2], opt->region[3],    opt->spp,              opt->max_depth,
                   opt->compat ? 1 : 0, opt->min_weight, opt->spectral ? 1 : 0, opt->n_wavelengths,
                   opt->light_samples, .hash = pixel_hash(img)};
    if (opt->caustics) { /* the photon settings change pixels only with caustics on */
        p.caustics = 1;
        p.photons = opt->photons;
        p.passes = opt->passes;
        p.radius = opt->radius;
        p.time_limit = opt->time_limit;
    }
    if (img->width != p.x1 - p.x0 || img->height != p.y1 - p.y0)
        return fail(err, PRISM_ERR_INVALID_ARG, path, "image is %dx%d but the region %d,%d,%d,%d is %dx%d",
                    img->width, img->height, p.x0, p.y0, p.x1, p.y1, p.x1 - p.x0, p.y1 - p.y0);
    char *side = sidecar_path(path);
    if (!side)
        return fail(err, PRISM_ERR_NOMEM, path, "out of memory");
    prism_status st = prism_image_write(img, path, opt->compat, err);
    if (st == PRISM_OK) {
        st = write_sidecar(side, &p, err);
        if (st != PRISM_OK)
            remove(path); /* a part without its record is no part */
    }
    free(side);
    return st;
}

/* Reads "<part>.region"; every line and its order are fixed. */
static prism_status read_sidecar(const char *part, part_info *p, prism_error *err)
{
    char *side = sidecar_path(part);
    if (!side)
        return fail(err, PRISM_ERR_NOMEM, part, "out of memory");
    FILE *fp = fopen(side, "r");
    prism_status st = PRISM_OK;
    if (!fp) {
        /* a missing record is a wrong argument rather than a failing disk */
        st = fail(err, errno == ENOENT ? PRISM_ERR_INVALID_ARG : PRISM_ERR_IO, part,
                  "cannot open its region record %s: %s (parts are written by 'prism render --region ... -o "
                  "PART.pfm')",
                  side, strerror(errno));
        free(side);
        return st;
    }
    char buf[1024];
    size_t n = fread(buf, 1, sizeof buf - 1, fp);
    fclose(fp);
    buf[n] = 0;
    int version = 0, used = 0;
    memset(p, 0, sizeof *p);
    int got = sscanf(buf,
                     "prism-region %d frame %d %d region %d %d %d %d spp %d depth %d min-weight %lf spectral %d "
                     "wavelengths %d compat %d light-samples %d caustics %d %ld %d %lf %lf fnv1a64 %" SCNx64 "%n",
                     &version, &p->frame_w, &p->frame_h, &p->x0, &p->y0, &p->x1, &p->y1, &p->spp, &p->depth,
                     &p->min_weight, &p->spectral, &p->n_wavelengths, &p->compat, &p->light_samples, &p->caustics,
                     &p->photons, &p->passes, &p->radius, &p->time_limit, &p->hash, &used);
    if (got < 1 || version != SIDECAR_VERSION)
        st = fail(err, PRISM_ERR_PARSE, side, "not a prism region record (version %d expected)", SIDECAR_VERSION);
    else if (got != 20 || buf[used] != '\n' || buf[used + 1] != 0)
        st = fail(err, PRISM_ERR_PARSE, side, "malformed region record");
    else if (p->frame_w < 1 || p->frame_h < 1 || p->frame_w > 65536 || p->frame_h > 65536 || p->x0 < 0 ||
             p->y0 < 0 || p->x0 >= p->x1 || p->y0 >= p->y1 || p->x1 > p->frame_w || p->y1 > p->frame_h)
        st = fail(err, PRISM_ERR_RANGE, side, "region %d,%d,%d,%d is not inside a %dx%d frame", p->x0, p->y0,
                  p->x1, p->y1, p->frame_w, p->frame_h);
    free(side);
    return st;
}

static int lower_bound(const int *v, int n, int key)
{
    int lo = 0, hi = n;
    while (lo < hi) {
        int mid = (lo + hi) / 2;
        if (v[mid] < key)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo;
}

static int cmp_int(const void *a, const void *b)
{
    int x = *(const int *)a, y = *(const int *)b;
    return (x > y) - (x < y);
}

/* Sorted distinct values of v (n of them) into v; returns the count. */
static int unique_sorted(int *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_int);
    int m = 0;
    for (int i = 0; i < n; i++)
        if (!m || v[m - 1] != v[i])
            v[m++] = v[i];
    return m;
}

/* The parts must cover the frame exactly once. Every part edge is a grid line;
 * each grid cell lies wholly inside or outside each part, so counting cover
 * per cell is exact at (2n+1)^2 cells rather than one count per pixel. */
static prism_status check_tiling(char **names, const part_info *p, int n, prism_error *err)
{
    int *xs = malloc(sizeof(int) * (size_t)(2 * n + 2)), *ys = malloc(sizeof(int) * (size_t)(2 * n + 2));
    if (!xs || !ys) {
        free(xs), free(ys);
        return fail(err, PRISM_ERR_NOMEM, NULL, "out of memory");
    }
    int nx = 0, ny = 0;
    xs[nx++] = 0, xs[nx++] = p[0].frame_w, ys[ny++] = 0, ys[ny++] = p[0].frame_h;
    for (int i = 0; i < n; i++)
        xs[nx++] = p[i].x0, xs[nx++] = p[i].x1, ys[ny++] = p[i].y0, ys[ny++] = p[i].y1;
    nx = unique_sorted(xs, nx), ny = unique_sorted(ys, ny);
    int cw = nx - 1, ch = ny - 1;
    int *owner = malloc(sizeof(int) * (size_t)cw * (size_t)ch);
    if (!owner) {
        free(xs), free(ys);
        return fail(err, PRISM_ERR_NOMEM, NULL, "out of memory");
    }
    for (size_t c = 0; c < (size_t)cw * ch; c++)
        owner[c] = -1;
    prism_status st = PRISM_OK;
    for (int i = 0; i < n && st == PRISM_OK; i++) {
        int cx0 = lower_bound(xs, nx, p[i].x0), cx1 = lower_bound(xs, nx, p[i].x1);
        int cy0 = lower_bound(ys, ny, p[i].y0), cy1 = lower_bound(ys, ny, p[i].y1);
        for (int cy = cy0; cy < cy1 && st == PRISM_OK; cy++)
            for (int cx = cx0; cx < cx1; cx++) {
                int *o = &owner[(size_t)cy * cw + cx];
                if (*o >= 0) {
                    const part_info *q = &p[*o];
                    int ox0 = q->x0 > p[i].x0 ? q->x0 : p[i].x0, oy0 = q->y0 > p[i].y0 ? q->y0 : p[i].y0;
                    int ox1 = q->x1 < p[i].x1 ? q->x1 : p[i].x1, oy1 = q->y1 < p[i].y1 ? q->y1 : p[i].y1;
                    st = fail(err, PRISM_ERR_INVALID_ARG, NULL,
                              "parts %s and %s overlap in pixels %d,%d,%d,%d (the parts must tile the frame "
                              "exactly once)",
                              names[*o], names[i], ox0, oy0, ox1, oy1);
                    break;
                }
                *o = i;
            }
    }
    for (int cy = 0; cy < ch && st == PRISM_OK; cy++)
        for (int cx = 0; cx < cw; cx++)
            if (owner[(size_t)cy * cw + cx] < 0) {
                st = fail(err, PRISM_ERR_INVALID_ARG, NULL,
                          "no part covers pixels %d,%d,%d,%d of the %dx%d frame (a part is missing)", xs[cx], ys[cy],
                          xs[cx + 1], ys[cy + 1], p[0].frame_w, p[0].frame_h);
                break;
            }
    free(owner), free(xs), free(ys);
    return st;
}

static int same_render(const part_info *a, const part_info *b)
{
    return a->frame_w == b->frame_w && a->frame_h == b->frame_h && a->spp == b->spp && a->depth == b->depth &&
           a->min_weight == b->min_weight && a->spectral == b->spectral && a->n_wavelengths == b->n_wavelengths &&
           a->compat == b->compat && a->light_samples == b->light_samples && a->caustics == b->caustics &&
           a->photons == b->photons && a->passes == b->passes && a->radius == b->radius &&
           a->time_limit == b->time_limit;
}

static void describe(const part_info *p, char *buf, size_t size)
{
    int n = snprintf(buf, size, "a %dx%d frame with --spp %d --depth %d --min-weight %g%s --wavelengths %d%s "
                     "--light-samples %d", p->frame_w, p->frame_h, p->spp, p->depth, p->min_weight,
                     p->spectral ? " --spectral" : "", p->n_wavelengths, p->compat ? " --compat" : "",
                     p->light_samples);
    if (p->caustics && n >= 0 && (size_t)n < size) /* 0: the option was not given */
        snprintf(buf + n, size - (size_t)n, " --caustics --photons %ld --passes %d --radius %g --time %g",
                 p->photons, p->passes, p->radius, p->time_limit);
}

static prism_status merge_parts(char **names, int n, const char *out_path, prism_error *err)
{
    part_info *p = calloc((size_t)n, sizeof *p);
    if (!p)
        return fail(err, PRISM_ERR_NOMEM, NULL, "out of memory");
    prism_status st = PRISM_OK;
    for (int i = 0; i < n && st == PRISM_OK; i++) {
        if (!strcmp(names[i], out_path))
            st = fail(err, PRISM_ERR_INVALID_ARG, out_path, "the output is also given as a part");
        else
            st = read_sidecar(names[i], &p[i], err);
        if (st == PRISM_OK && i > 0 && !same_render(&p[i], &p[0])) {
            char a[320], b[320];
            describe(&p[i], a, sizeof a), describe(&p[0], b, sizeof b);
            st = fail(err, PRISM_ERR_INVALID_ARG, names[i], "part of %s, but %s is of %s; parts must come from one "
                      "render command", a, names[0], b);
        }
    }
    if (st == PRISM_OK)
        st = check_tiling(names, p, n, err);
    prism_image *whole = NULL;
    if (st == PRISM_OK && !(whole = prism_image_create(p[0].frame_w, p[0].frame_h)))
        st = fail(err, PRISM_ERR_NOMEM, NULL, "out of memory for a %dx%d image", p[0].frame_w, p[0].frame_h);
    for (int i = 0; i < n && st == PRISM_OK; i++) {
        prism_image *part = NULL;
        st = prism_image_read_pfm(names[i], &part, err);
        if (st != PRISM_OK)
            break;
        int w = p[i].x1 - p[i].x0, h = p[i].y1 - p[i].y0;
        if (part->width != w || part->height != h)
            st = fail(err, PRISM_ERR_INVALID_ARG, names[i], "image is %dx%d but its region record says %dx%d",
                      part->width, part->height, w, h);
        else if (pixel_hash(part) != p[i].hash)
            st = fail(err, PRISM_ERR_INVALID_ARG, names[i],
                      "pixels do not match its region record (the .pfm was rewritten or the .region is stale)");
        for (int y = 0; y < h && st == PRISM_OK; y++)
            memcpy(whole->pixels + 3 * ((size_t)(p[i].y0 + y) * whole->width + p[i].x0),
                   part->pixels + 3 * (size_t)y * w, sizeof(float) * 3 * (size_t)w);
        prism_image_free(part);
    }
    /* --compat parts were quantised the course's way; the merged PNG/PPM must be too. */
    if (st == PRISM_OK)
        st = prism_image_write(whole, out_path, p[0].compat, err);
    prism_image_free(whole);
    free(p);
    return st;
}

int cmd_merge(int argc, char **argv)
{
    const char *out_path = NULL;
    const cli_option options[] = {
        CLI_STRING("output", 'o', "FILE", &out_path, "the merged image (.png .ppm .pfm .exr .jpg), required"),
        CLI_END,
    };
    const cli_command cmd = {
        "merge", "PART.pfm...",
        "Merges the parts of 'prism render --region X0,Y0,X1,Y1 -o PART.pfm' into one image.",
        "Each PART.pfm comes with its PART.pfm.region record. The parts must come from\n"
        "one render command and tile the frame exactly.\n",
        options, 1, 1 << 20};
    int first;
    int status = cli_parse(&cmd, argc, argv, &first);
    if (status != CLI_CONTINUE)
        return status;
    if (!out_path)
        return cli_usage_error(&cmd, "-o FILE is required: where to write the merged image");
    output_target out;
    if ((status = output_check(&cmd, out_path, NULL, 0, 0, &out)) != 0)
        return status;
    if (out.is_stream)
        return cli_usage_error(&cmd, "merge writes a file; '%s' is not one", out_path);
    prism_error err = {0};
    prism_status st = merge_parts(argv + first, argc - first, out_path, &err);
    if (st != PRISM_OK) {
        cli_report(&err);
        return cli_exit_status(st, !strcmp(err.file, out_path)); /* reading a part is input, writing the machine */
    }
    return 0;
}
