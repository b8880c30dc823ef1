/* test_bad_input.c - `prism render` on hostile files: every malformed scene,
 * mesh and texture of tests/bad-input/ (listed with its expected position in
 * tests/bad-input/MANIFEST) must give exit status 2, exactly one stderr line
 * naming the file and the position, and no output file; the inputs the
 * fuzzers found (fuzz/regressions/) must load or fail cleanly, with finite
 * pixels; SIGTERM stops a render like SIGINT (status 130, nothing written).
 * Issue 6 (hardening); file list and positions: tests/bad-input/MANIFEST. */
#include <ctype.h>
#include <dirent.h>
#include <math.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>

#define BAD_DIR PRISM_SOURCE_DIR "/tests/bad-input"
#define REGRESSION_DIR PRISM_SOURCE_DIR "/fuzz/regressions"
#define MIN_BAD_FILES 40
/* A malformed file must be refused quickly; a run this long is a hang. */
#define RUN_TIMEOUT_S 60

static char work[256]; /* scratch: stderr capture and the output directory */
static char outdir[300];

static int setup(void **state)
{
    (void)state;
    snprintf(work, sizeof work, "/tmp/prism_test_bad_input_%ld", (long)getpid());
    snprintf(outdir, sizeof outdir, "%s/out", work);
    if (mkdir(work, 0700) != 0 || mkdir(outdir, 0700) != 0)
        return -1;
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[400];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", work);
    return system(cmd) == 0 ? 0 : -1;
}

/* Removes everything in outdir; returns how many entries there were. */
static int clear_outdir(void)
{
    DIR *d = opendir(outdir);
    if (!d)
        return -1;
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, ".."))
            continue;
        char p[600];
        snprintf(p, sizeof p, "%s/%s", outdir, e->d_name);
        unlink(p);
        n++;
    }
    closedir(d);
    return n;
}

/* Runs `PRISM_BIN render SCENE -o outdir/OUT ...` with outdir as the working
 * directory (so a stray default prism.png would be seen too). Returns the
 * exit status, 124 on a timeout, or 128 + signal; stderr's text into err. */
static int render(const char *scene, const char *out_name, char *err, size_t n)
{
    char cmd[2048], errf[400];
    snprintf(errf, sizeof errf, "%s/stderr.txt", work);
    snprintf(cmd, sizeof cmd,
             "cd '%s' && exec timeout -s KILL %d '%s' render '%s' -o '%s/%s' --width 8 --quiet --threads 1 "
             "2>'%s' >/dev/null",
             outdir, RUN_TIMEOUT_S, PRISM_BIN, scene, outdir, out_name, errf);
    int st = system(cmd);
    FILE *fp = fopen(errf, "r");
    size_t got = fp ? fread(err, 1, n - 1, fp) : 0;
    err[got] = '\0';
    if (fp)
        fclose(fp);
    if (WIFSIGNALED(st))
        return 128 + WTERMSIG(st);
    int code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    /* timeout says 124, or 137 (128 + SIGKILL) for the KILL it sends. */
    if (code == 137 || code == 124) {
        snprintf(err, n, "(no exit within %d s: a hang)\n", RUN_TIMEOUT_S);
        return 124;
    }
    return code;
}

static int count_lines(const char *s)
{
    int n = 0;
    for (; *s; s++)
        n += *s == '\n';
    return n;
}

static bool contains_nocase(const char *hay, const char *needle)
{
    size_t n = strlen(needle);
    for (; *hay; hay++)
        if (strncasecmp(hay, needle, n) == 0)
            return true;
    return false;
}

typedef struct {
    char file[128];  /* in tests/bad-input/ */
    char where[32];  /* "L:C" (text) or "@N" (byte offset N of a binary file) */
    char word[128];  /* must appear in the message (case-insensitive); '+' in the file stands for a space */
} manifest_entry;

/* Reads MANIFEST: "file where word" per line, '#' comments. */
static size_t read_manifest(manifest_entry *out, size_t cap)
{
    FILE *fp = fopen(BAD_DIR "/MANIFEST", "r");
    if (!fp)
        return 0;
    char line[512];
    size_t n = 0;
    while (n < cap && fgets(line, sizeof line, fp)) {
        char *s = line;
        while (isspace((unsigned char)*s))
            s++;
        if (*s == '#' || *s == '\0')
            continue;
        if (sscanf(s, "%127s %31s %127s", out[n].file, out[n].where, out[n].word) == 3) {
            for (char *c = out[n].word; *c; c++)
                if (*c == '+')
                    *c = ' ';
            n++;
        }
    }
    fclose(fp);
    return n;
}

static bool is_texture_name(const char *name)
{
    size_t n = strlen(name);
    return n > 4 && (!strcmp(name + n - 4, ".png") || !strcmp(name + n - 4, ".bmp"));
}

/* The folder holds at least MIN_BAD_FILES malformed files and the manifest
 * covers each: scenes and meshes by name, textures through the scene
 * (tex_*.ray) that loads them. */
static void test_bad_input_folder_has_40_files_all_in_manifest(void **state)
{
    (void)state;
    static manifest_entry m[512];
    size_t n = read_manifest(m, 512);
    assert_true(n > 0);
    DIR *d = opendir(BAD_DIR);
    assert_non_null(d);
    int malformed = 0, uncovered = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        const char *f = e->d_name;
        if (f[0] == '.' || !strcmp(f, "MANIFEST") || !strcmp(f, "README.md"))
            continue;
        bool wrapper = !strncmp(f, "tex_", 4) && strstr(f, ".ray");
        bool covered = false;
        for (size_t i = 0; i < n && !covered; i++)
            covered = !strcmp(m[i].file, f) || (is_texture_name(f) && !strcmp(m[i].word, f));
        if (!covered) {
            print_error("%s is not in tests/bad-input/MANIFEST\n", f);
            uncovered++;
        }
        if (!wrapper)
            malformed++;
    }
    closedir(d);
    assert_int_equal(uncovered, 0);
    assert_true(malformed >= MIN_BAD_FILES);
}

/* One manifest entry: status 2, one line "prism: PATH:L:C: ..." (or "prism: PATH: ...
 * byte offset N ..."), the expected word, and an empty output directory. */
static bool check_bad_file(const manifest_entry *m)
{
    char path[512], err[4096];
    snprintf(path, sizeof path, "%s/%s", BAD_DIR, m->file);
    clear_outdir();
    int code = render(path, "out.png", err, sizeof err);
    int left = clear_outdir();
    bool ok = true;
    if (code != 2) {
        print_error("%s: exit status %d, expected 2 (stderr: %s)\n", m->file, code, err);
        ok = false;
    }
    if (count_lines(err) != 1 || err[strlen(err) - 1] != '\n') {
        print_error("%s: %d lines on stderr, expected one: %s\n", m->file, count_lines(err), err);
        ok = false;
    }
    char prefix[600];
    if (m->where[0] == '@') {
        char off[64];
        snprintf(prefix, sizeof prefix, "prism: %s: ", path);
        snprintf(off, sizeof off, "byte offset %s", m->where + 1);
        if (!strstr(err, off)) {
            print_error("%s: message lacks '%s': %s\n", m->file, off, err);
            ok = false;
        }
    } else {
        snprintf(prefix, sizeof prefix, "prism: %s:%s: ", path, m->where);
    }
    if (strncmp(err, prefix, strlen(prefix)) != 0) {
        print_error("%s: message should start with '%s': %s\n", m->file, prefix, err);
        ok = false;
    }
    if (!contains_nocase(err, m->word)) {
        print_error("%s: message lacks '%s': %s\n", m->file, m->word, err);
        ok = false;
    }
    if (left != 0) {
        print_error("%s: %d file(s) left in the output directory\n", m->file, left);
        ok = false;
    }
    return ok;
}

static void test_each_bad_input_exits_2_with_one_positioned_line_and_no_output(void **state)
{
    (void)state;
    static manifest_entry m[512];
    size_t n = read_manifest(m, 512);
    assert_true(n >= MIN_BAD_FILES);
    size_t failed = 0;
    for (size_t i = 0; i < n; i++)
        failed += !check_bad_file(&m[i]);
    if (failed)
        print_error("%zu of %zu bad inputs misbehaved\n", failed, n);
    assert_int_equal(failed, 0);
}

/* Reads a PFM written by prism (little-endian, "-1.0" scale) and counts
 * pixels that are not finite and non-negative; -1 if unreadable. */
static long bad_pfm_values(const char *path)
{
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return -1;
    char magic[3] = {0};
    int w = 0, h = 0;
    double scale = 0;
    if (fscanf(fp, "%2s %d %d %lf", magic, &w, &h, &scale) != 4 || strcmp(magic, "PF") || w <= 0 || h <= 0 ||
        fgetc(fp) != '\n') {
        fclose(fp);
        return -1;
    }
    long bad = 0;
    for (long i = 0; i < 3L * w * h; i++) {
        float v;
        if (fread(&v, sizeof v, 1, fp) != 1) {
            bad = -1;
            break;
        }
        bad += !(isfinite(v) && v >= 0);
    }
    fclose(fp);
    return bad;
}

/* Inputs that crashed, hung or produced NaN under the fuzzers: valid ones
 * render with finite pixels (status 0), invalid ones fail with status 2 and
 * one line. Never a signal, a timeout or a sanitizer report. */
static void test_fuzz_regressions_load_or_fail_cleanly(void **state)
{
    (void)state;
    DIR *d = opendir(REGRESSION_DIR);
    if (!d)
        skip();
    int n = 0, failed = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        const char *f = e->d_name;
        size_t len = strlen(f);
        if (len < 5 || (strcmp(f + len - 4, ".ray") && strcmp(f + len - 4, ".ply") && strcmp(f + len - 4, ".obj")))
            continue;
        char path[512], err[4096], pfm[600];
        snprintf(path, sizeof path, "%s/%s", REGRESSION_DIR, f);
        snprintf(pfm, sizeof pfm, "%s/out.pfm", outdir);
        clear_outdir();
        int code = render(path, "out.pfm", err, sizeof err);
        n++;
        if (code == 0) {
            long bad = bad_pfm_values(pfm);
            if (bad != 0) {
                print_error("%s: rendered, but %ld pixel values are NaN, infinite or negative\n", f, bad);
                failed++;
            }
        } else if (code != 2 || count_lines(err) != 1) {
            print_error("%s: exit status %d (expected 0, or 2 with one line): %s\n", f, code, err);
            failed++;
        }
        clear_outdir();
    }
    closedir(d);
    assert_true(n > 0);
    assert_int_equal(failed, 0);
}

/* SIGTERM during a long render of the built-in scene: status 130 (the CLI's
 * "interrupted"), no output and no temporary file. */
static void test_sigterm_stops_render_exit_130_no_output(void **state)
{
    (void)state;
    char out[400];
    snprintf(out, sizeof out, "%s/big.png", outdir);
    clear_outdir();
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        if (!freopen("/dev/null", "w", stderr))
            _exit(127);
        execl(PRISM_BIN, PRISM_BIN, "render", "--width", "2000", "--height", "1500", "--spp", "64", "--quiet", "-o",
              out, (char *)NULL);
        _exit(127);
    }
    /* Long enough for the handlers to be installed (the built-in scene loads
     * in milliseconds, also under the sanitizers), far shorter than the render. */
    usleep(1000 * 1000);
    kill(pid, SIGTERM);
    int st;
    assert_int_equal(waitpid(pid, &st, 0), pid);
    assert_true(WIFEXITED(st));
    assert_int_equal(WEXITSTATUS(st), 130);
    assert_int_equal(clear_outdir(), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bad_input_folder_has_40_files_all_in_manifest),
        cmocka_unit_test(test_each_bad_input_exits_2_with_one_positioned_line_and_no_output),
        cmocka_unit_test(test_fuzz_regressions_load_or_fail_cleanly),
        cmocka_unit_test(test_sigterm_stops_render_exit_130_no_output),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
