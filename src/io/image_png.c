/* image_png.c - PNG output (image_io.h: image_png_*): the rows cut into
 * bands of whole rows, each Sub-filtered and deflated by its own zlib
 * stream on whichever thread has it; every band but the last ends on a byte
 * boundary (Z_SYNC_FLUSH), so the raw deflate outputs put one after the
 * other are one valid stream (pigz's method), whose Adler-32 is combined
 * from the bands'. Back-references never cross a band: a few bytes more
 * than one stream. The bands are a function of the image's width and height
 * alone (image_png_band_rows), not of the thread count or of who hands the
 * rows in, so any thread count writes the same bytes, and a render that
 * hands in its rows band by band as it finishes them (prism_render_write)
 * writes the bytes prism_image_write does for its image.
 *
 * A band is a whole number of 32-row tile rows (the renderer's), at least
 * PNG_BAND_BYTES of them: a band's flush and reset cost ~0.1 M instructions
 * (docs/performance.md, "trimesh1's serial phases"), and a picture's detail
 * (what deflate spends on) sits in some rows, so many bands balance threads
 * better than one a thread. Each worker keeps one zlib stream, reset a band.
 * libpng writes every chunk (IHDR ..., the IDAT data, IEND).
 * Level 2 with the Sub filter: level 3 was a third of the default's time
 * for 4-17% larger files (dragon 1280x960: 73 -> 42 ms, 178 -> 189 KB);
 * level 2 deflates the 67 course images in 0.71 of level 3's time for 9%
 * more bytes (docs/performance.md, "Course scenes (session 6)"). */
#include <png.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "../base/error.h"
#include "../base/parallel.h"
#include "image_io.h"

enum { PNG_BAND_BYTES = 64 << 10, PNG_LEVEL = 2, PNG_ROW_UNIT = 32 };
/* The zlib stream goes in IDAT chunks of at most this many bytes (a chunk's
 * length has 31 bits; readers stream chunks of this size easily). */
enum { PNG_IDAT_MAX = 1 << 18 };

/* A worker's scratch, set up by its first band. */
typedef struct {
    bool ready;
    z_stream z;
    unsigned char *row, *f; /* a row encoded, and Sub-filtered with its filter byte */
} png_worker;

struct image_png {
    int width, height, compat;
    int band_rows, n_bands;
    unsigned char **out; /* band b's deflated bytes, out_len[b] of them */
    size_t *out_len;
    uLong *adler;
    png_worker worker[PARALLEL_MAX_THREADS];
    atomic_int failed; /* out of memory in some band */
};

int image_png_band_rows(int width)
{
    size_t unit = ((size_t)width * 3 + 1) * PNG_ROW_UNIT;
    return (int)((PNG_BAND_BYTES + unit - 1) / unit) * PNG_ROW_UNIT;
}

image_png *image_png_begin(int width, int height, int compat)
{
    if (width <= 0 || height <= 0)
        return NULL;
    image_png *e = calloc(1, sizeof *e);
    if (!e)
        return NULL;
    e->width = width, e->height = height, e->compat = compat;
    e->band_rows = image_png_band_rows(width);
    e->n_bands = (int)(((size_t)height + (size_t)e->band_rows - 1) / (size_t)e->band_rows);
    e->out = calloc((size_t)e->n_bands, sizeof *e->out);
    e->out_len = calloc((size_t)e->n_bands, sizeof *e->out_len);
    e->adler = calloc((size_t)e->n_bands, sizeof *e->adler);
    atomic_init(&e->failed, 0);
    if (!e->out || !e->out_len || !e->adler) {
        image_png_free(e);
        return NULL;
    }
    return e;
}

int image_png_bands(const image_png *e) { return e->n_bands; }

void image_png_free(image_png *e)
{
    if (!e)
        return;
    for (int i = 0; i < PARALLEL_MAX_THREADS; i++)
        if (e->worker[i].ready) {
            deflateEnd(&e->worker[i].z);
            free(e->worker[i].row);
            free(e->worker[i].f);
        }
    for (int b = 0; e->out && b < e->n_bands; b++)
        free(e->out[b]);
    free(e->out), free(e->out_len), free(e->adler);
    free(e);
}

/* PNG's Sub filter of a row of n >= 3 bytes (RGB): each byte less the one
 * a pixel to its left, 16 at a time (the scalar loop was a quarter of a
 * course image's write, callgrind). */
static void sub_filter(const unsigned char *restrict row, size_t n, unsigned char *restrict out)
{
    memcpy(out, row, 3);
    size_t i = 3;
#if defined(__SSE2__)
    for (; i + 16 <= n; i += 16)
        _mm_storeu_si128((__m128i *)(out + i), _mm_sub_epi8(_mm_loadu_si128((const __m128i *)(row + i)),
                                                            _mm_loadu_si128((const __m128i *)(row + i - 3))));
#endif
    for (; i < n; i++)
        out[i] = (unsigned char)(row[i] - row[i - 3]);
}

/* The worker's stream and row buffers, made by its first band and reset
 * (deflateReset: no new allocation) by the others; false when out of memory. */
static bool worker_ready(png_worker *wk, size_t stride)
{
    if (wk->ready)
        return deflateReset(&wk->z) == Z_OK;
    memset(&wk->z, 0, sizeof wk->z);
    wk->row = malloc(stride), wk->f = malloc(stride);
    if (!wk->row || !wk->f || deflateInit2(&wk->z, PNG_LEVEL, Z_DEFLATED, -15, 8, Z_DEFAULT_STRATEGY) != Z_OK) {
        free(wk->row), free(wk->f);
        wk->row = wk->f = NULL;
        return false;
    }
    wk->ready = true;
    return true;
}

void image_png_band(image_png *e, int band, const float *rows, int worker)
{
    png_worker *wk = &e->worker[worker];
    int w = e->width, y0 = band * e->band_rows, y1 = y0 + e->band_rows < e->height ? y0 + e->band_rows : e->height;
    size_t stride = (size_t)w * 3 + 1;
    bool ok = worker_ready(wk, stride);
    z_stream *z = &wk->z;
    /* Room for all of it (pages not written to are never touched); rows
     * are far below zlib's uInt counts (the width is limited). */
    size_t cap = ok ? deflateBound(z, stride * (size_t)(y1 - y0)) + 16 : 0; /* + the sync flush's block */
    e->out[band] = ok ? malloc(cap) : NULL;
    ok = e->out[band] != NULL;
    uLong adler = adler32(0, NULL, 0);
    if (ok)
        z->next_out = e->out[band];
    for (int y = y0; ok && y <= y1; y++) {
        int flush = Z_NO_FLUSH;
        if (y < y1) {
            image_encode_floats(rows + (size_t)(y - y0) * (size_t)w * 3, w, e->compat, wk->row);
            wk->f[0] = 1; /* Sub */
            sub_filter(wk->row, stride - 1, wk->f + 1);
            adler = adler32_z(adler, wk->f, stride);
            z->next_in = wk->f, z->avail_in = (uInt)stride;
        } else {
            flush = band == e->n_bands - 1 ? Z_FINISH : Z_SYNC_FLUSH;
        }
        size_t room = cap - (size_t)(z->next_out - e->out[band]);
        z->avail_out = room > UINT32_MAX ? UINT32_MAX : (uInt)room;
        int rc = deflate(z, flush);
        ok = z->avail_in == 0 && z->avail_out > 0 && (flush == Z_FINISH ? rc == Z_STREAM_END : rc == Z_OK);
    }
    e->out_len[band] = ok ? (size_t)(z->next_out - e->out[band]) : 0;
    e->adler[band] = adler;
    if (!ok)
        atomic_store(&e->failed, 1);
}

/* libpng reports through these instead of printing "libpng error: ..." itself. */
typedef struct {
    image_sink *k;
    char msg[128];
} png_ctx;

static void png_on_error(png_structp png, png_const_charp msg)
{
    png_ctx *c = png_get_error_ptr(png);
    snprintf(c->msg, sizeof c->msg, "%s", msg);
    png_longjmp(png, 1);
}

static void png_on_warning(png_structp png, png_const_charp msg)
{
    (void)png, (void)msg;
}

static void png_on_write(png_structp png, png_bytep data, size_t n)
{
    png_ctx *c = png_get_io_ptr(png);
    image_sink_write(c->k, data, n);
    if (c->k->failed_errno)
        png_error(png, "write error");
}

static void png_on_flush(png_structp png) { (void)png; }

/* The IDAT data in chunks of at most PNG_IDAT_MAX bytes: the pieces
 * (header, bands, Adler-32) one after the other. */
static void write_idat(png_structp png, const unsigned char *const piece[], const size_t piece_len[], size_t len)
{
    size_t p = 0, off = 0;
    for (size_t done = 0; done < len;) {
        size_t chunk = len - done < PNG_IDAT_MAX ? len - done : PNG_IDAT_MAX;
        png_write_chunk_start(png, (png_const_bytep) "IDAT", (png_uint_32)chunk);
        for (size_t left = chunk; left;) {
            size_t n = piece_len[p] - off < left ? piece_len[p] - off : left;
            png_write_chunk_data(png, piece[p] + off, n);
            left -= n, off += n;
            if (off == piece_len[p])
                p++, off = 0;
        }
        png_write_chunk_end(png);
        done += chunk;
    }
}

prism_status image_png_finish(image_png *e, image_sink *k, const char *name, prism_error *err)
{
    for (int b = 0; b < e->n_bands; b++)
        if (!e->out[b] && !atomic_load(&e->failed))
            return prism_set_error(err, PRISM_ERR_INVALID_ARG, name, 0, 0, "PNG: band %d of %d was never encoded", b,
                                   e->n_bands);
    /* The zlib stream: header (32 KiB window; FLEVEL 1, as zlib writes it
     * for level 2), the bands, the Adler-32 of all filtered rows. */
    unsigned char head[2] = {0x78, 0x5e}, tail[4];
    size_t len = sizeof head + sizeof tail, stride = (size_t)e->width * 3 + 1;
    uLong adler = e->adler[0];
    for (int b = 0; b < e->n_bands; b++) {
        len += e->out_len[b];
        if (b > 0) {
            int rows = (b + 1) * e->band_rows < e->height ? e->band_rows : e->height - b * e->band_rows;
            adler = adler32_combine(adler, e->adler[b], (z_off_t)(stride * (size_t)rows));
        }
    }
    for (int i = 0; i < 4; i++)
        tail[i] = (unsigned char)(adler >> (24 - 8 * i));
    const unsigned char **piece = malloc(((size_t)e->n_bands + 2) * sizeof *piece);
    size_t *piece_len = malloc(((size_t)e->n_bands + 2) * sizeof *piece_len);
    png_ctx ctx = {k, ""};
    png_structp png = atomic_load(&e->failed) || !piece || !piece_len
                          ? NULL
                          : png_create_write_struct(PNG_LIBPNG_VER_STRING, &ctx, png_on_error, png_on_warning);
    png_infop info = png ? png_create_info_struct(png) : NULL;
    prism_status st = PRISM_OK;
    if (!png || !info) {
        st = prism_set_error(err, PRISM_ERR_NOMEM, name, 0, 0, "out of memory encoding PNG");
    } else if (setjmp(png_jmpbuf(png))) {
        /* libpng reports errors by longjmp; everything it can fail on is in the branch below */
        if (!k->failed_errno) /* else the caller names the write error */
            st = prism_set_error(err, PRISM_ERR_IO, name, 0, 0, "PNG encoding failed: %s", ctx.msg);
    } else {
        png_set_write_fn(png, &ctx, png_on_write, png_on_flush);
        png_set_IHDR(png, info, (png_uint_32)e->width, (png_uint_32)e->height, 8, PNG_COLOR_TYPE_RGB,
                     PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
        if (!e->compat)
            png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
        png_write_info(png, info);
        piece[0] = head, piece_len[0] = sizeof head;
        for (int b = 0; b < e->n_bands; b++)
            piece[b + 1] = e->out[b], piece_len[b + 1] = e->out_len[b];
        piece[e->n_bands + 1] = tail, piece_len[e->n_bands + 1] = sizeof tail;
        write_idat(png, piece, piece_len, len);
        png_write_chunk(png, (png_const_bytep) "IEND", NULL, 0);
    }
    png_destroy_write_struct(&png, &info);
    free(piece), free(piece_len);
    return st;
}

typedef struct {
    image_png *e;
    const prism_image *img;
} png_of_image;

static void image_band(void *ctx, size_t job, int worker)
{
    png_of_image *p = ctx;
    size_t y0 = job * (size_t)p->e->band_rows;
    image_png_band(p->e, (int)job, p->img->pixels + y0 * (size_t)p->img->width * 3, worker);
}

prism_status image_write_png(image_sink *k, const prism_image *img, int compat, int n_threads, const char *name,
                             prism_error *err)
{
    image_png *e = image_png_begin(img->width, img->height, compat);
    if (!e)
        return prism_set_error(err, PRISM_ERR_NOMEM, name, 0, 0, "out of memory encoding PNG");
    png_of_image p = {e, img};
    parallel_for((size_t)e->n_bands, n_threads, image_band, &p);
    prism_status st = image_png_finish(e, k, name, err);
    image_png_free(e);
    return st;
}
