/* test_cancel.c - prism_render_options.cancel is an atomic_int that another
 * thread sets while the render's workers read it: the render stops with
 * PRISM_ERR_INTERRUPTED; a cancel flag left at 0 changes nothing. Built also
 * under ThreadSanitizer (test_cancel_tsan, when the compiler has it), which
 * must report no race. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdatomic.h>
#include <string.h>

#include "prism.h"

/* Set from the progress callback, i.e. from a render thread, after the
 * first tile: the other workers read it concurrently. */
static void cancel_after_first_tile(void *user, int done, int total)
{
    (void)total;
    if (done >= 1)
        atomic_store((atomic_int *)user, 1);
}

static void options(prism_render_options *opt)
{
    prism_render_options_default(opt);
    opt->width = 192, opt->height = 144, opt->n_threads = 4, opt->max_depth = 2;
}

static void test_cancel_stops_the_render(void **state)
{
    (void)state;
    prism_error err = {0};
    prism_scene *s = NULL;
    assert_int_equal(prism_scene_create_default(&s, &err), PRISM_OK);
    atomic_int cancel;
    atomic_init(&cancel, 0);
    prism_render_options opt;
    options(&opt);
    opt.cancel = &cancel;
    opt.progress = cancel_after_first_tile;
    opt.progress_user = &cancel;
    prism_image *img = NULL;
    assert_int_equal(prism_render(s, &opt, &img, &err), PRISM_ERR_INTERRUPTED);
    assert_null(img);
    assert_int_equal(err.code, PRISM_ERR_INTERRUPTED);
    prism_scene_free(s);
}

static void test_unset_cancel_changes_nothing(void **state)
{
    (void)state;
    prism_error err = {0};
    prism_scene *s = NULL;
    assert_int_equal(prism_scene_create_default(&s, &err), PRISM_OK);
    atomic_int cancel;
    atomic_init(&cancel, 0);
    prism_render_options opt;
    options(&opt);
    prism_image *a = NULL, *b = NULL;
    assert_int_equal(prism_render(s, &opt, &a, &err), PRISM_OK);
    opt.cancel = &cancel;
    assert_int_equal(prism_render(s, &opt, &b, &err), PRISM_OK);
    assert_memory_equal(a->pixels, b->pixels, sizeof(float) * 3 * (size_t)a->width * (size_t)a->height);
    prism_image_free(a);
    prism_image_free(b);
    prism_scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_cancel_stops_the_render),
                                       cmocka_unit_test(test_unset_cancel_changes_nothing)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
