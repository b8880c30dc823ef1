/* test_ray_number.c - the .ray lexer's fast number conversion
 * (ray_decimal_exact in scene/ray_lexer.c) against the C library's strtod:
 * whenever the fast path takes a number run, strtod must read the whole run
 * and give the same double, bit for bit (the sign of zero included). Edge
 * cases, random runs over the lexer's number alphabet [0-9.e-], and random
 * doubles printed as the course's exporters print them; the plain decimals
 * of a mesh must all take the fast path. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "scene/ray_lexer.h"

static uint64_t rng_state = 0x9e3779b97f4a7c15u;

static uint64_t next_u64(void) /* splitmix64: reproducible across runs */
{
    uint64_t z = (rng_state += 0x9e3779b97f4a7c15u);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
    return z ^ (z >> 31);
}

static long n_fast, n_checked;

/* If the fast path takes s, strtod agrees exactly. Returns whether it took it. */
static int check_run(const char *s)
{
    size_t n = strlen(s);
    double fast = 12345.678;
    n_checked++;
    if (!ray_decimal_exact(s, n, &fast)) {
        assert_true(fast == 12345.678); /* untouched */
        return 0;
    }
    n_fast++;
    char *end = NULL;
    double ref = strtod(s, &end);
    if (end != s + n || memcmp(&ref, &fast, sizeof ref) != 0) {
        print_error("'%s': fast %.17g, strtod %.17g (consumed %d of %zu)\n", s, fast, ref, (int)(end - s), n);
        fail();
    }
    return 1;
}

static void test_edge_cases(void **state)
{
    (void)state;
    static const char *const taken[] = {
        "0", "-0", "0.", ".0", "-.0", "-0.", "00", "1", "-1", "5.", ".5", "-.5", "0.1", "0.2", "0.3", "-0.524042",
        "0.684751", "9007199254740992", "-9007199254740992", "1e22", "1e-22", "-1e22", "1e0", "1e-0", "0e5", "123456789e-22", "1.5e3", "2.5e-3", "00000123.4500000", "0.0000000000000000000001",
        "1e0000000000000000001", "999999999999999e7", "25.6", "128", "-3.14159265358979"};
    for (size_t i = 0; i < sizeof taken / sizeof taken[0]; i++)
        if (!check_run(taken[i])) {
            print_error("'%s' should take the fast path\n", taken[i]);
            fail();
        }
    /* Errors, and values the fast path must leave to strtod. */
    static const char *const left[] = {
        "", "-", ".", "-.", "e", "e5", "-e5", "1e", "1e-", "1-2", "--1", "1.2.3", "1e5e5", "1e5.", "1e-5-",
        "1..", "..1", "1.e", ".e1", "-1-", "1e--5", "9007199254740993", "12345678901234567890",
        "123456789012345678901", "1e23", "1e-23", "1.7976931348623157e308", "4.9e-324",
        "2.2250738585072014e-308", "1e400", "1e-400", "0.00000000000000000000001", "1e99999999999",
        "0e-99999999", "4503599627370497.5", "0.30000000000000004", "1.000000000000000000"};
    for (size_t i = 0; i < sizeof left / sizeof left[0]; i++)
        if (check_run(left[i])) {
            print_error("'%s' should be left to strtod\n", left[i]);
            fail();
        }
}

/* Random runs of the number alphabet: every form, malformed ones included. */
static void test_random_runs(void **state)
{
    (void)state;
    /* with the bytes beside the digits ('/' 0x2f, ':' 0x3a), which the 8-byte digit test must refuse */
    static const char alphabet[] = "0123456789.-e000111999:/";
    char buf[40];
    long fast0 = n_fast;
    for (int k = 0; k < 2000000; k++) {
        int len = 1 + (int)(next_u64() % 24);
        for (int i = 0; i < len; i++)
            buf[i] = alphabet[next_u64() % (sizeof alphabet - 1)];
        buf[len] = '\0';
        check_run(buf);
    }
    assert_true(n_fast - fast0 > 10000); /* the check has teeth */
}

/* A printed double: %.Ng, %.Nf or %.Ne with the '+' of the exponent
 * removed (the lexer's alphabet has none). */
static void format_double(char *buf, size_t size, double v, int style, int prec)
{
    char tmp[512];
    static const char *const fmts[] = {"%.*g", "%.*f", "%.*e"};
    snprintf(tmp, sizeof tmp, fmts[style], prec, v);
    size_t j = 0;
    for (size_t i = 0; tmp[i] && j + 1 < size; i++)
        if (tmp[i] != '+')
            buf[j++] = tmp[i];
    buf[j] = '\0';
}

static void test_random_doubles(void **state)
{
    (void)state;
    char buf[600];
    for (int k = 0; k < 1000000; k++) {
        uint64_t bits = next_u64();
        double v;
        switch (k % 4) {
        case 0: memcpy(&v, &bits, sizeof v); break;                     /* any double */
        case 1: v = (double)(int64_t)bits / 9.2233720368547758e18 * 1e3; break; /* scene-sized */
        case 2: v = ldexp((double)(bits >> 11), (int)(bits % 120) - 110); break; /* wide range */
        default: v = (double)(int64_t)(bits >> 20) * 1e-6; break;       /* six decimals */
        }
        if (!isfinite(v))
            continue;
        int style = (int)(next_u64() % 3), prec = (int)(next_u64() % 20);
        if (style == 1 && fabs(v) > 1e30)
            style = 0;
        format_double(buf, sizeof buf, v, style, prec);
        check_run(buf);
    }
}

/* What the course's exporters write: six decimals, the values of a mesh.
 * Every one must take the fast path (that is the point of it). */
static void test_mesh_values_are_fast(void **state)
{
    (void)state;
    char buf[64];
    for (int k = 0; k < 200000; k++) {
        double v = ((double)(next_u64() % 20000001) - 10000000) * 1e-6 * (k % 2 ? 1 : 100);
        snprintf(buf, sizeof buf, k % 3 ? "%f" : "%g", v);
        if (!check_run(buf)) {
            print_error("'%s' did not take the fast path\n", buf);
            fail();
        }
    }
}

/* ray_lexer_number_list (its one-pass reading of plain decimals, the run
 * by run path for the rest) against ray_decimal_exact on each run: a list
 * is taken whole, with the same doubles bit for bit and each number's
 * offset, exactly when every run is one the exact path takes; otherwise
 * the count is 0 and the lexer is untouched. */
static void test_number_lists_agree_with_run_by_run(void **state)
{
    (void)state;
    /* with the bytes beside the digits ('/' 0x2f, ':' 0x3a), which the 8-byte digit test must refuse */
    static const char alphabet[] = "0123456789.-e000111999:/";
    static const char *const seps[] = {",", ", ", " ,", " ,\n  ", "\t,\t"};
    char buf[4096];
    long taken = 0, refused = 0;
    for (int k = 0; k < 300000; k++) {
        int n = 1 + (int)(next_u64() % 6);
        size_t len = 0, starts[8], lens[8];
        for (int i = 0; i < n; i++) {
            if (i > 0) {
                const char *sep = seps[next_u64() % 5];
                memcpy(buf + len, sep, strlen(sep));
                len += strlen(sep);
            }
            starts[i] = len;
            uint64_t r = next_u64();
            if (r % 4 == 0) { /* a mesh's six decimals */
                len += (size_t)snprintf(buf + len, 64, "%f", ((double)(r >> 8 & 0xffffff) - 8e6) * 1e-6);
            } else if (r % 4 == 1 && (r >> 40) % 3 == 0) { /* fractions of 18 to 26 decimals: 10^-22 is the last exact */
                size_t f = 18 + (r >> 8) % 9;
                len += (size_t)snprintf(buf + len, 64, "%s0.", (r >> 20) & 1 ? "-" : "");
                for (size_t j = 0; j + 1 < f; j++)
                    buf[len++] = (r >> 21) & 1 ? '0' : (char)('0' + next_u64() % 10);
                buf[len++] = (char)('1' + next_u64() % 9);
            } else if (r % 97 == 1) { /* runs as long as RAY_MAX_TOKEN and around it */
                size_t z = RAY_MAX_TOKEN - 2 + (r >> 8) % 4;
                memset(buf + len, '0', z);
                buf[len + z] = '1';
                len += z + 1;
            } else {
                int m = 1 + (int)((r >> 8) % 12);
                for (int j = 0; j < m; j++)
                    buf[len++] = alphabet[next_u64() % (sizeof alphabet - 1)];
            }
            lens[i] = len - starts[i];
        }
        bool closed = next_u64() % 16 != 0;
        if (closed) {
            memcpy(buf + len, " ) x", 4);
            len += 4;
        }
        bool want_ok = closed;
        double want[8];
        for (int i = 0; i < n; i++)
            want_ok = want_ok && lens[i] < RAY_MAX_TOKEN && ray_decimal_exact(buf + starts[i], lens[i], &want[i]);
        ray_lexer lx;
        prism_error err = {0};
        ray_lexer_init(&lx, buf, len, "t", &err);
        ray_lexer before = lx;
        double got[8];
        size_t at[8];
        size_t count = ray_lexer_number_list(&lx, got, at, 8);
        if (want_ok) {
            taken++;
            assert_int_equal(count, (size_t)n);
            for (int i = 0; i < n; i++) {
                if (memcmp(&got[i], &want[i], sizeof got[i]) != 0 || at[i] != starts[i]) {
                    print_error("'%.*s' in '%.*s': %a at %zu, want %a at %zu\n", (int)lens[i], buf + starts[i],
                                (int)len, buf, got[i], at[i], want[i], starts[i]);
                    fail();
                }
            }
            assert_int_equal(buf[lx.pos - 1], ')');
        } else {
            refused++;
            assert_int_equal(count, 0);
            assert_int_equal(lx.pos, before.pos);
            assert_int_equal(lx.line, before.line);
        }
    }
    assert_true(taken > 30000 && refused > 30000); /* both outcomes are exercised */
}

/* ray_lexer_tuples against the tuple by tuple reading it replaces ('(' by
 * ray_lexer_take, the numbers by ray_lexer_number_list, the range, then
 * ',' by ray_lexer_take): the same count, doubles bit for bit, end flag
 * and lexer place and line, over runs of 1 to 12 tuples of 2 and 3 numbers
 * with blanks and newlines anywhere, capacities below and above the run,
 * and runs broken by a tuple of too few or too many numbers, a number the
 * exact path refuses, a value beyond the limit, a comment, a missing '(',
 * a ' ' or ';' for a ',' between numbers or no ',' after a tuple, or the
 * end of the text; and a third of the runs as a face's indices (whole,
 * below UINT32_MAX, with each number's offset against number_list's). */
static void test_tuple_runs_agree_with_tuple_by_tuple(void **state)
{
    (void)state;
    static const char *const blanks[] = {"", "", " ", "\n", " \n\t", "\r\n  "};
    static const char *const odd[] = {"1-2", "1e400", "/* c */1", "x", "", "3e13", ".", "--1", "0.5e"};
    char buf[8192];
    long ended = 0, stopped = 0, full = 0;
    static const char *const indices[] = {"0", "-0", "7", "12", "4294967294", "4294967295", "5e9", "1.5", "-3",
                                          "7e0", "2.0", "0.", "100"};
    for (int round = 0; round < 60000; round++) {
        int arity = 2 + (int)(next_u64() % 2), tuples = 1 + (int)(next_u64() % 12);
        bool whole = round % 3 == 0; /* a face's indices, with their offsets */
        size_t len = 0;
#define B() (len += (size_t)snprintf(buf + len, sizeof buf - len, "%s", blanks[next_u64() % 6]))
        B();
        int bad_at = next_u64() % 3 == 0 ? (int)(next_u64() % (unsigned)tuples) : -1; /* a third of the runs broken */
        for (int t = 0; t < tuples; t++) {
            int bad = t == bad_at ? (int)(next_u64() % 13) : -1, n = arity;
            if (bad == 0)
                n = arity - 1;
            else if (bad == 1)
                n = arity + 1;
            if (bad != 2)
                buf[len++] = '(';
            for (int j = 0; j < n; j++) {
                B();
                if (j > 0)
                    buf[len++] = bad == 12 && j == n - 1 ? " ;"[next_u64() % 2] : ',', B(); /* no ',' */
                uint64_t q = next_u64();
                if (whole && !(bad >= 3 && bad < 12))
                    len += (size_t)snprintf(buf + len, sizeof buf - len, "%s",
                                            q % 4 ? indices[q % 3 == 0 ? 0 : 2 + (q >> 8) % 2]
                                                  : indices[(q >> 8) % 13]);
                else if (bad >= 3 && bad < 12 && j == (int)(q % (unsigned)n))
                    len += (size_t)snprintf(buf + len, sizeof buf - len, "%s", odd[(bad - 3) % 9]);
                else if (q % 3 == 0)
                    len += (size_t)snprintf(buf + len, sizeof buf - len, "%f", ((double)(q >> 8 & 0xffffff) - 8e6) * 1e-6);
                else if (q % 3 == 1)
                    len += (size_t)snprintf(buf + len, sizeof buf - len, "%d", (int)((q >> 8) % 2000) - 1000);
                else
                    len += (size_t)snprintf(buf + len, sizeof buf - len, "-%u.%03ue%s%u", (unsigned)((q >> 8) % 10),
                                            (unsigned)((q >> 12) % 1000), (q >> 30) & 1 ? "-" : "",
                                            (unsigned)((q >> 32) % 12));
            }
            B();
            buf[len++] = ')';
            B();
            if (t + 1 < tuples && next_u64() % 23 != 0)
                buf[len++] = ',', B();
        }
        if (next_u64() % 4)
            len += (size_t)snprintf(buf + len, sizeof buf - len, ") x");
#undef B
        size_t max = 1 + next_u64() % 14;
        prism_error err = {0};
        ray_lexer want, got;
        ray_lexer_init(&want, buf, len, "t", &err);
        got = want;
        double wv[14 * 3], gv[14 * 3];
        size_t wat[14 * 3], gat[14 * 3], wk = 0;
        bool wend = false;
        while (wk < max) {
            ray_lexer saved = want;
            double v[3];
            size_t at[3];
            bool ok = ray_lexer_take(&want, '(') && ray_lexer_number_list(&want, v, at, (size_t)arity) == (size_t)arity;
            for (int j = 0; ok && j < arity; j++)
                ok = whole ? v[j] >= 0 && v[j] == floor(v[j]) && v[j] < (double)UINT32_MAX : fabs(v[j]) <= 1e12;
            if (!ok) {
                want = saved;
                break;
            }
            memcpy(wat + (size_t)arity * wk, at, (size_t)arity * sizeof at[0]);
            memcpy(wv + (size_t)arity * wk++, v, (size_t)arity * sizeof v[0]);
            if (!ray_lexer_take(&want, ',')) {
                wend = true;
                break;
            }
        }
        bool gend = true;
        size_t gk = whole ? ray_lexer_tuples(&got, gv, gat, max, arity, (double)UINT32_MAX, true, &gend)
                          : ray_lexer_tuples(&got, gv, NULL, max, arity, 1e12, false, &gend);
        if (gk != wk || gend != wend || got.pos != want.pos || got.line != want.line ||
            got.line_start != want.line_start || memcmp(gv, wv, (size_t)arity * wk * sizeof wv[0]) ||
            (whole && memcmp(gat, wat, (size_t)arity * wk * sizeof wat[0]))) {
            print_error("'%.*s' (arity %d, max %zu): %zu tuples, end %d, at %zu line %d; want %zu, %d, %zu, %d\n",
                        (int)len, buf, arity, max, gk, gend, got.pos, got.line, wk, wend, want.pos, want.line);
            fail();
        }
        ended += wend, full += !wend && wk == max, stopped += !wend && wk < max;
    }
    assert_true(ended > 5000 && full > 5000 && stopped > 5000); /* every way a run ends is exercised */
}

static void test_summary(void **state)
{
    (void)state;
    print_message("checked %ld runs against strtod, %ld through the fast path\n", n_checked, n_fast);
    assert_true(n_checked > 3000000);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_edge_cases),
        cmocka_unit_test(test_random_runs),
        cmocka_unit_test(test_random_doubles),
        cmocka_unit_test(test_mesh_values_are_fast),
        cmocka_unit_test(test_number_lists_agree_with_run_by_run),
        cmocka_unit_test(test_tuple_runs_agree_with_tuple_by_tuple),
        cmocka_unit_test(test_summary),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
