/* proc_util.h - running the built `prism` (and mpirun) from the cli tests:
 * fork/exec with extra environment, stderr captured to a file, a wall-clock
 * limit, and file helpers. Header-only (static) so each test stays one file. */
#ifndef PRISM_TESTS_PROC_UTIL_H
#define PRISM_TESTS_PROC_UTIL_H

#include <errno.h>
#include <stdarg.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static inline double pu_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Starts argv (argv[0] searched in PATH) with env entries "K=V" added, stdout
 * to /dev/null and stderr to err_path (may be NULL). Returns the pid. */
static inline pid_t pu_spawn(char *const argv[], const char *const env[], const char *err_path)
{
    pid_t pid = fork();
    if (pid != 0)
        return pid;
    for (int i = 0; env && env[i]; i++)
        putenv((char *)env[i]);
    int devnull = open("/dev/null", O_WRONLY);
    if (devnull >= 0)
        dup2(devnull, 1);
    if (err_path) {
        int fd = open(err_path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0)
            dup2(fd, 2);
    }
    setpgid(0, 0); /* own group: the test can stop a runaway job and its children at once */
    execvp(argv[0], argv);
    _exit(127);
}

/* Waits for pid up to limit seconds; kills its process group after that.
 * Returns the exit status (128+signal when killed), -1 on timeout. */
static inline int pu_wait(pid_t pid, double limit)
{
    double t0 = pu_now();
    for (;;) {
        int st;
        pid_t r = waitpid(pid, &st, WNOHANG);
        if (r == pid)
            return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        if (pu_now() - t0 > limit) {
            kill(-pid, SIGKILL);
            waitpid(pid, &st, 0);
            return -1;
        }
        struct timespec ts = {0, 20 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
}

static inline int pu_run(char *const argv[], const char *const env[], const char *err_path, double limit)
{
    return pu_wait(pu_spawn(argv, env, err_path), limit);
}

/* 1 when the files exist and hold the same bytes. */
static inline int pu_same_bytes(const char *a, const char *b)
{
    FILE *fa = fopen(a, "rb"), *fb = fopen(b, "rb");
    int same = fa && fb;
    while (same) {
        int ca = fgetc(fa), cb = fgetc(fb);
        if (ca != cb)
            same = 0;
        if (ca == EOF || cb == EOF)
            break;
    }
    if (fa)
        fclose(fa);
    if (fb)
        fclose(fb);
    return same;
}

static inline int pu_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

/* The whole file as a string (static buffer, truncated at 64 KiB). */
static inline const char *pu_slurp(const char *path)
{
    static char buf[65536];
    buf[0] = 0;
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return buf;
    size_t n = fread(buf, 1, sizeof buf - 1, fp);
    buf[n] = 0;
    fclose(fp);
    return buf;
}

/* Newlines in s: how many lines a message took. */
static inline int pu_count_lines(const char *s)
{
    int n = 0;
    for (; *s; s++)
        n += *s == '\n';
    return n;
}

/* 1 in a build under AddressSanitizer (gcc or clang), whose start-up cost
 * timing checks must allow for. */
#if defined(__SANITIZE_ADDRESS__)
#define PU_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define PU_SANITIZED 1
#endif
#endif
#ifndef PU_SANITIZED
#define PU_SANITIZED 0
#endif

/* A fresh directory under /tmp for one test's files. */
static inline void pu_tempdir(char *out, size_t size, const char *tag)
{
    snprintf(out, size, "/tmp/prism-%s-XXXXXX", tag);
    if (!mkdtemp(out))
        out[0] = 0;
}

/* dir/name, in one of 8 rotating buffers: up to 8 such paths can be in use at once. */
static inline const char *pu_path_in(const char *dir, const char *name)
{
    static char bufs[8][600];
    static int k;
    char *b = bufs[k++ % 8];
    snprintf(b, sizeof bufs[0], "%s/%s", dir, name);
    return b;
}

static inline void pu_rmtree(const char *dir)
{
    if (!dir[0])
        return;
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
}

/* Runs `cd dir && PRISM_BIN ARGS` (printf-style) through the shell, standard
 * input from /dev/null, standard output into out and standard error into err
 * (each size bytes, truncated; NULL to drop it). ARGS may redirect any of
 * them again (`> a.exr`, `< s.ray`): its redirections come last and win.
 * Returns the exit status, -1 when the shell did not exit normally. Needs
 * PRISM_BIN defined before this header is included. */
#ifdef PRISM_BIN
static inline int pu_prism_in(const char *dir, char *out, char *err, size_t size, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));
static inline int pu_prism_in(const char *dir, char *out, char *err, size_t size, const char *fmt, ...)
{
    char args[2048], cmd[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(args, sizeof args, fmt, ap);
    va_end(ap);
    snprintf(cmd, sizeof cmd, "cd '%s' && timeout 300 %s </dev/null >'%s/.out.txt' 2>'%s/.err.txt' %s", dir, PRISM_BIN,
             dir, dir, args);
    int st = system(cmd);
    char p[600];
    if (out) {
        snprintf(p, sizeof p, "%s/.out.txt", dir);
        snprintf(out, size, "%s", pu_slurp(p));
    }
    if (err) {
        snprintf(p, sizeof p, "%s/.err.txt", dir);
        snprintf(err, size, "%s", pu_slurp(p));
    }
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}
#endif

/* Full path of an executable found in PATH, or NULL. */
static inline const char *pu_which(const char *name)
{
    static char found[4096];
    const char *path = getenv("PATH");
    if (!path)
        return NULL;
    while (*path) {
        const char *colon = strchr(path, ':');
        size_t len = colon ? (size_t)(colon - path) : strlen(path);
        snprintf(found, sizeof found, "%.*s/%s", (int)len, path, name);
        if (access(found, X_OK) == 0)
            return found;
        path += len + (colon ? 1 : 0);
    }
    return NULL;
}

#endif
