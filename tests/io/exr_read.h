/* exr_read.h - reading an OpenEXR file back with OpenEXR's own C library
 * (OpenEXRCore's decoder, independent of the writer's code path), for the
 * tests of image_exr.c and of `prism render -o x.exr`. Header-only. */
#ifndef PRISM_TESTS_EXR_READ_H
#define PRISM_TESTS_EXR_READ_H

#include <openexr.h>
#include <stdlib.h>
#include <string.h>

/* The R, G, B channels of the file's first part as interleaved floats (top
 * row first), their stored type in *type (EXR_PIXEL_HALF/FLOAT, -1 when they
 * differ) and the channel count in *n_channels. NULL on any failure. */
static float *exr_read_rgb(const char *path, int *width, int *height, int *type, int *n_channels)
{
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.flags = EXR_CONTEXT_FLAG_STRICT_HEADER;
    exr_context_t c = NULL;
    if (exr_start_read(&c, path, &init) != EXR_ERR_SUCCESS)
        return NULL;
    exr_attr_box2i_t dw;
    const exr_attr_chlist_t *chans = NULL;
    int lines = 0;
    float *px = NULL;
    if (exr_get_data_window(c, 0, &dw) != EXR_ERR_SUCCESS || exr_get_channels(c, 0, &chans) != EXR_ERR_SUCCESS ||
        exr_get_scanlines_per_chunk(c, 0, &lines) != EXR_ERR_SUCCESS)
        goto done;
    int w = dw.max.x - dw.min.x + 1, h = dw.max.y - dw.min.y + 1;
    *n_channels = chans->num_channels;
    *type = chans->num_channels ? (int)chans->entries[0].pixel_type : -1;
    for (int i = 1; i < chans->num_channels; i++)
        if ((int)chans->entries[i].pixel_type != *type)
            *type = -1;
    px = calloc((size_t)w * (size_t)h * 3, sizeof *px);
    exr_decode_pipeline_t dec = EXR_DECODE_PIPELINE_INITIALIZER;
    int started = 0, ok = px != NULL;
    for (int y = dw.min.y; ok && y <= dw.max.y; y += lines) {
        exr_chunk_info_t ci;
        ok = exr_read_scanline_chunk_info(c, 0, y, &ci) == EXR_ERR_SUCCESS;
        if (ok)
            ok = (started ? exr_decoding_update(c, 0, &ci, &dec) : exr_decoding_initialize(c, 0, &ci, &dec)) ==
                 EXR_ERR_SUCCESS;
        if (!ok)
            break;
        for (int k = 0; k < dec.channel_count; k++) {
            exr_coding_channel_info_t *ch = &dec.channels[k];
            const char *name = ch->channel_name;
            int at = !strcmp(name, "R") ? 0 : !strcmp(name, "G") ? 1 : !strcmp(name, "B") ? 2 : -1;
            ch->decode_to_ptr = at < 0 ? NULL
                                       : (uint8_t *)(px + (size_t)(ci.start_y - dw.min.y) * (size_t)w * 3 + (size_t)at);
            ch->user_pixel_stride = 3 * sizeof(float);
            ch->user_line_stride = 3 * (int32_t)sizeof(float) * w;
            ch->user_data_type = EXR_PIXEL_FLOAT;
            ch->user_bytes_per_element = 4;
        }
        if (!started)
            ok = exr_decoding_choose_default_routines(c, 0, &dec) == EXR_ERR_SUCCESS;
        started = 1;
        ok = ok && exr_decoding_run(c, 0, &dec) == EXR_ERR_SUCCESS;
    }
    if (started)
        exr_decoding_destroy(c, &dec);
    if (!ok) {
        free(px);
        px = NULL;
    }
    *width = w;
    *height = h;
done:
    exr_finish(&c);
    return px;
}

/* Whether h (a half stored and read back) is within half precision of x:
 * round to nearest leaves at most half an ulp, 2^-11 relative for normal
 * halves, 2^-25 absolute among the subnormals; beyond 65504 it is infinite. */
static int exr_within_half(float x, float h)
{
    if (x != x)
        return h != h;
    double ax = x < 0 ? -(double)x : x;
    if (ax >= 65520.0)
        return h == (x < 0 ? -1.0f / 0.0f : 1.0f / 0.0f);
    double d = (double)h - (double)x;
    if (d < 0)
        d = -d;
    return d <= (ax >= 6.103515625e-05 ? ax * 0x1p-11 : 0x1p-25);
}

#endif
