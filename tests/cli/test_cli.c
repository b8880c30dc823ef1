/* test_cli.c - the `prism` command as a user meets it: help, version, usage
 * errors (one line, status 2), bad input (FIFOs too) leaving no output file, output by
 * extension, an interrupted render (SIGINT) leaving nothing behind. */
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>

static char dir[256];

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof dir, "/tmp/prism_test_cli_%ld", (long)getpid());
    return mkdir(dir, 0700);
}

static int teardown(void **state)
{
    (void)state;
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    return system(cmd) == 0 ? 0 : -1;
}

/* Runs PRISM_BIN with args through the shell, stdin empty, under
 * timeout(1) so that a hang fails the test (status 124) instead of stalling
 * it; captures stderr's text. */
static int run(const char *args, char *err_text, size_t n)
{
    char cmd[2048], errf[300];
    snprintf(errf, sizeof errf, "%s/stderr.txt", dir);
    snprintf(cmd, sizeof cmd, "timeout 60 %s %s 2>%s >%s/stdout.txt </dev/null", PRISM_BIN, args, errf, dir);
    int st = system(cmd);
    if (err_text) {
        FILE *fp = fopen(errf, "r");
        size_t got = fp ? fread(err_text, 1, n - 1, fp) : 0;
        err_text[got] = 0;
        if (fp)
            fclose(fp);
    }
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static int exists(const char *name)
{
    char p[400];
    struct stat sb;
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return stat(p, &sb) == 0;
}

static int count_lines(const char *s)
{
    int n = 0;
    for (; *s; s++)
        n += *s == '\n';
    return n;
}

static void test_help_and_version_succeed(void **state)
{
    (void)state;
    assert_int_equal(run("--help", NULL, 0), 0);
    assert_int_equal(run("--version", NULL, 0), 0);
    char out[400];
    snprintf(out, sizeof out, "%s/stdout.txt", dir);
    FILE *fp = fopen(out, "r");
    char line[100] = {0};
    assert_non_null(fgets(line, sizeof line, fp));
    fclose(fp);
    assert_non_null(strstr(line, "prism 0."));
}

static void test_usage_errors_are_one_line_with_status_2(void **state)
{
    (void)state;
    const char *bad[] = {"render --width", "render --width 0", "render --width abc", "render --spp -3",
                         "render --bogus", "render a.ray b.ray", "frobnicate", "render --depth 1000"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        char err[2000];
        assert_int_equal(run(bad[i], err, sizeof err), 2);
        assert_int_equal(count_lines(err), 1);
        assert_non_null(strstr(err, "prism: "));
    }
}

static void test_unknown_output_format_leaves_no_file(void **state)
{
    (void)state;
    char args[1200], err[2000];
    snprintf(args, sizeof args, "render --width 8 --height 6 --quiet -o %s/out.xyz", dir);
    assert_int_equal(run(args, err, sizeof err), 2);
    assert_int_equal(count_lines(err), 1);
    assert_false(exists("out.xyz"));
}

static void test_missing_scene_file_is_a_clear_error(void **state)
{
    (void)state;
    char args[1200], err[2000];
    snprintf(args, sizeof args, "render %s/nope.ray -o %s/out.png", dir, dir);
    assert_int_equal(run(args, err, sizeof err), 2);
    assert_int_equal(count_lines(err), 1);
    assert_non_null(strstr(err, "nope.ray"));
    assert_false(exists("out.png"));
}

/* A FIFO given as a scene or mesh is refused at once: reading one that has
 * no writer would block forever. */
static void test_fifo_inputs_are_refused_without_blocking(void **state)
{
    (void)state;
    const char *names[] = {"pipe.ray", "pipe.ply", "pipe.obj"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        char path[400], args[1200], err[2000];
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        assert_int_equal(mkfifo(path, 0600), 0);
        snprintf(args, sizeof args, "render %s -o %s/out.png --quiet", path, dir);
        assert_int_equal(run(args, err, sizeof err), 2);
        assert_int_equal(count_lines(err), 1);
        assert_non_null(strstr(err, names[i]));
        assert_non_null(strstr(err, "regular file"));
        assert_false(exists("out.png"));
    }
}

static void test_each_format_is_written_by_extension(void **state)
{
    (void)state;
    const char *names[] = {"a.png", "a.ppm", "a.pfm"};
    const char *magic[] = {"\x89PNG", "P6\n", "PF\n"};
    for (int i = 0; i < 3; i++) {
        char args[1200], path[400];
        snprintf(args, sizeof args, "render --width 16 --height 12 --quiet -o %s/%s", dir, names[i]);
        assert_int_equal(run(args, NULL, 0), 0);
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        FILE *fp = fopen(path, "rb");
        assert_non_null(fp);
        char buf[8] = {0};
        assert_true(fread(buf, 1, strlen(magic[i]), fp) == strlen(magic[i]));
        fclose(fp);
        assert_memory_equal(buf, magic[i], strlen(magic[i]));
    }
}

static void test_quiet_and_non_tty_print_no_progress(void **state)
{
    (void)state;
    char args[1200], err[2000];
    snprintf(args, sizeof args, "render --width 16 --height 12 -o %s/q.png", dir);
    assert_int_equal(run(args, err, sizeof err), 0);
    assert_string_equal(err, ""); /* stderr is a file here, not a terminal */
}

static void test_sigint_stops_render_and_leaves_no_file(void **state)
{
    (void)state;
    char out[400];
    snprintf(out, sizeof out, "%s/big.png", dir);
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        freopen("/dev/null", "w", stderr);
        execl(PRISM_BIN, PRISM_BIN, "render", "--width", "2000", "--height", "1500", "--spp", "64", "--quiet", "-o",
              out, (char *)NULL);
        _exit(127);
    }
    usleep(700 * 1000);
    kill(pid, SIGINT);
    int st;
    assert_int_equal(waitpid(pid, &st, 0), pid);
    assert_true(WIFEXITED(st));
    assert_int_equal(WEXITSTATUS(st), 130);
    assert_false(exists("big.png"));
    /* no temporary file either */
    char cmd[400];
    snprintf(cmd, sizeof cmd, "ls %s | grep -q tmp", dir);
    assert_int_not_equal(system(cmd), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_help_and_version_succeed),
        cmocka_unit_test(test_usage_errors_are_one_line_with_status_2),
        cmocka_unit_test(test_unknown_output_format_leaves_no_file),
        cmocka_unit_test(test_missing_scene_file_is_a_clear_error),
        cmocka_unit_test(test_fifo_inputs_are_refused_without_blocking),
        cmocka_unit_test(test_each_format_is_written_by_extension),
        cmocka_unit_test(test_quiet_and_non_tty_print_no_progress),
        cmocka_unit_test(test_sigint_stops_render_and_leaves_no_file),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
