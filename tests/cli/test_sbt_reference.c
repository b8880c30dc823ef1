/* test_sbt_reference.c - renders every standard course scene with the course
 * grader's settings (`prism render SCENE --compat --depth 5 --width 512`) and
 * compares with the course renderer's output in shared/scenes/sbt/ref/
 * (FORMAT.md), plus the five ref_cubemap/ scenes with the autumn cube map.
 * Pass: PSNR >= 40 dB over the 8-bit RGB channels, PSNR = 10 log10(255^2 / MSE),
 * and the cases in `identical` below the same pixels as the course's image.
 * Set PRISM_SBT_FILTER=substring to run a subset. One cmocka test per scene. */
#include <dirent.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cmocka.h>

#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#if defined(__GNUC__)
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#endif
#include <stb/stb_image.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

#define SBT PRISM_SHARED_DIR "/scenes/sbt"
#define CUBEMAP SBT "/cubemaps/cubemap_autumn/autumn_positive_x.png"
#define MIN_PSNR 40.0
#define MAX_CASES 128

/* The cases whose pixels equal the course's (infinite PSNR): each must stay so. */
static const char *const identical[] = {
    "box_png", "cone", "cylinder", "easy2", "hitchcock", "polymesh/dragon4", "polymesh/easy4",
    "polymesh/sier", "polymesh/simple", "polymesh/z-polytest", "reflection", "reflection2", "scene_blank",
    "scene_mirror", "simple/cyl_ambient", "simple/cyl_diff_spec", "simple/cyl_diffuse", "simple/cyl_emissive",
    "simple/sphere_reflect", "simple/sphere_refract", "simple/sphere_refract5", "simple/sphere_refract6",
    "simple/sphere_refract_simple", "sphere", "sphere1", "spheres", "spheres1", "trans"};
#define N_IDENTICAL (sizeof identical / sizeof identical[0])

typedef struct {
    char rel[256];   /* scene path relative to scenes/, without .ray */
    bool cubemap;
    char ref[1024];  /* reference image */
    double psnr;     /* measured; NAN until run, -1 on failure to render/compare */
    double seconds;
    char note[160];
} ref_case;

static ref_case cases[MAX_CASES];
static int n_cases;
static char out_dir[] = "/tmp/prism_sbt_XXXXXX";

/* PSNR of two 8-bit RGB images of equal size; INFINITY when identical. */
static double psnr_rgb8(const unsigned char *a, const unsigned char *b, size_t n)
{
    double se = 0;
    for (size_t i = 0; i < n; i++) {
        double d = (double)a[i] - (double)b[i];
        se += d * d;
    }
    if (se == 0)
        return INFINITY;
    return 10 * log10(255.0 * 255.0 / (se / (double)n));
}

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void test_reference_scene(void **state)
{
    ref_case *c = *state;
    char scene[1024], out[1024], cmd[4096];
    snprintf(scene, sizeof scene, "%s/scenes/%s.ray", SBT, c->rel);
    snprintf(out, sizeof out, "%s/%d.png", out_dir, (int)(c - cases));
    snprintf(cmd, sizeof cmd, "'%s' render '%s' --compat --depth 5 --width 512 --quiet -o '%s'%s%s%s", PRISM_BIN,
             scene, out, c->cubemap ? " --cubemap '" : "", c->cubemap ? CUBEMAP : "", c->cubemap ? "'" : "");
    double t0 = now_seconds();
    int rc = system(cmd);
    c->seconds = now_seconds() - t0;
    c->psnr = -1;
    if (rc != 0) {
        snprintf(c->note, sizeof c->note, "render failed (status %d)", WIFEXITED(rc) ? WEXITSTATUS(rc) : rc);
        fail_msg("%s: %s", c->rel, c->note);
    }
    int wa, ha, na, wb, hb, nb;
    unsigned char *a = stbi_load(out, &wa, &ha, &na, 3), *b = stbi_load(c->ref, &wb, &hb, &nb, 3);
    if (!a || !b || wa != wb || ha != hb) {
        snprintf(c->note, sizeof c->note, "size %dx%d vs reference %dx%d", a ? wa : 0, a ? ha : 0, b ? wb : 0,
                 b ? hb : 0);
        stbi_image_free(a);
        stbi_image_free(b);
        fail_msg("%s: %s", c->rel, c->note);
    }
    c->psnr = psnr_rgb8(a, b, (size_t)wa * ha * 3);
    stbi_image_free(a);
    stbi_image_free(b);
    unlink(out);
    if (!(c->psnr >= MIN_PSNR))
        fail_msg("%s%s: PSNR %.2f dB < %.0f dB", c->rel, c->cubemap ? " (cubemap)" : "", c->psnr, MIN_PSNR);
    for (size_t i = 0; i < N_IDENTICAL && !c->cubemap; i++)
        if (strcmp(c->rel, identical[i]) == 0 && c->psnr != INFINITY)
            fail_msg("%s: PSNR %.2f dB, was identical to the course's image", c->rel, c->psnr);
}

/* Collects ref/<rel>.png (and ref_cubemap/<rel>.autumn.png) into cases. */
static void collect(const char *root, const char *rel, bool cubemap, const char *filter)
{
    char dir[1024];
    snprintf(dir, sizeof dir, "%s/%s", root, rel);
    DIR *d = opendir(dir);
    if (!d)
        return;
    struct dirent *e;
    while ((e = readdir(d)) && n_cases < MAX_CASES) {
        if (e->d_name[0] == '.')
            continue;
        char sub[512], full[1024];
        snprintf(sub, sizeof sub, "%s%s", rel, e->d_name);
        snprintf(full, sizeof full, "%s/%s", root, sub);
        struct stat st;
        if (stat(full, &st) != 0)
            continue;
        if (S_ISDIR(st.st_mode)) {
            strcat(sub, "/");
            collect(root, sub, cubemap, filter);
            continue;
        }
        const char *suffix = cubemap ? ".autumn.png" : ".png";
        size_t n = strlen(sub), k = strlen(suffix);
        if (n <= k || strcmp(sub + n - k, suffix) != 0)
            continue;
        ref_case *c = &cases[n_cases];
        memset(c, 0, sizeof *c);
        snprintf(c->rel, sizeof c->rel, "%.*s", (int)(n - k), sub);
        if (filter && !strstr(c->rel, filter))
            continue;
        c->cubemap = cubemap;
        snprintf(c->ref, sizeof c->ref, "%s", full);
        c->psnr = NAN;
        n_cases++;
    }
    closedir(d);
}

static int by_name(const void *a, const void *b)
{
    const ref_case *x = a, *y = b;
    if (x->cubemap != y->cubemap)
        return x->cubemap - y->cubemap;
    return strcmp(x->rel, y->rel);
}

static void test_skipped(void **state)
{
    (void)state;
    print_message("skipped: %s or %s is absent\n", SBT "/ref", PRISM_BIN);
    skip();
}

int main(void)
{
    struct stat st;
    if (stat(SBT "/ref", &st) != 0 || stat(PRISM_BIN, &st) != 0) {
        const struct CMUnitTest t[] = {cmocka_unit_test(test_skipped)};
        return cmocka_run_group_tests(t, NULL, NULL);
    }
    const char *filter = getenv("PRISM_SBT_FILTER");
    collect(SBT "/ref", "", false, filter);
    collect(SBT "/ref_cubemap", "", true, filter);
    qsort(cases, (size_t)n_cases, sizeof cases[0], by_name);
    if (!mkdtemp(out_dir)) {
        fprintf(stderr, "cannot create %s\n", out_dir);
        return 1;
    }
    static struct CMUnitTest tests[MAX_CASES];
    static char names[MAX_CASES][300];
    for (int i = 0; i < n_cases; i++) {
        snprintf(names[i], sizeof names[i], "%.250s%s", cases[i].rel, cases[i].cubemap ? " [cubemap]" : "");
        tests[i].name = names[i];
        tests[i].test_func = test_reference_scene;
        tests[i].initial_state = &cases[i];
    }
    /* Every case of the list exists (unless filtered out): a renamed scene
     * must not drop its identity check silently. */
    int missing = 0;
    for (size_t i = 0; i < N_IDENTICAL; i++) {
        bool found = false;
        for (int k = 0; k < n_cases && !found; k++)
            found = !cases[k].cubemap && strcmp(cases[k].rel, identical[i]) == 0;
        if (!found && (!filter || strstr(identical[i], filter))) {
            fprintf(stderr, "identical case %s not found in %s\n", identical[i], SBT "/ref");
            missing++;
        }
    }
    int failures = _cmocka_run_group_tests("sbt_reference", tests, (size_t)n_cases, NULL, NULL) + missing;
    printf("\n%-34s %10s %8s  %s\n", "scene", "PSNR dB", "time s", "note");
    for (int i = 0; i < n_cases; i++) {
        const ref_case *c = &cases[i];
        char p[32];
        if (isnan(c->psnr))
            snprintf(p, sizeof p, "-");
        else if (c->psnr < 0)
            snprintf(p, sizeof p, "error");
        else
            snprintf(p, sizeof p, "%.2f", c->psnr);
        printf("%-34s %10s %8.1f  %s%s\n", names[i], p, c->seconds, c->psnr >= 0 && c->psnr < MIN_PSNR ? "< 40 " : "",
               c->note);
    }
    int n_inf = 0;
    for (int i = 0; i < n_cases; i++)
        n_inf += cases[i].psnr == INFINITY;
    printf("%d cases, %d identical to the course's image (%zu required)\n", n_cases, n_inf, N_IDENTICAL);
    rmdir(out_dir);
    return failures;
}
