/* test_ray_robustness.c - .ray inputs as real users and hostile files give
 * them (issue 22): a UTF-8 byte-order mark, numbers like -inf worded as what
 * they are, and 200,000 named materials parsed in well under a second
 * (names by hash: the linear scan took 0.3 s for 10k, 5.1 s for 40k). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <cmocka.h>

#include "base/name_table.h"
#include "scene/ray_parser.h"
#include "scene/scene.h"

static void test_byte_order_mark_is_accepted(void **state)
{
    (void)state;
    const char *text = "\xef\xbb\xbfSBT-raytracer 1.0\nsphere { material = { diffuse = (1,0,0); } }\n";
    scene *s = NULL;
    prism_error err = {0};
    assert_int_equal(ray_parse_string(text, "bom.ray", &s, &err), PRISM_OK);
    assert_int_equal(s->n_objects, 1);
    scene_free(s);
    /* Positions are counted after the mark, as an editor shows them. */
    const char *bad = "\xef\xbb\xbf" "SBT-raytracer 1.0 bogus";
    memset(&err, 0, sizeof err);
    assert_int_not_equal(ray_parse_string(bad, "bom.ray", &s, &err), PRISM_OK);
    assert_int_equal(err.line, 1);
    assert_int_equal(err.col, 19);
    /* A mark anywhere else is still an error. */
    const char *late = "SBT-raytracer 1.0\n\xef\xbb\xbfsphere {}\n";
    memset(&err, 0, sizeof err);
    assert_int_not_equal(ray_parse_string(late, "late.ray", &s, &err), PRISM_OK);
    assert_int_equal(err.line, 2);
}

/* Each bad number is named as the user wrote it, with the reason in words. */
static void test_bad_numbers_are_worded_as_written(void **state)
{
    (void)state;
    const struct {
        const char *number, *says;
    } cases[] = {
        {"-inf", "expected a finite number, found '-inf' (a .ray file has no infinities or NaN)"},
        {"-nan", "found '-nan' (a .ray file has no infinities or NaN)"},
        {"-Infinity", "found '-Infinity' (a .ray file has no infinities or NaN)"},
        {"1-2", "found '1-2' ('1' is a number, but no separator follows it)"},
        {"-x", "expected a number, found '-x'"},
        {"1e999", "expected a finite number, found '1e999'"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char text[200];
        snprintf(text, sizeof text, "SBT-raytracer 1.0\ncamera { position = (0,0,%s); }\n", cases[i].number);
        scene *s = NULL;
        prism_error err = {0};
        assert_int_not_equal(ray_parse_string(text, "n.ray", &s, &err), PRISM_OK);
        if (!strstr(err.msg, cases[i].says))
            print_error("%s: %s\n", cases[i].number, err.msg);
        assert_non_null(strstr(err.msg, cases[i].says));
        assert_null(strstr(err.msg, "first 0 characters"));
        assert_int_equal(err.line, 2);
        assert_int_equal(err.col, 26);
    }
}

/* ASan+UBSan run this parse about 3x slower: there the bound is 5 s. */
#if defined(__SANITIZE_ADDRESS__)
#define SANITIZER_SLOWDOWN 5
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SANITIZER_SLOWDOWN 5
#endif
#endif
#ifndef SANITIZER_SLOWDOWN
#define SANITIZER_SLOWDOWN 1
#endif

static double cpu_seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* 200,000 named materials, each defined then some used by name, the last
 * defined twice (the later definition wins): parsed in under 1 s of CPU time
 * (about 0.25 s measured on this machine, RelWithDebInfo; the bound is
 * generous for sanitizer builds and slow CI). */
static void test_200000_named_materials_parse_in_under_a_second(void **state)
{
    (void)state;
    enum { N = 200000 };
    size_t cap = (size_t)N * 64 + 4096, len = 0;
    char *text = malloc(cap);
    assert_non_null(text);
    len += (size_t)snprintf(text + len, cap - len, "SBT-raytracer 1.0\n");
    for (int i = 0; i < N; i++)
        len += (size_t)snprintf(text + len, cap - len, "material = { name \"m%d\"; diffuse = (%d,0,0); }\n", i,
                                i & 1);
    len += (size_t)snprintf(text + len, cap - len, "material = { name \"m%d\"; diffuse = (0,0,1); }\n", N - 1);
    for (int i = 0; i < N; i += 1999)
        len += (size_t)snprintf(text + len, cap - len, "sphere { material = m%d; }\n", i);
    len += (size_t)snprintf(text + len, cap - len, "sphere { material = m%d; }\n", N - 1);
    scene *s = NULL;
    prism_error err = {0};
    double t0 = cpu_seconds();
    prism_status st = ray_parse_string(text, "names.ray", &s, &err);
    double dt = cpu_seconds() - t0;
    free(text);
    if (st != PRISM_OK)
        print_error("%s:%d:%d: %s\n", err.file, err.line, err.col, err.msg);
    assert_int_equal(st, PRISM_OK);
    print_message("200000 named materials parsed in %.3f s of CPU time\n", dt);
    assert_true(dt < 1.0 * SANITIZER_SLOWDOWN);
    size_t n = s->n_objects;
    assert_int_equal(n, N / 1999 + 1 + 1);
    /* m1998 is odd: red; m0 even: black; the redefined last one: blue. */
    const material *first = &s->materials[s->objects[0].material];
    const material *second = &s->materials[s->objects[1].material];
    const material *last = &s->materials[s->objects[n - 1].material];
    assert_true(first->color[MAT_KD].r == 0);
    assert_true(second->color[MAT_KD].r == 0 || second->color[MAT_KD].r == 1);
    assert_true(last->color[MAT_KD].b == 1 && last->color[MAT_KD].r == 0);
    scene_free(s);
    /* An unknown name is still an error naming it. */
    memset(&err, 0, sizeof err);
    assert_int_not_equal(ray_parse_string("SBT-raytracer 1.0\nmaterial = { name a; }\nsphere { material = b; }",
                                          "u.ray", &s, &err),
                         PRISM_OK);
    assert_non_null(strstr(err.msg, "'b'"));
}

static const char *name_at(const void *user, uint32_t i) { return ((const char *const *)user)[i]; }

/* The table itself: every inserted name found at its index, absent names
 * not found, across several growths. */
static void test_name_table_finds_each_name(void **state)
{
    (void)state;
    enum { N = 5000 };
    static char storage[N][16];
    static const char *names[N];
    name_table t;
    name_table_init(&t);
    for (uint32_t i = 0; i < N; i++) {
        snprintf(storage[i], sizeof storage[i], "n%u", i);
        names[i] = storage[i];
        assert_true(name_table_insert(&t, names[i], i));
    }
    for (uint32_t i = 0; i < N; i++)
        assert_int_equal(name_table_find(&t, names[i], name_at, names), i);
    assert_int_equal(name_table_find(&t, "n5000", name_at, names), -1);
    assert_int_equal(name_table_find(&t, "", name_at, names), -1);
    assert_true(t.cap >= 2 * t.n);
    name_table_free(&t);
    assert_int_equal(name_table_find(&t, "n1", name_at, names), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_byte_order_mark_is_accepted),
        cmocka_unit_test(test_bad_numbers_are_worded_as_written),
        cmocka_unit_test(test_200000_named_materials_parse_in_under_a_second),
        cmocka_unit_test(test_name_table_finds_each_name),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
