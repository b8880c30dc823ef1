/* test_output.c - the output of `prism render` as a user can trust it
 * (src/cli/output.c, issue 22): a bad output path is refused before any
 * work (timed with a 1-hour render's options on the dragon: under 0.1 s),
 * the default output is named after the scene, devices and pipes are written
 * in place, a terminal gets the closing "wrote" line, a scene without lights
 * is warned about, and a full disk or a file-size limit ends in one line
 * naming the cause, status 1 and no temporary file. */
#include <errno.h>
#include <fcntl.h>
#include <pty.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mount.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>

#include "cli/proc_util.h"

static char dir[256];

static int setup(void **state)
{
    (void)state;
    pu_tempdir(dir, sizeof dir, "output");
    return dir[0] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    pu_rmtree(dir);
    return 0;
}

static char err_text[65536];

/* Runs `cd dir && prism ARGS` through the shell; stderr into err_text. */
static int run(const char *fmt, ...)
{
    char args[2048], cmd[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(args, sizeof args, fmt, ap);
    va_end(ap);
    snprintf(cmd, sizeof cmd, "cd %s && timeout 120 %s %s 2>%s/stderr.txt >/dev/null </dev/null", dir, PRISM_BIN, args,
             dir);
    int st = system(cmd);
    char p[400];
    snprintf(p, sizeof p, "%s/stderr.txt", dir);
    snprintf(err_text, sizeof err_text, "%s", pu_slurp(p));
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* Names in d that contain "tmp" or "probe": leftovers of a failed write. */
static int leftovers(const char *d)
{
    char cmd[1000];
    snprintf(cmd, sizeof cmd, "ls -a '%s' | grep -q -e tmp -e probe", d);
    return system(cmd) == 0;
}

static const char *in_dir(const char *name) { return pu_path_in(dir, name); }

/* Runs argv to its end; wall-clock and CPU (user + system) seconds of the child. */
static int timed_run(char *const argv[], const char *err_path, double *wall, double *cpu)
{
    double t0 = pu_now();
    pid_t pid = pu_spawn(argv, NULL, err_path);
    int ws = 0;
    struct rusage ru;
    memset(&ru, 0, sizeof ru);
    pid_t r = wait4(pid, &ws, 0, &ru); /* blocking: pu_wait polls every 20 ms */
    *wall = pu_now() - t0;
    *cpu = (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec + (double)ru.ru_stime.tv_sec +
           1e-6 * (double)ru.ru_stime.tv_usec;
    if (r != pid)
        return -1;
    return WIFEXITED(ws) ? WEXITSTATUS(ws) : 128 + WTERMSIG(ws);
}

/* One refusal, timed: status 2, one line containing word, nothing created.
 * Timed with a 1-hour render's options on the dragon (whose loading alone
 * takes seconds): best of five under 0.1 s of CPU time (wall-clock time on
 * this shared machine at load 9-10 measures the scheduler: `prism --version`
 * alone takes 40-100 ms there). Under the sanitizers, whose start alone
 * costs about 0.08 s of CPU, the bound is on the CPU beyond `--version`'s. */
static void expect_refused(const char *scene, const char *out, const char *word)
{
    char *argv[] = {PRISM_BIN, "render",  (char *)scene, "--width", "16384", "--height", "16384", "--spp",
                    "65536",   "--quiet", "-o",          (char *)out, NULL};
    char *version[] = {PRISM_BIN, "--version", NULL};
    char err_path[600];
    snprintf(err_path, sizeof err_path, "%s/err.txt", dir);
    double best_wall = 1e9, best_cpu = 1e9, base_cpu = 1e9;
    for (int i = 0; i < 5; i++) {
        double wall, cpu;
        int st = timed_run(argv, err_path, &wall, &cpu);
        best_wall = wall < best_wall ? wall : best_wall;
        best_cpu = cpu < best_cpu ? cpu : best_cpu;
        const char *e = pu_slurp(err_path);
        if (st != 2 || pu_count_lines(e) != 1 || !strstr(e, word))
            print_error("-o %s: status %d, stderr: %s", out, st, e);
        assert_int_equal(st, 2);
        assert_int_equal(pu_count_lines(e), 1);
        assert_non_null(strstr(e, "prism: "));
        assert_non_null(strstr(e, word));
        assert_int_equal(timed_run(version, NULL, &wall, &cpu), 0);
        base_cpu = cpu < base_cpu ? cpu : base_cpu;
    }
    print_message("-o %s refused in %.1f ms wall, %.1f ms CPU (best of 5; --version %.1f ms CPU)\n", out,
                  best_wall * 1e3, best_cpu * 1e3, base_cpu * 1e3);
    assert_true(best_cpu - (PU_SANITIZED ? base_cpu : 0) < 0.1);
}

static void test_bad_output_paths_are_refused_before_the_work(void **state)
{
    (void)state;
    char scene[600];
    snprintf(scene, sizeof scene, "%s/data/meshes/dragon.ply", PRISM_SHARED_DIR);
    if (!pu_exists(scene)) /* the dragon takes seconds to load: the timing proves the order */
        snprintf(scene, sizeof scene, "%s/scenes/whitted.ray", PRISM_SOURCE_DIR);
    char sub[600];
    snprintf(sub, sizeof sub, "%s/adir.png", dir);
    assert_int_equal(mkdir(sub, 0700), 0);
    expect_refused(scene, "/nonexistent-prism-dir/o.png", "No such file or directory");
    expect_refused(scene, sub, "is a directory");
    expect_refused(scene, in_dir("o.jpeg2000"), "unknown image format");
    expect_refused(scene, in_dir("noextension"), "extension");
    expect_refused(scene, in_dir("adir.png/x/y.png"), "No such file");
    snprintf(sub, sizeof sub, "%s/plainfile", dir);
    FILE *fp = fopen(sub, "w");
    assert_non_null(fp);
    fclose(fp);
    expect_refused(scene, in_dir("plainfile/o.png"), "not a directory");
    /* A place where no file can be made: a read-only mount (as root, whom
     * permissions do not stop), or a directory without write permission. */
    char ro[600];
    snprintf(ro, sizeof ro, "%s/ro", dir);
    assert_int_equal(mkdir(ro, 0500), 0);
    int mounted = geteuid() == 0 && mount("prism-test", ro, "tmpfs", MS_RDONLY, "size=64k") == 0;
    if (geteuid() != 0 || mounted) {
        expect_refused(scene, in_dir("ro/o.png"), mounted ? "Read-only file system" : "Permission denied");
        if (mounted)
            umount(ro);
    } else {
        print_message("cannot mount a read-only tmpfs: the unwritable case is not tested\n");
    }
    assert_false(leftovers(dir));
    assert_false(pu_exists(in_dir("o.jpeg2000")));
    assert_false(pu_exists(in_dir("noextension")));
}

static void test_default_output_is_named_after_the_scene(void **state)
{
    (void)state;
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "mkdir -p %s/scenes && cp %s/scenes/whitted.ray %s/scenes/box.ray", dir,
             PRISM_SOURCE_DIR, dir);
    assert_int_equal(system(cmd), 0);
    int st = run("render scenes/box.ray -w 16 -q");
    if (st)
        print_error("%s", err_text);
    assert_int_equal(st, 0);
    assert_true(pu_exists(in_dir("box.png"))); /* in the working directory, like cc's a.out */
    assert_false(pu_exists(in_dir("scenes/box.png")));
    assert_false(pu_exists(in_dir("prism.png")));
    assert_int_equal(run("render -w 16 -q"), 0);
    assert_true(pu_exists(in_dir("prism.png")));
    remove(in_dir("prism.png"));
    snprintf(cmd, sizeof cmd, "cd %s && %s render - -w 16 -q < scenes/box.ray", dir, PRISM_BIN);
    assert_int_equal(system(cmd), 0);
    assert_true(pu_exists(in_dir("prism.png")));
}

/* /dev/null and FIFOs are written in place, never replaced by a rename. */
static void test_devices_and_fifos_are_written_in_place(void **state)
{
    (void)state;
    assert_int_equal(run("render -w 8 -H 6 -q -f ppm -o /dev/null"), 0);
    struct stat sb;
    assert_int_equal(stat("/dev/null", &sb), 0);
    assert_true(S_ISCHR(sb.st_mode));
    assert_int_equal(mkfifo(in_dir("fifo"), 0600), 0);
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "cd %s && (cat fifo > from_fifo.ppm &) && %s render -w 8 -H 6 -q -f ppm -o fifo && sleep 0.2",
             dir, PRISM_BIN);
    assert_int_equal(system(cmd), 0);
    assert_int_equal(stat(in_dir("fifo"), &sb), 0);
    assert_true(S_ISFIFO(sb.st_mode));
    assert_int_equal(stat(in_dir("from_fifo.ppm"), &sb), 0);
    assert_int_equal(sb.st_size, 11 + 8 * 6 * 3); /* "P6\n8 6\n255\n" + pixels */
}

/* Runs prism on a pseudo-terminal (stdout and stderr), returns the status;
 * what the terminal showed into text. */
static int run_on_terminal(char *const argv[], char *text, size_t n)
{
    int master;
    pid_t pid = forkpty(&master, NULL, NULL, NULL);
    if (pid == 0) {
        if (chdir(dir) != 0)
            _exit(127);
        execv(argv[0], argv);
        _exit(127);
    }
    size_t got = 0;
    for (;;) {
        ssize_t k = read(master, text + got, n - 1 - got);
        if (k <= 0)
            break; /* EIO once the child has closed the terminal */
        got += (size_t)k;
    }
    text[got] = 0;
    close(master);
    int st;
    waitpid(pid, &st, 0);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static void test_terminal_gets_progress_and_the_wrote_line(void **state)
{
    (void)state;
    char text[65536];
    char *argv[] = {PRISM_BIN, "render", "-w", "64", "-H", "48", "--spp", "4", "-o", "t.png", NULL};
    assert_int_equal(run_on_terminal(argv, text, sizeof text), 0);
    assert_non_null(strstr(text, "100.0%"));
    assert_non_null(strstr(text, "wrote t.png (64 x 48, 4 spp, "));
    char *quiet[] = {PRISM_BIN, "render", "-w", "64", "-H", "48", "-q", "-o", "t.png", NULL};
    assert_int_equal(run_on_terminal(quiet, text, sizeof text), 0);
    assert_string_equal(text, "");
    /* A binary image is not sent to a terminal. */
    char *tty[] = {PRISM_BIN, "render", "-w", "8", "-q", "-o", "-", NULL};
    assert_int_equal(run_on_terminal(tty, text, sizeof text), 2);
    assert_non_null(strstr(text, "terminal"));
}

static void test_scene_without_lights_is_warned_about(void **state)
{
    (void)state;
    FILE *fp = fopen(in_dir("dark.ray"), "w");
    assert_non_null(fp);
    fputs("SBT-raytracer 1.0\ncamera { position = (0,0,4); viewdir = (0,0,-1); updir = (0,1,0); }\n"
          "sphere { material = { diffuse = (1,0,0); } }\n",
          fp);
    fclose(fp);
    assert_int_equal(run("render dark.ray -w 8 -q"), 0);
    assert_int_equal(pu_count_lines(err_text), 1);
    assert_non_null(strstr(err_text, "prism: warning: dark.ray has no lights"));
    assert_int_equal(run("render -w 8 -q -o lit.png"), 0); /* the built-in scene has lights */
    assert_string_equal(err_text, "");
}

/* A write that fails for want of space: one line naming the cause, status 1,
 * no file and no temporary file, for each format. On a 64 KiB tmpfs when
 * one can be mounted (root), else on /dev/full (written in place). */
static void test_full_disk_names_the_cause_and_leaves_nothing(void **state)
{
    (void)state;
    char small[600];
    snprintf(small, sizeof small, "%s/small", dir);
    assert_int_equal(mkdir(small, 0700), 0);
    int mounted = geteuid() == 0 && mount("prism-test", small, "tmpfs", 0, "size=64k") == 0;
    const char *formats[] = {"png", "ppm", "pfm"};
    for (int i = 0; i < 3; i++) {
        char out[700];
        if (mounted)
            snprintf(out, sizeof out, "small/full.%s", formats[i]);
        else
            snprintf(out, sizeof out, "/dev/full -f %s", formats[i]);
        /* 640x480: far more than 64 KiB in every format, PNG included */
        int st = run("render -w 640 -H 480 -q -o %s", out);
        if (st != 1 || pu_count_lines(err_text) != 1)
            print_error("-o %s: status %d, stderr: %s", out, st, err_text);
        assert_int_equal(st, 1);
        assert_int_equal(pu_count_lines(err_text), 1);
        assert_non_null(strstr(err_text, "prism: "));
        assert_non_null(strstr(err_text, "No space left on device"));
        assert_null(strstr(err_text, "libpng"));
    }
    if (mounted) {
        assert_false(leftovers(small));
        char cmd[700];
        snprintf(cmd, sizeof cmd, "test -z \"$(ls -A %s)\"", small);
        assert_int_equal(system(cmd), 0);
        umount(small);
    } else {
        print_message("no tmpfs: tested on /dev/full only (no temporary file there to leave)\n");
    }
}

/* A file-size limit (ulimit -f): SIGXFSZ does not kill prism; the write
 * fails with EFBIG, named, status 1, and no temporary file is left. */
static void test_file_size_limit_is_an_error_not_a_kill(void **state)
{
    (void)state;
    const char *formats[] = {"png", "ppm", "pfm"};
    for (int i = 0; i < 3; i++) {
        char cmd[1200];
        snprintf(cmd, sizeof cmd, "cd %s && (ulimit -f 16; exec %s render -w 640 -H 480 -q -o big.%s) 2>%s/stderr.txt",
                 dir, PRISM_BIN, formats[i], dir);
        int st = system(cmd);
        snprintf(err_text, sizeof err_text, "%s", pu_slurp(in_dir("stderr.txt")));
        if (!WIFEXITED(st) || WEXITSTATUS(st) != 1)
            print_error("ulimit -f 16, .%s: wait status %#x, stderr: %s", formats[i], st, err_text);
        assert_true(WIFEXITED(st));
        assert_int_equal(WEXITSTATUS(st), 1);
        assert_int_equal(pu_count_lines(err_text), 1);
        assert_non_null(strstr(err_text, "File too large"));
        char name[64];
        snprintf(name, sizeof name, "big.%s", formats[i]);
        assert_false(pu_exists(in_dir(name)));
        assert_false(leftovers(dir));
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bad_output_paths_are_refused_before_the_work),
        cmocka_unit_test(test_default_output_is_named_after_the_scene),
        cmocka_unit_test(test_devices_and_fifos_are_written_in_place),
        cmocka_unit_test(test_terminal_gets_progress_and_the_wrote_line),
        cmocka_unit_test(test_scene_without_lights_is_warned_about),
        cmocka_unit_test(test_full_disk_names_the_cause_and_leaves_nothing),
        cmocka_unit_test(test_file_size_limit_is_an_error_not_a_kill),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
