/* image_exr.c - OpenEXR output through the library's own C API (OpenEXRCore):
 * one scan-line part, channels R, G, B of the linear radiance as 16-bit half
 * (OpenEXR's rounding) or 32-bit float (the bits of the image), ZIP
 * compression. The file is assembled in memory and then written through the
 * sink in order: OpenEXR writes the chunk offset table last but places it
 * before the chunks, which a pipe or standard output cannot take, and a
 * write error is then the sink's, with its errno, like every other format. */
#include <openexr.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../base/error.h"
#include "image_io.h"

/* The file as OpenEXR writes it: at offsets, which may come back to earlier ones. */
typedef struct {
    unsigned char *data;
    size_t len, cap;
    int out_of_memory;
    char message[256]; /* the library's first error message */
} exr_buffer;

static int64_t on_write(exr_const_context_t ctxt, void *user, const void *buf, uint64_t size, uint64_t offset,
                        exr_stream_error_func_ptr_t error_cb)
{
    exr_buffer *b = user;
    if (offset > SIZE_MAX / 2 || size > SIZE_MAX / 2 - offset) {
        b->out_of_memory = 1;
        return error_cb(ctxt, EXR_ERR_OUT_OF_MEMORY, "EXR file too large"), -1;
    }
    size_t end = (size_t)(offset + size);
    if (end > b->cap) {
        size_t cap = b->cap ? b->cap : 1 << 16;
        while (cap < end)
            cap *= 2;
        unsigned char *grown = realloc(b->data, cap);
        if (!grown) {
            b->out_of_memory = 1;
            return error_cb(ctxt, EXR_ERR_OUT_OF_MEMORY, "out of memory"), -1;
        }
        if (cap > b->len)
            memset(grown + b->len, 0, cap - b->len);
        b->data = grown;
        b->cap = cap;
    }
    memcpy(b->data + offset, buf, (size_t)size);
    if (end > b->len)
        b->len = end;
    return (int64_t)size;
}

/* OpenEXR would print its messages on stderr; the first one becomes ours. */
static void on_error(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
    void *user = NULL;
    if (exr_get_user_data(ctxt, &user) != EXR_ERR_SUCCESS || !user)
        return;
    exr_buffer *b = user;
    if (!b->message[0])
        snprintf(b->message, sizeof b->message, "%s", msg && msg[0] ? msg : exr_get_default_error_message(code));
}

/* The scan lines from start_y on (the chunk's height) as the encoder reads
 * them: R, G and B interleaved in the image's rows, converted by OpenEXR to
 * the channel's type. */
static void point_channels(exr_encode_pipeline_t *enc, const prism_image *img, int start_y)
{
    for (int c = 0; c < enc->channel_count; c++) {
        exr_coding_channel_info_t *ch = &enc->channels[c];
        const char *name = ch->channel_name;
        int offset = name[0] == 'R' ? 0 : name[0] == 'G' ? 1 : 2;
        ch->user_data_type = EXR_PIXEL_FLOAT;
        ch->user_bytes_per_element = 4;
        ch->user_pixel_stride = 3 * (int32_t)sizeof(float);
        ch->user_line_stride = 3 * (int32_t)sizeof(float) * img->width;
        ch->encode_from_ptr = (const uint8_t *)(img->pixels + ((size_t)start_y * (size_t)img->width * 3 + (size_t)offset));
    }
}

prism_status image_write_exr(image_sink *k, const prism_image *img, int use_float, const char *name, prism_error *err)
{
    exr_buffer b;
    memset(&b, 0, sizeof b);
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.user_data = &b;
    init.write_fn = on_write;
    init.error_handler_fn = on_error;
    exr_context_t ctxt = NULL;
    exr_encode_pipeline_t enc;
    memset(&enc, 0, sizeof enc);
    int have_encoder = 0, part = 0, lines = 0;
    exr_pixel_type_t type = use_float ? EXR_PIXEL_FLOAT : EXR_PIXEL_HALF;
    exr_result_t r = exr_start_write(&ctxt, name, EXR_WRITE_FILE_DIRECTLY, &init);
    if (r == EXR_ERR_SUCCESS)
        r = exr_add_part(ctxt, "", EXR_STORAGE_SCANLINE, &part);
    if (r == EXR_ERR_SUCCESS)
        r = exr_initialize_required_attr_simple(ctxt, part, img->width, img->height, EXR_COMPRESSION_ZIP);
    for (const char *ch = "RGB"; *ch && r == EXR_ERR_SUCCESS; ch++) {
        char channel[2] = {*ch, 0};
        r = exr_add_channel(ctxt, part, channel, type, EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1);
    }
    if (r == EXR_ERR_SUCCESS)
        r = exr_attr_set_string(ctxt, part, "software", "prism " PRISM_VERSION_STRING);
    if (r == EXR_ERR_SUCCESS)
        r = exr_write_header(ctxt);
    if (r == EXR_ERR_SUCCESS)
        r = exr_get_scanlines_per_chunk(ctxt, part, &lines);
    for (int y = 0; y < img->height && r == EXR_ERR_SUCCESS; y += lines) {
        exr_chunk_info_t chunk;
        r = exr_write_scanline_chunk_info(ctxt, part, y, &chunk);
        if (r != EXR_ERR_SUCCESS)
            break;
        r = have_encoder ? exr_encoding_update(ctxt, part, &chunk, &enc)
                         : exr_encoding_initialize(ctxt, part, &chunk, &enc);
        if (r != EXR_ERR_SUCCESS)
            break;
        point_channels(&enc, img, chunk.start_y);
        if (!have_encoder)
            r = exr_encoding_choose_default_routines(ctxt, part, &enc);
        have_encoder = 1;
        if (r == EXR_ERR_SUCCESS)
            r = exr_encoding_run(ctxt, part, &enc);
    }
    if (have_encoder)
        exr_encoding_destroy(ctxt, &enc);
    exr_result_t fr = ctxt ? exr_finish(&ctxt) : EXR_ERR_SUCCESS;
    if (r == EXR_ERR_SUCCESS)
        r = fr;
    prism_status st = PRISM_OK;
    if (b.out_of_memory || r == EXR_ERR_OUT_OF_MEMORY)
        st = prism_set_error(err, PRISM_ERR_NOMEM, name, 0, 0, "out of memory encoding OpenEXR");
    else if (r != EXR_ERR_SUCCESS)
        st = prism_set_error(err, PRISM_ERR_IO, name, 0, 0, "OpenEXR encoding failed: %s",
                             b.message[0] ? b.message : exr_get_default_error_message(r));
    else
        image_sink_write(k, b.data, b.len);
    free(b.data);
    return st;
}
