/* test_options.c - one conventional option parser for every subcommand
 * (src/cli/cli.c, issue 22): every spelling of an option (--opt=value,
 * --opt value, -x value, -xvalue, unambiguous prefixes, `--` ending the
 * options, options after operands), per-command --help with a description
 * line for each command, help lines that fit 80 columns, and one prefix and
 * one exit status per kind of failure in every subcommand. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>

#include "cli/proc_util.h"

static char dir[256];

static int setup(void **state)
{
    (void)state;
    pu_tempdir(dir, sizeof dir, "options");
    return dir[0] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    pu_rmtree(dir);
    return 0;
}

static char out_text[65536], err_text[65536];

static void slurp(const char *path, char *buf, size_t n)
{
    FILE *fp = fopen(path, "r");
    size_t got = fp ? fread(buf, 1, n - 1, fp) : 0;
    buf[got] = 0;
    if (fp)
        fclose(fp);
}

/* Runs `cd dir && prism ARGS` (a printf format) under timeout(1), stdin
 * empty; stdout and stderr into out_text and err_text. */
static int run(const char *fmt, ...)
{
    char args[2048], cmd[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(args, sizeof args, fmt, ap);
    va_end(ap);
    snprintf(cmd, sizeof cmd, "cd %s && timeout 60 %s %s 2>%s/stderr.txt >%s/stdout.txt </dev/null", dir, PRISM_BIN,
             args, dir, dir);
    int st = system(cmd);
    char p[400];
    snprintf(p, sizeof p, "%s/stdout.txt", dir);
    slurp(p, out_text, sizeof out_text);
    snprintf(p, sizeof p, "%s/stderr.txt", dir);
    slurp(p, err_text, sizeof err_text);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* Width and height of a binary PPM written into dir. */
static int ppm_size(const char *name, int *w, int *h)
{
    char p[400];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    FILE *fp = fopen(p, "rb");
    if (!fp)
        return -1;
    int ok = fscanf(fp, "P6 %d %d", w, h) == 2;
    fclose(fp);
    remove(p);
    return ok ? 0 : -1;
}

static void test_every_spelling_of_a_value_is_accepted(void **state)
{
    (void)state;
    const char *spellings[] = {
        "render --width=24 --height=10 -o a.ppm",
        "render --width 24 --height 10 --output a.ppm",
        "render -w 24 -H 10 -o a.ppm",
        "render -w24 -H10 -oa.ppm",
        "render --wid=24 --hei 10 --out=a.ppm", /* unambiguous prefixes */
    };
    for (size_t i = 0; i < sizeof spellings / sizeof spellings[0]; i++) {
        assert_int_equal(run("%s --quiet", spellings[i]), 0);
        int w = 0, h = 0;
        assert_int_equal(ppm_size("a.ppm", &w, &h), 0);
        assert_int_equal(w, 24);
        assert_int_equal(h, 10);
    }
    /* Options may follow the operand (the scene), as they may precede it. */
    char scene[600];
    snprintf(scene, sizeof scene, "%s/scenes/whitted.ray", PRISM_SOURCE_DIR);
    assert_int_equal(run("render %s -w 16 -H 8 -q -o a.ppm", scene), 0);
    int w = 0, h = 0;
    assert_int_equal(ppm_size("a.ppm", &w, &h), 0);
    assert_int_equal(w, 16);
    assert_int_equal(h, 8);
    assert_int_equal(run("render -w 16 -H 8 -q -o a.ppm %s", scene), 0);
    assert_int_equal(ppm_size("a.ppm", &w, &h), 0);
    /* --height alone: the width follows from the scene's aspect (4:3 for the built-in scene). */
    assert_int_equal(run("render -H 90 -q -o a.ppm"), 0);
    assert_int_equal(ppm_size("a.ppm", &w, &h), 0);
    assert_int_equal(w, 120);
    assert_int_equal(h, 90);
    /* Camera overrides are options like any other; a view that cannot exist is a usage error. */
    assert_int_equal(run("render -w 16 -q -o a.ppm --eye=0,1,8 --look-at 0,0.5,0 --up=0,1,0 --fov 40"), 0);
    assert_int_equal(ppm_size("a.ppm", &w, &h), 0);
    assert_int_equal(run("render -w 16 -q -o a.ppm --eye=0,1,8 --look-at 0,1,8"), 2);
    assert_int_equal(run("render -w 16 -q -o a.ppm --look-at 0,5,0 --up 0,1,0 --eye 0,0,0"), 2);
    assert_non_null(strstr(err_text, "parallel"));
}

/* `--` ends the options: what follows is the scene, even when it starts with '-'. */
static void test_double_dash_ends_options(void **state)
{
    (void)state;
    char cmd[700];
    snprintf(cmd, sizeof cmd, "cp %s/scenes/whitted.ray %s/-w.ray", PRISM_SOURCE_DIR, dir);
    assert_int_equal(system(cmd), 0);
    assert_int_equal(run("render -H 8 -w 16 -q -o a.ppm -- -w.ray"), 0);
    int w = 0, h = 0;
    assert_int_equal(ppm_size("a.ppm", &w, &h), 0);
    assert_int_equal(w, 16);
    /* Without `--` the same word is -w with the value ".ray". */
    assert_int_equal(run("render -H 8 -q -o a.ppm -w.ray"), 2);
    assert_non_null(strstr(err_text, "--width"));
}

static void test_each_command_has_help_with_a_description(void **state)
{
    (void)state;
    const char *commands[] = {"render", "info", "trace-rays", "merge"};
    assert_int_equal(run("--help"), 0);
    char overview[65536];
    snprintf(overview, sizeof overview, "%s", out_text);
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++) {
        /* The overview names each command with a description on its line. */
        char *at = strstr(overview, commands[i]);
        assert_non_null(at);
        char *eol = strchr(at, '\n');
        assert_true(eol - at > (long)strlen(commands[i]) + 10);
        assert_int_equal(run("%s --help", commands[i]), 0);
        assert_non_null(strstr(out_text, "usage: prism "));
        assert_non_null(strstr(out_text, commands[i]));
        assert_non_null(strstr(out_text, "--help"));
        assert_string_equal(err_text, "");
        char first[65536];
        snprintf(first, sizeof first, "%s", out_text);
        assert_int_equal(run("%s -h", commands[i]), 0);
        assert_string_equal(out_text, first);
        assert_int_equal(run("help %s", commands[i]), 0);
        assert_string_equal(out_text, first);
        /* Every help line fits an 80-column terminal. */
        for (char *line = first; *line;) {
            char *end = strchr(line, '\n');
            size_t len = end ? (size_t)(end - line) : strlen(line);
            if (len > 80)
                print_error("%s --help: line of %zu columns: %.*s\n", commands[i], len, (int)len, line);
            assert_true(len <= 80);
            line += len + (end ? 1 : 0);
        }
    }
    assert_int_equal(run("render --version"), 2); /* --version belongs to prism, not to a command */
    assert_int_equal(run("--version"), 0);
    assert_non_null(strstr(out_text, "prism 0."));
    assert_int_equal(run("-V"), 0);
}

/* Usage errors: status 2, exactly one line, the one prefix, the help named. */
static void test_usage_errors_in_every_command(void **state)
{
    (void)state;
    const char *bad[] = {
        "render --width",      "render --width=0",     "render -w abc",         "render --spp=-3",
        "render --bogus",      "render -Z",            "render --compat=1",     "render --s 4",
        "render a.ray b.ray",  "render --min-weight=-inf", "render --min-weight=nan", "render --region=1,2,3",
        "info",                "info --bogus x.ply",   "info a.ply b.ply",      "trace-rays",
        "trace-rays m.ply",    "trace-rays m.ply r.rays", "trace-rays --repeat=0 m.ply r.rays -o o",
        "trace-rays --stream --packets m.ply r.rays -o o", "trace-rays --stream --occluded --packets m.ply r.rays -o o",
        "merge",               "merge a.pfm",          "merge --output",        "frobnicate",
        "--bogus",             "help frobnicate",
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        int st = run("%s", bad[i]);
        if (st != 2 || pu_count_lines(err_text) != 1 || strncmp(err_text, "prism: ", 7) || !strstr(err_text, "--help"))
            print_error("'%s': status %d, stderr: %s", bad[i], st, err_text);
        assert_int_equal(st, 2);
        assert_int_equal(pu_count_lines(err_text), 1);
        assert_memory_equal(err_text, "prism: ", 7);
        assert_non_null(strstr(err_text, "--help"));
    }
    /* The message says what was wrong in words. */
    run("render --min-weight=-inf");
    assert_non_null(strstr(err_text, "--min-weight wants a number in 0..1, not '-inf'"));
    run("render --s 4");
    assert_non_null(strstr(err_text, "ambiguous"));
    run("render --compat=1");
    assert_non_null(strstr(err_text, "takes no value"));
    run("render --width");
    assert_non_null(strstr(err_text, "needs a value"));
}

/* Input errors are status 2 in every command (a missing input file too),
 * with one line and the one prefix. */
static void test_missing_inputs_are_status_2_everywhere(void **state)
{
    (void)state;
    const char *cases[] = {
        "render nope.ray -q -o a.png",
        "info nope.ply",
        "merge nope.pfm -o a.png",
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        int st = run("%s", cases[i]);
        if (st != 2 || pu_count_lines(err_text) != 1)
            print_error("'%s': status %d, stderr: %s", cases[i], st, err_text);
        assert_int_equal(st, 2);
        assert_int_equal(pu_count_lines(err_text), 1);
        assert_memory_equal(err_text, "prism: ", 7);
        assert_non_null(strstr(err_text, "nope."));
    }
    /* trace-rays with a mesh but no rays file: 2 (it was 1). */
    FILE *fp = fopen("/tmp/prism_test_options_tri.obj", "w");
    assert_non_null(fp);
    fputs("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", fp);
    fclose(fp);
    int st = run("trace-rays /tmp/prism_test_options_tri.obj nope.rays -o hits.bin");
    remove("/tmp/prism_test_options_tri.obj");
    assert_int_equal(st, 2);
    assert_int_equal(pu_count_lines(err_text), 1);
    assert_memory_equal(err_text, "prism: ", 7);
    assert_non_null(strstr(err_text, "nope.rays"));
    assert_non_null(strstr(err_text, "No such file"));
}

/* `-` is standard input for a .ray scene and standard output for the image. */
static void test_dash_is_stdin_and_stdout(void **state)
{
    (void)state;
    char cmd[2048], out[400];
    snprintf(out, sizeof out, "%s/piped.ppm", dir);
    snprintf(cmd, sizeof cmd, "%s render - -w 12 -H 9 -q --format ppm -o - < %s/scenes/whitted.ray > %s", PRISM_BIN,
             PRISM_SOURCE_DIR, out);
    assert_int_equal(system(cmd), 0);
    char ref[2048];
    snprintf(ref, sizeof ref, "%s render %s/scenes/whitted.ray -w 12 -H 9 -q -o %s/file.ppm", PRISM_BIN,
             PRISM_SOURCE_DIR, dir);
    assert_int_equal(system(ref), 0);
    snprintf(cmd, sizeof cmd, "cmp -s %s %s/file.ppm", out, dir);
    assert_int_equal(system(cmd), 0);
    /* Standard output without --format is PNG. */
    snprintf(cmd, sizeof cmd, "%s render -w 8 -H 6 -q -o - | head -c 4 | grep -q PNG", PRISM_BIN);
    assert_int_equal(system(cmd), 0);
    /* A scene error on standard input names it. */
    snprintf(cmd, sizeof cmd, "echo 'SBT-raytracer 1.0 sphere {' | %s render - -q -o %s/x.png 2>%s/e.txt", PRISM_BIN,
             dir, dir);
    int st = system(cmd);
    assert_true(WIFEXITED(st) && WEXITSTATUS(st) == 2);
    char e[400];
    snprintf(e, sizeof e, "%s/e.txt", dir);
    slurp(e, err_text, sizeof err_text);
    assert_non_null(strstr(err_text, "prism: <stdin>:"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_spelling_of_a_value_is_accepted),
        cmocka_unit_test(test_double_dash_ends_options),
        cmocka_unit_test(test_each_command_has_help_with_a_description),
        cmocka_unit_test(test_usage_errors_in_every_command),
        cmocka_unit_test(test_missing_inputs_are_status_2_everywhere),
        cmocka_unit_test(test_dash_is_stdin_and_stdout),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
