/* render_write.c - prism_render_write (prism.h): a render whose PNG is
 * encoded band by band as the render finishes them (render_bands and
 * image_png_band), so that the float image is never held whole: the first
 * touch of its fresh pages was 2-4% of a render on the virtual machines
 * measured, and its size grows with the image (docs/performance.md, "The
 * eye rays' set-up in AVX-512, and the film streamed into the PNG (session
 * 18)"). */
#include <stdbool.h>

#include "../base/error.h"
#include "../io/image_io.h"
#include "render_bands.h"

static void png_band(void *user, int band, const float *rows, int worker)
{
    image_png_band(user, band, rows, worker);
}

static prism_status png_finish(image_sink *k, void *ctx, const char *name, prism_error *err)
{
    return image_png_finish(ctx, k, name, err);
}

/* The render, then the whole image written. */
static prism_status render_then_write(const prism_scene *s, const prism_render_options *opt,
                                      const prism_image_write_options *wo, const char *path, FILE *fp,
                                      prism_error *err)
{
    prism_image *img = NULL;
    prism_status st = prism_render(s, opt, &img, err);
    if (st == PRISM_OK)
        st = fp ? prism_image_write_stream(img, fp, path, wo, err) : prism_image_write_with(img, path, wo, err);
    prism_image_free(img);
    return st;
}

prism_status prism_render_write(const prism_scene *s, const prism_render_options *opt,
                                const prism_image_write_options *wo, const char *path, FILE *fp, prism_error *err)
{
    if (!s || !opt || !wo || (!path && !fp))
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, path, 0, 0, "prism_render_write: NULL argument");
    const char *name = path ? path : "(stream)";
    prism_image_write_options o = *wo;
    prism_status st = fp ? PRISM_OK : image_write_options_for(path, wo, &o, err);
    if (st == PRISM_OK)
        st = image_write_options_check(&o, name, err);
    if (st != PRISM_OK)
        return st;
    if (o.format != PRISM_FORMAT_PNG || opt->caustics)
        return render_then_write(s, opt, &o, name, fp, err);
    bool region = opt->region[0] || opt->region[1] || opt->region[2] || opt->region[3];
    int width = region ? opt->region[2] - opt->region[0] : opt->width;
    int height = region ? opt->region[3] - opt->region[1] : opt->height;
    if (width <= 0 || height <= 0) /* (prism_render names the bad size or region) */
        return render_then_write(s, opt, &o, name, fp, err);
    image_png *e = image_png_begin(width, height, o.compat_quantize);
    if (!e)
        return prism_set_error(err, PRISM_ERR_NOMEM, name, 0, 0, "out of memory encoding PNG");
    st = render_bands(s, opt, image_png_band_rows(width), png_band, e, err);
    if (st == PRISM_OK)
        st = fp ? image_encode_stream(fp, name, png_finish, e, err) : image_encode_file(path, png_finish, e, err);
    image_png_free(e);
    return st;
}
