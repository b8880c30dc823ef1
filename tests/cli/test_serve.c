/* test_serve.c - `prism serve` as an HTTP server, from raw sockets on
 * 127.0.0.1 (no other traffic; every wait is bounded):
 *  - it listens on loopback only unless --listen names another address
 *    (the socket's address in /proc/net/tcp);
 *  - paths outside its own assets (/../../etc/passwd, absolute paths,
 *    encoded dots, //etc/passwd) are 404; its page, API and three.js are 200;
 *  - malformed requests (bad header line, no Host, unknown method, a body,
 *    a bad Content-Length) are 400, oversized ones (long URLs, long or many
 *    headers, up to 600 KB) 400; past the 1 MiB request buffer the server
 *    gives the HTTP library, the library's own 414/431; an unparseable
 *    request line is dropped; after each it keeps serving;
 *  - 8 clients at once all get answers;
 *  - a scene edit during a render restarts it with the new scene; a broken
 *    edit shows FILE:LINE:COL: in /api/status and the server stays up; fixing
 *    it renders again;
 *  - SIGINT exits 130 and frees the port. */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <sys/socket.h>

#include <cmocka.h>

#include "cli/proc_util.h"

static char dir[256], scene_path[300], err_path[300];
static pid_t running; /* the server a test started and has not stopped */

static int setup(void **state)
{
    (void)state;
    pu_tempdir(dir, sizeof dir, "serve");
    snprintf(scene_path, sizeof scene_path, "%s/scene.ray", dir);
    snprintf(err_path, sizeof err_path, "%s/stderr.txt", dir);
    return dir[0] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    pu_rmtree(dir);
    return 0;
}

static const char scene_text[] = "SBT-raytracer 1.0\n"
                                 "camera { position = (0, 0, 4); viewdir = (0, 0, -1); updir = (0, 1, 0); }\n"
                                 "background { color = (0.1, 0.2, 0.3); }\n"
                                 "point_light { position = (2, 3, 4); color = (1, 1, 1); }\n"
                                 "sphere { material = { diffuse = (0.8, 0.3, 0.2); specular = (0.5, 0.5, 0.5); "
                                 "shininess = 30; reflective = (0.3, 0.3, 0.3); } }\n";

static void write_file(const char *path, const char *text)
{
    char tmp[400];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    FILE *fp = fopen(tmp, "w");
    assert_non_null(fp);
    fputs(text, fp);
    fclose(fp);
    assert_int_equal(rename(tmp, path), 0); /* whole, as an editor saves */
}

static void sleep_ms(int ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

typedef struct {
    pid_t pid;
    int port;
} server;

/* Starts `prism serve SCENE --port 0 EXTRA...` and reads its port from the
 * line it prints (waits at most 20 s). */
static server start(const char *const *extra)
{
    char *argv[32];
    int n = 0;
    argv[n++] = PRISM_BIN;
    argv[n++] = "serve";
    argv[n++] = scene_path;
    argv[n++] = "--port";
    argv[n++] = "0";
    for (int i = 0; extra && extra[i]; i++)
        argv[n++] = (char *)extra[i];
    argv[n] = NULL;
    unlink(err_path); /* not to read the last server's line */
    server sv = {pu_spawn(argv, NULL, err_path), 0};
    running = sv.pid;
    for (double t0 = pu_now(); pu_now() - t0 < 20 && !sv.port; sleep_ms(50)) {
        const char *text = pu_slurp(err_path);
        const char *p = strstr(text, "http://");
        const char *colon = p ? strchr(p + 7, ']') : NULL;
        colon = colon ? colon + 1 : p ? strchr(p + 7, ':') : NULL;
        if (colon && *colon == ':')
            sv.port = atoi(colon + 1);
    }
    if (!sv.port)
        fprintf(stderr, "server said: %s\n", pu_slurp(err_path));
    assert_true(sv.port > 0);
    return sv;
}

static void stop(server *sv)
{
    kill(sv->pid, SIGINT);
    running = 0;
    assert_int_equal(pu_wait(sv->pid, 20), 130);
}

/* After a failed test: the server it left. */
static int stop_leftover(void **state)
{
    (void)state;
    if (running > 0) {
        kill(running, SIGKILL);
        pu_wait(running, 10);
        running = 0;
    }
    return 0;
}

/* Sends raw bytes, reads the whole answer (server closes: Connection: close
 * or an error) into buf. Returns the status code, 0 when the connection
 * closed without an answer. */
static int exchange(int port, const void *req, size_t len, char *buf, size_t size)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    assert_true(fd >= 0);
    struct timeval tv = {10, 0};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    struct sockaddr_in a = {0};
    a.sin_family = AF_INET;
    a.sin_port = htons((uint16_t)port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    assert_int_equal(connect(fd, (struct sockaddr *)&a, sizeof a), 0);
    size_t sent = 0;
    while (sent < len) {
        ssize_t k = send(fd, (const char *)req + sent, len - sent, MSG_NOSIGNAL);
        if (k <= 0)
            break; /* the server may answer and close before reading it all */
        sent += (size_t)k;
    }
    size_t got = 0;
    for (;;) {
        ssize_t k = recv(fd, buf + got, size - 1 - got, 0);
        if (k <= 0)
            break;
        got += (size_t)k;
        if (got == size - 1)
            break;
    }
    buf[got] = 0;
    close(fd);
    int code = 0;
    if (sscanf(buf, "HTTP/1.%*d %d", &code) != 1)
        code = 0;
    return code;
}

static char response[1 << 20];

static int get(int port, const char *path)
{
    char req[4096];
    int n = snprintf(req, sizeof req, "GET %s HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n", path);
    return exchange(port, req, (size_t)n, response, sizeof response);
}

static int post(int port, const char *path)
{
    char req[4096];
    int n = snprintf(req, sizeof req,
                     "POST %s HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0\r\nConnection: close\r\n\r\n", path);
    return exchange(port, req, (size_t)n, response, sizeof response);
}

static const char *body(void)
{
    const char *b = strstr(response, "\r\n\r\n");
    return b ? b + 4 : "";
}

/* A number field of /api/status. */
static double status_field(int port, const char *name)
{
    assert_int_equal(get(port, "/api/status"), 200);
    char key[64];
    snprintf(key, sizeof key, "\"%s\":", name);
    const char *p = strstr(body(), key);
    return p ? atof(p + strlen(key)) : -1e300;
}

/* The local address of the socket listening on port, from /proc/net/tcp
 * (hex, as the kernel prints it), or "" when not found. */
static const char *listening_address(const char *table, int port)
{
    static char addr[64];
    addr[0] = 0;
    FILE *fp = fopen(table, "r");
    if (!fp)
        return addr;
    char line[512];
    while (fgets(line, sizeof line, fp)) {
        char local[64];
        unsigned st;
        if (sscanf(line, " %*d: %63s %*s %x", local, &st) != 2 || st != 0x0A) /* 0A = LISTEN */
            continue;
        char *colon = strrchr(local, ':');
        if (colon && (int)strtol(colon + 1, NULL, 16) == port) {
            *colon = 0;
            snprintf(addr, sizeof addr, "%s", local);
        }
    }
    fclose(fp);
    return addr;
}

static void test_loopback_only_unless_listen(void **state)
{
    (void)state;
    write_file(scene_path, scene_text);
    server sv = start(NULL);
    assert_string_equal(listening_address("/proc/net/tcp", sv.port), "0100007F"); /* 127.0.0.1 */
    stop(&sv);
    const char *any[] = {"--listen", "0.0.0.0", NULL};
    sv = start(any);
    assert_string_equal(listening_address("/proc/net/tcp", sv.port), "00000000");
    assert_int_equal(get(sv.port, "/api/status"), 200);
    stop(&sv);
    char *argv[] = {PRISM_BIN, "serve", scene_path, "--listen", "not-an-address", NULL};
    assert_int_equal(pu_run(argv, NULL, err_path, 20), 2);
    assert_non_null(strstr(pu_slurp(err_path), "--listen"));
}

static void test_only_its_own_files_are_served(void **state)
{
    (void)state;
    write_file(scene_path, scene_text);
    server sv = start(NULL);
    assert_int_equal(get(sv.port, "/"), 200);
    assert_non_null(strstr(body(), "<canvas id=\"view\">"));
    assert_int_equal(get(sv.port, "/app.js"), 200);
    assert_int_equal(get(sv.port, "/style.css"), 200);
    if (pu_exists("/usr/share/javascript/three/build/three.min.js"))
        assert_int_equal(get(sv.port, "/three/three.min.js"), 200);
    assert_int_equal(get(sv.port, "/api/scene"), 200);
    assert_non_null(strstr(body(), "\"prism-scene/1\""));
    const char *outside[] = {"/../../etc/passwd",
                             "/%2e%2e/%2e%2e/etc/passwd",
                             "/%2E%2E%2F%2E%2E%2Fetc%2Fpasswd",
                             "/..%2f..%2fetc%2fpasswd",
                             "/etc/passwd",
                             "//etc/passwd",
                             "/three/../../../../etc/passwd",
                             "/three/%2e%2e/%2e%2e/%2e%2e/%2e%2e/etc/passwd",
                             "/usr/share/javascript/three/build/three.min.js",
                             "http://127.0.0.1/etc/passwd",
                             "/index.html/../../../etc/passwd",
                             "/app.js%00.png",
                             "/scene.ray",
                             NULL};
    for (int i = 0; outside[i]; i++) {
        int code = get(sv.port, outside[i]);
        if (code != 404)
            fprintf(stderr, "%s -> %d\n", outside[i], code);
        assert_int_equal(code, 404);
        assert_null(strstr(body(), "root:"));
    }
    stop(&sv);
}

static void assert_still_serving(int port) { assert_int_equal(get(port, "/api/status"), 200); }

static void test_malformed_and_oversized_requests_are_refused(void **state)
{
    (void)state;
    write_file(scene_path, scene_text);
    server sv = start(NULL);
    static const char *const malformed[] = {
        "GET / HTTP/1.1\r\nHost: x\r\nNoColonHere\r\n\r\n",
        "GET / HTTP/1.1\r\n\r\n",                          /* HTTP/1.1 without Host */
        "FROB / HTTP/1.1\r\nHost: x\r\n\r\n",              /* unknown method */
        "GET / HTTP/1.1\r\nHost: x\r\nContent-Length: abc\r\n\r\n",
        "GET / HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\n\r\nhello", /* a body where none belongs */
        "POST /api/options HTTP/1.1\r\nHost: x\r\nContent-Length: 999999999\r\n\r\nxx",
        "GET /api/tree?x=abc&y=1 HTTP/1.1\r\nHost: x\r\n\r\n",
        "GET /api/tree?x=99999999999999999999&y=1 HTTP/1.1\r\nHost: x\r\n\r\n",
        "POST /api/options?spp=0 HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\n\r\n",
        "POST /api/options?width=100000 HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\n\r\n",
        NULL};
    for (int i = 0; malformed[i]; i++) {
        int code = exchange(sv.port, malformed[i], strlen(malformed[i]), response, sizeof response);
        if (code != 400)
            fprintf(stderr, "request %d -> %d\n", i, code);
        assert_int_equal(code, 400);
        assert_still_serving(sv.port);
    }
    /* A request line it cannot parse: the connection is dropped unanswered. */
    const char junk[] = "GARBAGE\r\n\r\n";
    int code = exchange(sv.port, junk, sizeof junk - 1, response, sizeof response);
    assert_true(code == 0 || code == 400);
    assert_still_serving(sv.port);

    /* Oversized: URLs, one long header and many headers up to 600 KB reach
     * the handler (the server gives libmicrohttpd a 1 MiB request buffer),
     * which answers 400; past that buffer (2 MB) the library answers 414 or
     * 431 itself. Each time the server keeps serving. */
    size_t big = 2100000;
    char *req = malloc(big + 200);
    assert_non_null(req);
    const size_t sizes[] = {30000, 70000, 200000, 600000, 2000000};
    for (int which = 0; which < 3; which++)
        for (int s = 0; s < 5; s++) {
            int n;
            if (which == 0)
                n = sprintf(req, "GET /%0*d HTTP/1.1\r\nHost: x\r\n\r\n", (int)sizes[s], 0);
            else if (which == 1)
                n = sprintf(req, "GET / HTTP/1.1\r\nHost: x\r\nX-Big: %0*d\r\n\r\n", (int)sizes[s], 0);
            else {
                if (sizes[s] > 200000)
                    continue; /* each header's record takes pool space too */
                n = sprintf(req, "GET / HTTP/1.1\r\nHost: x\r\n");
                while ((size_t)n < sizes[s])
                    n += sprintf(req + n, "X-%d: 0123456789012345678901234567890123456789\r\n", n);
                n += sprintf(req + n, "\r\n");
            }
            code = exchange(sv.port, req, (size_t)n, response, sizeof response);
            if (sizes[s] < 1000000) {
                if (code != 400)
                    fprintf(stderr, "request kind %d of %zu bytes -> %d\n", which, sizes[s], code);
                assert_int_equal(code, 400);
            } else {
                assert_true(code == 414 || code == 431 || code == 400);
            }
            assert_still_serving(sv.port);
        }
    free(req);
    /* Wrong methods on known paths. */
    assert_int_equal(get(sv.port, "/api/options"), 405);
    assert_int_equal(post(sv.port, "/api/status"), 405);
    stop(&sv);
}

typedef struct {
    int port, ok, failures;
} client_job;

static void *client(void *arg)
{
    client_job *j = arg;
    static const char *const paths[] = {"/api/status", "/api/tree?x=10&y=10", "/", "/api/scene", "/app.js"};
    char *buf = malloc(1 << 20);
    for (int i = 0; i < 25; i++) {
        char req[256];
        int n = snprintf(req, sizeof req, "GET %s HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n", paths[i % 5]);
        int fd = socket(AF_INET, SOCK_STREAM, 0);
        struct timeval tv = {20, 0};
        setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
        struct sockaddr_in a = {0};
        a.sin_family = AF_INET;
        a.sin_port = htons((uint16_t)j->port);
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        int code = 0;
        if (connect(fd, (struct sockaddr *)&a, sizeof a) == 0 && send(fd, req, (size_t)n, MSG_NOSIGNAL) == n) {
            size_t got = 0;
            ssize_t k;
            while ((k = recv(fd, buf + got, (1 << 20) - 1 - got, 0)) > 0 && got + (size_t)k < (1 << 20) - 1)
                got += (size_t)k;
            buf[got] = 0;
            sscanf(buf, "HTTP/1.1 %d", &code);
        }
        close(fd);
        if (code == 200)
            j->ok++;
        else
            j->failures++;
    }
    free(buf);
    return NULL;
}

static void test_eight_clients_at_once(void **state)
{
    (void)state;
    write_file(scene_path, scene_text);
    const char *opts[] = {"--width", "96", NULL};
    server sv = start(opts);
    /* The tree needs the scene loaded: wait for the first status with options. */
    for (double t0 = pu_now(); pu_now() - t0 < 20 && status_field(sv.port, "scene_version") < 1; sleep_ms(50)) {
    }
    pthread_t th[8];
    client_job jobs[8];
    for (int i = 0; i < 8; i++) {
        jobs[i] = (client_job){sv.port, 0, 0};
        assert_int_equal(pthread_create(&th[i], NULL, client, &jobs[i]), 0);
    }
    int ok = 0, failures = 0;
    for (int i = 0; i < 8; i++) {
        pthread_join(th[i], NULL);
        ok += jobs[i].ok;
        failures += jobs[i].failures;
    }
    assert_int_equal(failures, 0);
    assert_int_equal(ok, 8 * 25);
    stop(&sv);
}

/* Waits until the render of scene version v is done (at most 60 s). */
static void wait_done(int port, int v)
{
    double t0 = pu_now();
    while (pu_now() - t0 < 60) {
        if (status_field(port, "scene_version") >= v && strstr(body(), "\"done\":true"))
            return;
        sleep_ms(50);
    }
    fail_msg("render of scene version %d not done: %s", v, body());
}

static void test_scene_edits_restart_the_render(void **state)
{
    (void)state;
    write_file(scene_path, scene_text);
    /* Slow enough to be caught mid-render on two busy cores. */
    const char *opts[] = {"--width", "320", "--spp", "64", NULL};
    server sv = start(opts);
    double t0 = pu_now();
    while (pu_now() - t0 < 30 && status_field(sv.port, "image_pass") < 0)
        sleep_ms(20);
    assert_true(status_field(sv.port, "image_pass") >= 0);
    assert_false(strstr(body(), "\"done\":true"));
    /* Edit during the render: a blue sphere. */
    char edited[sizeof scene_text + 64];
    snprintf(edited, sizeof edited, "%s", scene_text);
    char *d = strstr(edited, "diffuse = (0.8, 0.3, 0.2)");
    assert_non_null(d);
    memcpy(d, "diffuse = (0.1, 0.2, 0.9)", 25);
    write_file(scene_path, edited);
    t0 = pu_now();
    while (pu_now() - t0 < 20 && status_field(sv.port, "scene_version") < 2)
        sleep_ms(20);
    assert_int_equal((int)status_field(sv.port, "scene_version"), 2);
    /* The centre pixel's tree now sees the new material. */
    assert_int_equal(get(sv.port, "/api/tree?x=160&y=120"), 200);
    assert_non_null(strstr(body(), "\"kind\":\"eye\""));
    assert_non_null(strstr(body(), "\"object_kind\":\"sphere\""));
    /* A broken edit: the error with its position, the server stays up. */
    write_file(scene_path, "SBT-raytracer 1.0\nsphere { material = { diffuse = (1, 1; } }\n");
    t0 = pu_now();
    const char *e = NULL;
    while (pu_now() - t0 < 20) {
        assert_int_equal(get(sv.port, "/api/status"), 200);
        if ((e = strstr(body(), "\"error\":\"")) != NULL)
            break;
        sleep_ms(20);
    }
    assert_non_null(e);
    char where[400];
    snprintf(where, sizeof where, "\"error\":\"%s:2:", scene_path);
    if (!strstr(body(), where))
        fail_msg("expected %s in %s", where, body());
    assert_int_equal(get(sv.port, "/api/tree?x=1&y=1"), 200); /* the last good scene still answers */
    /* Fixed again, and smaller options from the page: rendered to the end,
     * at the new size, without an error. */
    write_file(scene_path, scene_text);
    t0 = pu_now();
    while (pu_now() - t0 < 20 && status_field(sv.port, "scene_version") < 3)
        sleep_ms(20);
    assert_int_equal(post(sv.port, "/api/options?width=48&height=40&spp=4"), 200);
    wait_done(sv.port, 3);
    assert_non_null(strstr(body(), "\"width\":48,\"height\":40,\"spp\":4"));
    assert_non_null(strstr(body(), "\"error\":null"));
    assert_int_equal(get(sv.port, "/api/image.png"), 200);
    assert_non_null(strstr(response, "image/png"));
    stop(&sv);
}

static void test_sigint_exits_130_and_frees_the_port(void **state)
{
    (void)state;
    write_file(scene_path, scene_text);
    const char *opts[] = {"--width", "320", "--spp", "64", NULL};
    server sv = start(opts); /* stopped mid-render */
    assert_int_equal(get(sv.port, "/api/status"), 200);
    double t0 = pu_now();
    stop(&sv);
    assert_true(pu_now() - t0 < 10);
    /* Nothing listens there any more: a new listener may bind (connections
     * the old server closed may linger in TIME_WAIT, which SO_REUSEADDR
     * allows; a live listener it does not). */
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    int one = 1;
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    struct sockaddr_in a = {0};
    a.sin_family = AF_INET;
    a.sin_port = htons((uint16_t)sv.port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    assert_int_equal(bind(fd, (struct sockaddr *)&a, sizeof a), 0);
    assert_int_equal(listen(fd, 1), 0);
    close(fd);
    assert_string_equal(listening_address("/proc/net/tcp", sv.port), "");
}

static void test_usage_errors(void **state)
{
    (void)state;
    char *no_scene[] = {PRISM_BIN, "serve", NULL};
    assert_int_equal(pu_run(no_scene, NULL, err_path, 20), 2);
    char missing[400];
    snprintf(missing, sizeof missing, "%s/missing.ray", dir);
    char *absent[] = {PRISM_BIN, "serve", missing, "--port", "0", NULL};
    assert_int_equal(pu_run(absent, NULL, err_path, 20), 2);
    assert_non_null(strstr(pu_slurp(err_path), "missing.ray"));
    write_file(scene_path, scene_text);
    char *bad_port[] = {PRISM_BIN, "serve", scene_path, "--port", "70000", NULL};
    assert_int_equal(pu_run(bad_port, NULL, err_path, 20), 2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_teardown(test_usage_errors, stop_leftover),
        cmocka_unit_test_teardown(test_loopback_only_unless_listen, stop_leftover),
        cmocka_unit_test_teardown(test_only_its_own_files_are_served, stop_leftover),
        cmocka_unit_test_teardown(test_malformed_and_oversized_requests_are_refused, stop_leftover),
        cmocka_unit_test_teardown(test_eight_clients_at_once, stop_leftover),
        cmocka_unit_test_teardown(test_scene_edits_restart_the_render, stop_leftover),
        cmocka_unit_test_teardown(test_sigint_exits_130_and_frees_the_port, stop_leftover),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
