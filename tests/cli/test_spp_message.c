/* test_spp_message.c - `prism render --spp N` says on stderr how many samples
 * it takes when N is not a square (stratified sampling rounds it to the
 * nearest square), and that --compat ignores --spp; a square says nothing. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <string.h>

#include "cli/proc_util.h"

static const char *render(const char *dir, const char *spp, int compat)
{
    char out[512], err[512];
    snprintf(out, sizeof out, "%s/out.png", dir);
    snprintf(err, sizeof err, "%s/err.txt", dir);
    char *argv[] = {PRISM_BIN, "render", "--width", "16", "--quiet", "--spp", (char *)spp, "-o", out,
                    compat ? "--compat" : NULL, NULL};
    assert_int_equal(pu_run(argv, NULL, err, 60), 0);
    assert_true(pu_exists(out));
    return pu_slurp(err);
}

static void test_spp_messages(void **state)
{
    (void)state;
    char dir[256];
    pu_tempdir(dir, sizeof dir, "spp");
    const char *e = render(dir, "2", 0);
    assert_int_equal(pu_count_lines(e), 1);
    assert_non_null(strstr(e, "--spp 2 is not a square: taking 1 sample per pixel"));
    e = render(dir, "3", 0);
    assert_non_null(strstr(e, "--spp 3 is not a square: taking 4 samples per pixel"));
    e = render(dir, "8", 0);
    assert_non_null(strstr(e, "taking 9 samples per pixel (the nearest square, 3 x 3 strata)"));
    e = render(dir, "9", 0);
    assert_int_equal(pu_count_lines(e), 0);
    e = render(dir, "4", 1);
    assert_int_equal(pu_count_lines(e), 1);
    assert_non_null(strstr(e, "--compat"));
    assert_non_null(strstr(e, "--spp 4 is ignored"));
    e = render(dir, "1", 1);
    assert_int_equal(pu_count_lines(e), 0);
    pu_rmtree(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_spp_messages)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
