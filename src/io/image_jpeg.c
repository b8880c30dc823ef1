/* image_jpeg.c - JPEG (JFIF, baseline, sRGB) output through libjpeg(-turbo).
 * The rows are the same 8-bit codes as PNG's. From quality 90 up the colour
 * is kept at full resolution (4:4:4), below it halved both ways (4:2:0), as
 * ImageMagick does: the thin bright edges of a render are what subsampling
 * smears. Huffman tables are optimised (smaller files, same pixels). The
 * bytes go through the sink, so a write error keeps its errno; libjpeg's own
 * errors come back by longjmp with its message, never printed. */
#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>

#include <jpeglib.h>

#include "../base/error.h"
#include "image_io.h"

typedef struct {
    struct jpeg_error_mgr pub;
    jmp_buf jump;
    char message[JMSG_LENGTH_MAX];
} jpeg_failure;

enum { JPEG_BUFFER = 1 << 16 };

typedef struct {
    struct jpeg_destination_mgr pub;
    image_sink *k;
    JOCTET buffer[JPEG_BUFFER];
} jpeg_sink;

static void on_error(j_common_ptr cinfo)
{
    jpeg_failure *f = (jpeg_failure *)cinfo->err;
    cinfo->err->format_message(cinfo, f->message);
    longjmp(f->jump, 1);
}

static void on_message(j_common_ptr cinfo) { (void)cinfo; } /* warnings: no stderr from a library */

static void on_init(j_compress_ptr cinfo)
{
    jpeg_sink *d = (jpeg_sink *)cinfo->dest;
    d->pub.next_output_byte = d->buffer;
    d->pub.free_in_buffer = JPEG_BUFFER;
}

static boolean on_full(j_compress_ptr cinfo)
{
    jpeg_sink *d = (jpeg_sink *)cinfo->dest;
    image_sink_write(d->k, d->buffer, JPEG_BUFFER);
    if (d->k->failed_errno)
        longjmp(((jpeg_failure *)cinfo->err)->jump, 1); /* the sink holds the cause */
    d->pub.next_output_byte = d->buffer;
    d->pub.free_in_buffer = JPEG_BUFFER;
    return TRUE;
}

static void on_term(j_compress_ptr cinfo)
{
    jpeg_sink *d = (jpeg_sink *)cinfo->dest;
    image_sink_write(d->k, d->buffer, JPEG_BUFFER - d->pub.free_in_buffer);
}

prism_status image_write_jpeg(image_sink *k, const prism_image *img, int compat, int quality, const char *name,
                              prism_error *err)
{
    struct jpeg_compress_struct cinfo;
    jpeg_failure failure;
    jpeg_sink *dest = malloc(sizeof *dest);
    unsigned char *row = malloc((size_t)img->width * 3);
    if (!dest || !row) {
        free(dest);
        free(row);
        return prism_set_error(err, PRISM_ERR_NOMEM, name, 0, 0, "out of memory encoding JPEG");
    }
    cinfo.err = jpeg_std_error(&failure.pub);
    failure.pub.error_exit = on_error;
    failure.pub.output_message = on_message;
    failure.message[0] = 0;
    if (setjmp(failure.jump)) {
        jpeg_destroy_compress(&cinfo);
        free(dest);
        free(row);
        if (k->failed_errno)
            return PRISM_OK; /* the caller names the write error */
        return prism_set_error(err, PRISM_ERR_IO, name, 0, 0, "JPEG encoding failed: %s", failure.message);
    }
    jpeg_create_compress(&cinfo);
    dest->k = k;
    dest->pub.init_destination = on_init;
    dest->pub.empty_output_buffer = on_full;
    dest->pub.term_destination = on_term;
    cinfo.dest = &dest->pub;
    cinfo.image_width = (JDIMENSION)img->width;
    cinfo.image_height = (JDIMENSION)img->height;
    cinfo.input_components = 3;
    cinfo.in_color_space = JCS_RGB;
    jpeg_set_defaults(&cinfo);
    jpeg_set_quality(&cinfo, quality, TRUE);
    if (quality >= 90)
        cinfo.comp_info[0].h_samp_factor = cinfo.comp_info[0].v_samp_factor = 1;
    cinfo.optimize_coding = TRUE;
    jpeg_start_compress(&cinfo, TRUE);
    for (int y = 0; y < img->height; y++) {
        image_encode_row(img, y, compat, row);
        JSAMPROW rows[1] = {row};
        jpeg_write_scanlines(&cinfo, rows, 1);
    }
    jpeg_finish_compress(&cinfo);
    jpeg_destroy_compress(&cinfo);
    free(dest);
    free(row);
    return PRISM_OK;
}
