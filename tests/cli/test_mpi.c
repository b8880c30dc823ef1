/* test_mpi.c - `mpirun -np N prism render` (src/cli/mpi_render.c): the image
 * is byte-identical to a single-process render for any N and tile order, a
 * killed or hung rank fails the job quickly without an output file, a scene
 * unreadable on one rank is reported. Without MPI built in, the launcher
 * environment gets the install hint. Tests needing mpirun skip without it. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <dirent.h>

#include "cli/proc_util.h"

/* Open MPI refuses root without the first two; harmless otherwise. Open MPI
 * leaks at exit from plugins it has unloaded (LeakSanitizer cannot name them
 * to suppress), so a sanitizer build checks the ranks for everything but leaks. */
#define ROOT_OK "OMPI_ALLOW_RUN_AS_ROOT=1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1", "ASAN_OPTIONS=detect_leaks=0"

typedef struct {
    char dir[256];
    const char *mpirun;
} fixture;

static int setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    pu_tempdir(f->dir, sizeof f->dir, "mpi");
    const char *m = pu_which("mpirun");
    f->mpirun = m ? strdup(m) : NULL;
    *state = f;
    return f->dir[0] ? 0 : -1;
}

static int teardown(void **state)
{
    fixture *f = *state;
    pu_rmtree(f->dir);
    free((char *)f->mpirun);
    free(f);
    return 0;
}

static const char *in_dir(const fixture *f, const char *name) { return pu_path_in(f->dir, name); }

#ifdef PRISM_HAVE_MPI

static int need_mpirun(const fixture *f)
{
    if (!f->mpirun) {
        fprintf(stderr, "mpirun not found in PATH (apt-get install openmpi-bin); skipping\n");
        return 0;
    }
    return 1;
}

/* The small frame the equality tests use: built-in scene, 160x120, 4 spp, 1 thread a rank. */
#define SMALL "--width", "160", "--height", "120", "--spp", "4", "--threads", "1", "--quiet"

static void plain_render(const char *out)
{
    char *argv[] = {PRISM_BIN, "render", SMALL, "-o", (char *)out, NULL};
    assert_int_equal(pu_run(argv, NULL, NULL, 120), 0);
}

static int mpi_render_small(const fixture *f, const char *np, const char *out, const char *const env[])
{
    char *argv[] = {(char *)f->mpirun, "--oversubscribe", "-np", (char *)np, PRISM_BIN, "render", SMALL,
                    "-o",              (char *)out,       NULL};
    return pu_run(argv, env, in_dir(f, "mpi-err.txt"), 120);
}

static void test_mpi_np_1_2_3_give_the_bytes_of_a_plain_render(void **state)
{
    fixture *f = *state;
    if (!need_mpirun(f))
        skip();
    const char *ext[2] = {"pfm", "png"};
    const char *const env[] = {ROOT_OK, NULL};
    for (int e = 0; e < 2; e++) {
        char name[32];
        snprintf(name, sizeof name, "plain.%s", ext[e]);
        char *plain = strdup(in_dir(f, name));
        plain_render(plain);
        for (int n = 1; n <= 3; n++) {
            char np[8];
            snprintf(np, sizeof np, "%d", n);
            snprintf(name, sizeof name, "np%d.%s", n, ext[e]);
            const char *out = in_dir(f, name);
            int rc = mpi_render_small(f, np, out, env);
            if (rc != 0)
                fail_msg("mpirun -np %d exited %d: %s", n, rc, pu_slurp(in_dir(f, "mpi-err.txt")));
            if (!pu_same_bytes(plain, out))
                fail_msg("-np %d .%s differs from the plain render", n, ext[e]);
        }
        free(plain);
    }
}

static void test_mpi_shuffled_tile_order_gives_the_same_bytes(void **state)
{
    fixture *f = *state;
    if (!need_mpirun(f))
        skip();
    char *plain = strdup(in_dir(f, "plain.pfm"));
    plain_render(plain);
    /* 16-pixel tiles: 80 of them, cut across the library's 32-pixel tiles. */
    const char *seeds[3] = {"PRISM_MPI_SHUFFLE_SEED=1", "PRISM_MPI_SHUFFLE_SEED=2", "PRISM_MPI_SHUFFLE_SEED=99"};
    for (int i = 0; i < 3; i++) {
        const char *const env[] = {ROOT_OK, seeds[i], "PRISM_MPI_TILE=16", NULL};
        const char *out = in_dir(f, "shuffled.pfm");
        int rc = mpi_render_small(f, "3", out, env);
        if (rc != 0)
            fail_msg("%s: mpirun exited %d: %s", seeds[i], rc, pu_slurp(in_dir(f, "mpi-err.txt")));
        if (!pu_same_bytes(plain, out))
            fail_msg("%s: differs from the plain render", seeds[i]);
    }
    free(plain);
}

static void test_mpi_region_across_ranks_equals_a_single_process_part(void **state)
{
    fixture *f = *state;
    if (!need_mpirun(f))
        skip();
    char *one = strdup(in_dir(f, "one.pfm")), *two = strdup(in_dir(f, "two.pfm"));
    char *argv[] = {PRISM_BIN, "render", SMALL, "--region", "13,7,150,101", "-o", one, NULL};
    assert_int_equal(pu_run(argv, NULL, NULL, 120), 0);
    char *margv[] = {(char *)f->mpirun, "--oversubscribe", "-np", "2", PRISM_BIN, "render", SMALL,
                     "--region",        "13,7,150,101",    "-o",  two, NULL};
    const char *const env[] = {ROOT_OK, NULL};
    assert_int_equal(pu_run(margv, env, NULL, 120), 0);
    assert_true(pu_same_bytes(one, two));
    char a[600], b[600];
    snprintf(a, sizeof a, "%s.region", one);
    snprintf(b, sizeof b, "%s.region", two);
    assert_true(pu_same_bytes(a, b)); /* same frame, region and pixel hash */
    free(one), free(two);
}

/* The rank-`rank` process among mpirun's children (their environment says
 * OMPI_COMM_WORLD_RANK), or -1. */
static pid_t find_rank(pid_t mpirun, int rank)
{
    char want[64];
    snprintf(want, sizeof want, "OMPI_COMM_WORLD_RANK=%d", rank);
    DIR *d = opendir("/proc");
    pid_t found = -1;
    struct dirent *de;
    while (d && found < 0 && (de = readdir(d))) {
        char path[300], buf[65536];
        pid_t pid = (pid_t)atoi(de->d_name);
        if (pid <= 0)
            continue;
        snprintf(path, sizeof path, "/proc/%d/stat", (int)pid);
        FILE *fp = fopen(path, "r");
        if (!fp)
            continue;
        int ppid = 0;
        /* pid (comm) state ppid: comm has no ')' for prism/mpirun */
        int ok = fscanf(fp, "%*d (%*[^)]) %*c %d", &ppid) == 1;
        fclose(fp);
        if (!ok || ppid != mpirun)
            continue;
        snprintf(path, sizeof path, "/proc/%d/environ", (int)pid);
        fp = fopen(path, "rb");
        if (!fp)
            continue;
        size_t n = fread(buf, 1, sizeof buf - 1, fp);
        fclose(fp);
        buf[n] = 0;
        for (size_t i = 0; i < n; i += strlen(buf + i) + 1) {
            if (!strcmp(buf + i, want))
                found = pid;
        }
    }
    if (d)
        closedir(d);
    return found;
}

/* CPU seconds a process has used (utime + stime). */
static double cpu_seconds(pid_t pid)
{
    char path[64];
    snprintf(path, sizeof path, "/proc/%d/stat", (int)pid);
    FILE *fp = fopen(path, "r");
    unsigned long ut = 0, st = 0;
    if (!fp)
        return -1;
    int ok = fscanf(fp, "%*d (%*[^)]) %*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %lu %lu", &ut, &st) == 2;
    fclose(fp);
    return ok ? (double)(ut + st) / (double)sysconf(_SC_CLK_TCK) : -1;
}

/* No file named out, nor a temporary "out.tmp<pid>", in the directory. */
static void assert_nothing_written(const fixture *f, const char *base)
{
    DIR *d = opendir(f->dir);
    assert_non_null(d);
    struct dirent *de;
    while ((de = readdir(d)))
        if (!strncmp(de->d_name, base, strlen(base)))
            fail_msg("%s was left behind", de->d_name);
    closedir(d);
}

/* Starts a render slow enough to be caught mid-frame (about 10 CPU seconds
 * for the two ranks), waits until rank 1 has rendered for 0.3 CPU seconds,
 * sends it sig and returns mpirun's exit status and the seconds it took. */
static int hurt_worker(const fixture *f, int sig, const char *timeout_env, double *seconds)
{
    char *argv[] = {(char *)f->mpirun, "--oversubscribe", "-np",     "2",   PRISM_BIN, "render", "--width",
                    "640",             "--height",        "480",     "--spp", "64",    "--threads", "1",
                    "--quiet",         "-o",              (char *)in_dir(f, "victim.png"), NULL};
    const char *const env[] = {ROOT_OK, timeout_env, NULL};
    pid_t job = pu_spawn(argv, env, in_dir(f, "victim-err.txt"));
    pid_t worker = -1;
    double t0 = pu_now();
    while (pu_now() - t0 < 30) {
        if (worker < 0)
            worker = find_rank(job, 1);
        if (worker > 0 && cpu_seconds(worker) >= 0.3)
            break;
        struct timespec ts = {0, 20 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    assert_true(worker > 0);
    double t_hit = pu_now();
    kill(worker, sig);
    int rc = pu_wait(job, 60);
    *seconds = pu_now() - t_hit;
    if (sig == SIGSTOP)
        kill(worker, SIGKILL); /* in case mpirun left the stopped rank behind */
    return rc;
}

static void test_mpi_killed_worker_fails_the_job_fast_without_output(void **state)
{
    fixture *f = *state;
    if (!need_mpirun(f))
        skip();
    double s = 0;
    int rc = hurt_worker(f, SIGKILL, NULL, &s);
    const char *err = pu_slurp(in_dir(f, "victim-err.txt"));
    if (rc == 0 || rc == -1)
        fail_msg("mpirun exited %d after a rank was killed: %s", rc, err);
    /* Open MPI ends the job when a rank dies; rank 0 gets SIGTERM and stops. */
    assert_true(s < 15);
    if (!strstr(err, "rank 1"))
        fail_msg("no message names the dead rank: %s", err);
    assert_nothing_written(f, "victim.png");
}

static void test_mpi_hung_worker_times_out_without_output(void **state)
{
    fixture *f = *state;
    if (!need_mpirun(f))
        skip();
    /* A stopped process is what a vanished host looks like: no exit, no bytes.
     * mpirun cannot tell; rank 0's heartbeat timeout (2 s here) must. */
    double s = 0;
    int rc = hurt_worker(f, SIGSTOP, "PRISM_MPI_TIMEOUT=2", &s);
    const char *err = pu_slurp(in_dir(f, "victim-err.txt"));
    if (rc == 0 || rc == -1)
        fail_msg("mpirun exited %d after a rank hung: %s", rc, err);
    /* The silence may have begun up to one heartbeat (0.5 s) before the
     * SIGSTOP, so the timeout can fire 1.5 s after it; 20 s is a loaded CI. */
    if (!(s >= 1.0 && s < 20))
        fail_msg("the hung rank was reported after %.2f s, expected 1..20 s", s);
    if (!strstr(err, "rank 1 (") || !strstr(err, "has sent nothing"))
        fail_msg("no message names the silent rank: %s", err);
    assert_nothing_written(f, "victim.png");
}

static void test_mpi_scene_unreadable_on_one_rank_is_reported_without_output(void **state)
{
    fixture *f = *state;
    if (!need_mpirun(f))
        skip();
    /* The same relative path, readable from rank 0's directory only. */
    char *a = strdup(in_dir(f, "a")), *b = strdup(in_dir(f, "b")), *out = strdup(in_dir(f, "scene.png"));
    assert_int_equal(mkdir(a, 0755), 0);
    assert_int_equal(mkdir(b, 0755), 0);
    char path[600];
    snprintf(path, sizeof path, "%s/empty.ray", a);
    FILE *fp = fopen(path, "w");
    assert_non_null(fp);
    fputs("SBT-raytracer 1.0\ncamera { position = (0,0,4); viewdir = (0,0,-1); updir = (0,1,0); }\n", fp);
    fclose(fp);
    char *argv[] = {(char *)f->mpirun, "--oversubscribe", "-np", "1", "-wdir", a, PRISM_BIN, "render", "empty.ray",
                    "--width", "32", "--quiet", "-o", out, ":", "-np", "1", "-wdir", b, PRISM_BIN, "render",
                    "empty.ray", "--width", "32", "--quiet", "-o", out, NULL};
    const char *const env[] = {ROOT_OK, NULL};
    int rc = pu_run(argv, env, in_dir(f, "scene-err.txt"), 60);
    const char *err = pu_slurp(in_dir(f, "scene-err.txt"));
    if (rc != 2)
        fail_msg("mpirun exited %d, want 2: %s", rc, err);
    if (!strstr(err, "rank 1 (") || !strstr(err, "every host must be able to read the scene"))
        fail_msg("no clear message: %s", err);
    assert_false(pu_exists(out));
    free(a), free(b), free(out);
}

#else /* no MPI built in */

static void test_mpi_launcher_env_without_mpi_prints_install_hint_and_exits_2(void **state)
{
    fixture *f = *state;
    char *out = strdup(in_dir(f, "x.png"));
    char *argv[] = {PRISM_BIN, "render", "--width", "16", "--quiet", "-o", out, NULL};
    /* What mpirun -np 2 would set; PMI_SIZE is MPICH's and Slurm's. */
    const char *envs[2] = {"OMPI_COMM_WORLD_SIZE=2", "PMI_SIZE=2"};
    for (int i = 0; i < 2; i++) {
        const char *const env[] = {envs[i], NULL};
        assert_int_equal(pu_run(argv, env, in_dir(f, "err.txt"), 60), 2);
        assert_non_null(strstr(pu_slurp(in_dir(f, "err.txt")), "apt-get install libopenmpi-dev openmpi-bin"));
        assert_false(pu_exists(out));
    }
    /* A job of one process is just a render. */
    const char *const one[] = {"OMPI_COMM_WORLD_SIZE=1", NULL};
    assert_int_equal(pu_run(argv, one, NULL, 60), 0);
    assert_true(pu_exists(out));
    free(out);
}

#endif

int main(void)
{
    const struct CMUnitTest tests[] = {
#ifdef PRISM_HAVE_MPI
        cmocka_unit_test_setup_teardown(test_mpi_np_1_2_3_give_the_bytes_of_a_plain_render, setup, teardown),
        cmocka_unit_test_setup_teardown(test_mpi_shuffled_tile_order_gives_the_same_bytes, setup, teardown),
        cmocka_unit_test_setup_teardown(test_mpi_region_across_ranks_equals_a_single_process_part, setup, teardown),
        cmocka_unit_test_setup_teardown(test_mpi_killed_worker_fails_the_job_fast_without_output, setup, teardown),
        cmocka_unit_test_setup_teardown(test_mpi_hung_worker_times_out_without_output, setup, teardown),
        cmocka_unit_test_setup_teardown(test_mpi_scene_unreadable_on_one_rank_is_reported_without_output, setup,
                                        teardown),
#else
        cmocka_unit_test_setup_teardown(test_mpi_launcher_env_without_mpi_prints_install_hint_and_exits_2, setup,
                                        teardown),
#endif
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
