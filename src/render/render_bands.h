/* render_bands.h - a render that hands its rows over band by band as it
 * finishes them instead of holding the whole float image (render.c), for
 * the writers that encode rows as they come (prism_render_write). */
#ifndef PRISM_RENDER_BANDS_H
#define PRISM_RENDER_BANDS_H

#include "../scene/scene.h"
#include "prism.h"

/* Band b's rows, from the region's top: rows b * band_rows .. (b + 1) *
 * band_rows - 1 (fewer in the last band), 3 floats a pixel, the region's
 * width a row, one row after the other; worker: the calling thread's number
 * (below opt->n_threads' count), no two calls of one worker at once. The
 * rows are valid during the call only. */
typedef void (*render_band_fn)(void *user, int band, const float *rows, int worker);

/* prism_render's pixels (the same bits), each band handed to fn once, from
 * whichever thread finishes its last tile, in no fixed order. band_rows: a
 * positive multiple of the 32-row tiles. Not with caustics (their passes
 * add to the whole image). The memory: a band's buffer for each band being
 * rendered at once (a few more than the threads), reused. Stops as
 * prism_render does on opt->cancel (PRISM_ERR_INTERRUPTED: then some bands
 * were never handed over). */
prism_status render_bands(const scene *s, const prism_render_options *opt, int band_rows, render_band_fn fn,
                          void *user, prism_error *err);

#endif
