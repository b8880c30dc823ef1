/* cmd_serve.c - `prism serve SCENE`: the inspector in a browser. An HTTP
 * server (libmicrohttpd) on 127.0.0.1 unless --listen says otherwise serves
 * one page (src/cli/web/, compiled in) and a small JSON API:
 *   GET  /api/status            render progress, the scene's load error
 *   GET  /api/image.png         the latest finished pass (?download=1: as a file)
 *   GET  /api/scene             objects, lights and camera for the 3D view
 *   GET  /api/tree?x=&y=&k=     the ray tree of a pixel sample (docs/inspector.md)
 *   POST /api/options?width=&height=&spp=&depth=&compat=&spectral=&wavelengths=
 * Everything served comes from fixed tables; no path is ever built from the
 * URL, so anything else is 404. A render thread refines the image in passes
 * (quarter size at 1 spp, full size at 1 spp, then the full spp) and starts
 * again when the options or the scene file change; a watcher thread polls the
 * file. A client of prism.h only. */
#include <arpa/inet.h>
#include <errno.h>
#include <microhttpd.h>
#include <netinet/in.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "cli.h"
#include "commands.h"
#include "inspect_options.h"
#include "mhd_runtime.h"
#include "prism.h"
#include "ray_tree_json.h"
#include "web_assets.h"

#ifndef PRISM_THREE_DIR
#define PRISM_THREE_DIR "/usr/share/javascript/three"
#endif

/* Limits of what a client may ask for. */
#define SERVE_MAX_SIZE 4096
#define SERVE_MAX_SPP 4096
#define SERVE_MAX_URL 2048
#define SERVE_MAX_HEADERS 16384
/* libmicrohttpd keeps a request's line and headers in a per-connection pool
 * and answers 414 or 431 itself when they do not fit: a large pool (memory
 * is touched only as a request fills it) lets every request up to it reach
 * the handler, which answers 400 past the limits above. At most
 * SERVE_MAX_CONNECTIONS of them: 64 MiB in all. */
#define SERVE_CONNECTION_MEMORY ((size_t)1 << 20)
#define SERVE_MAX_CONNECTIONS 64
#define SERVE_MAX_TRIANGLES 20000
#define SERVE_POLL_NS 200000000L /* the scene file is looked at 5 times a second */

static volatile sig_atomic_t g_stop;

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

/* Files of Debian's libjs-three, read once at start; URL -> file, fixed. */
typedef struct {
    const char *url, *file;
    char *data;
    size_t size;
} vendor_file;

static vendor_file vendor_files[] = {
    {"/three/three.min.js", PRISM_THREE_DIR "/build/three.min.js", NULL, 0},
    {"/three/OrbitControls.js", PRISM_THREE_DIR "/examples/js/controls/OrbitControls.js", NULL, 0},
    {"/three/LineSegmentsGeometry.js", PRISM_THREE_DIR "/examples/js/lines/LineSegmentsGeometry.js", NULL, 0},
    {"/three/LineMaterial.js", PRISM_THREE_DIR "/examples/js/lines/LineMaterial.js", NULL, 0},
    {"/three/LineSegments2.js", PRISM_THREE_DIR "/examples/js/lines/LineSegments2.js", NULL, 0},
};
#define N_VENDOR (sizeof vendor_files / sizeof vendor_files[0])

typedef struct {
    const char *scene_path;
    char tmpdir[64];
    pthread_mutex_t lock;
    pthread_cond_t wake;
    pthread_rwlock_t scene_lock; /* readers: tree requests; the writer swaps the scene */
    /* under scene_lock */
    prism_scene *scene;
    /* under lock */
    inspect_options want;     /* the options the page asked for */
    prism_render_options opt; /* the full-size options for the current scene (trees use these) */
    int have_opt;
    unsigned generation;      /* bumps on every restart (options, scene) */
    unsigned scene_version;   /* bumps when a new scene is loaded */
    char error[1400];         /* the last load's error, "" when it loaded */
    int file_changed, stop;
    atomic_int cancel;
    int pass, n_passes, pass_w, pass_h, pass_spp, tiles_done, tiles_total, done;
    unsigned char *png;
    size_t png_size;
    unsigned png_generation;
    int png_pass;
    char *scene_json;
    size_t scene_json_size;
    struct timespec started;
} server;

/* ---- scene file, render passes ------------------------------------------- */

typedef struct {
    dev_t dev;
    ino_t ino;
    off_t size;
    struct timespec mtime;
    int exists;
} file_stamp;

static file_stamp stamp_of(const char *path)
{
    file_stamp s;
    memset(&s, 0, sizeof s);
    struct stat sb;
    if (stat(path, &sb) == 0) {
        s.exists = 1;
        s.dev = sb.st_dev, s.ino = sb.st_ino, s.size = sb.st_size, s.mtime = sb.st_mtim;
    }
    return s;
}

static int same_stamp(const file_stamp *a, const file_stamp *b)
{
    return a->exists == b->exists && a->dev == b->dev && a->ino == b->ino && a->size == b->size &&
           a->mtime.tv_sec == b->mtime.tv_sec && a->mtime.tv_nsec == b->mtime.tv_nsec;
}

static void *watcher(void *arg)
{
    server *sv = arg;
    file_stamp last = stamp_of(sv->scene_path);
    for (;;) {
        struct timespec ts = {0, SERVE_POLL_NS};
        nanosleep(&ts, NULL);
        pthread_mutex_lock(&sv->lock);
        int stop = sv->stop;
        pthread_mutex_unlock(&sv->lock);
        if (stop)
            return NULL;
        file_stamp now = stamp_of(sv->scene_path);
        if (!same_stamp(&now, &last)) {
            last = now;
            pthread_mutex_lock(&sv->lock);
            sv->file_changed = 1;
            atomic_store(&sv->cancel, 1);
            pthread_cond_signal(&sv->wake);
            pthread_mutex_unlock(&sv->lock);
        }
    }
}

/* Options for the scene from what the page wants; 0 or 2 (sizes). */
static int options_for(const prism_scene *scene, const inspect_options *want, prism_render_options *opt)
{
    return inspect_render_options(scene, want, opt);
}

/* Loads the scene file; on success swaps it in and restarts the passes. */
static void reload_scene(server *sv)
{
    prism_error err = {0};
    prism_scene *s = NULL;
    pthread_mutex_lock(&sv->lock);
    inspect_options want = sv->want;
    pthread_mutex_unlock(&sv->lock);
    prism_status st = inspect_load_scene(sv->scene_path, &want, &s, &err);
    prism_render_options opt;
    if (st == PRISM_OK && options_for(s, &want, &opt) != 0) {
        st = err.code = PRISM_ERR_RANGE;
        snprintf(err.msg, sizeof err.msg, "the scene's aspect ratio gives an impossible image size");
    }
    if (st != PRISM_OK) {
        prism_scene_free(s);
        pthread_mutex_lock(&sv->lock);
        prism_error_format(&err, sv->error, sizeof sv->error);
        pthread_mutex_unlock(&sv->lock);
        return;
    }
    cJSON *j = scene_json(s, SERVE_MAX_TRIANGLES);
    char *text = j ? cJSON_PrintUnformatted(j) : NULL;
    cJSON_Delete(j);
    pthread_rwlock_wrlock(&sv->scene_lock);
    prism_scene *old = sv->scene;
    sv->scene = s;
    pthread_mutex_lock(&sv->lock);
    sv->error[0] = 0;
    sv->opt = opt;
    sv->have_opt = 1;
    sv->generation++;
    sv->scene_version++;
    sv->pass = 0;
    sv->done = 0;
    free(sv->scene_json);
    sv->scene_json = text;
    sv->scene_json_size = text ? strlen(text) : 0;
    pthread_mutex_unlock(&sv->lock);
    pthread_rwlock_unlock(&sv->scene_lock);
    prism_scene_free(old);
}

static void on_progress(void *user, int done, int total)
{
    server *sv = user;
    pthread_mutex_lock(&sv->lock);
    sv->tiles_done = done;
    sv->tiles_total = total;
    pthread_mutex_unlock(&sv->lock);
}

/* The passes of a render at opt: quarter size 1 spp, full 1 spp, full spp. */
static int pass_count(const prism_render_options *opt)
{
    int quarter = opt->width >= 64 && opt->height >= 64;
    return quarter + 1 + (prism_pixel_sample_count(opt) > 1);
}

static prism_render_options pass_options(const prism_render_options *full, int pass)
{
    prism_render_options o = *full;
    int quarter = full->width >= 64 && full->height >= 64;
    if (quarter && pass == 0) {
        o.width = (full->width + 3) / 4;
        o.height = (full->height + 3) / 4;
        o.spp = 1;
    } else if (pass == quarter) {
        o.spp = 1;
    }
    return o;
}

/* The image as PNG bytes, through a file in the server's own directory. */
static int encode_png(server *sv, const prism_image *img, int compat, unsigned char **out, size_t *size)
{
    char path[128];
    snprintf(path, sizeof path, "%s/pass.png", sv->tmpdir);
    prism_error err = {0};
    if (prism_image_write(img, path, compat, &err) != PRISM_OK)
        return -1;
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return -1;
    fseek(fp, 0, SEEK_END);
    long n = ftell(fp);
    fseek(fp, 0, SEEK_SET);
    unsigned char *buf = n > 0 ? malloc((size_t)n) : NULL;
    int ok = buf && fread(buf, 1, (size_t)n, fp) == (size_t)n;
    fclose(fp);
    unlink(path);
    if (!ok) {
        free(buf);
        return -1;
    }
    *out = buf;
    *size = (size_t)n;
    return 0;
}

static void *render_loop(void *arg)
{
    server *sv = arg;
    for (;;) {
        pthread_mutex_lock(&sv->lock);
        while (!sv->stop && !sv->file_changed && (!sv->have_opt || sv->done))
            pthread_cond_wait(&sv->wake, &sv->lock);
        if (sv->stop) {
            pthread_mutex_unlock(&sv->lock);
            return NULL;
        }
        int reload = sv->file_changed;
        sv->file_changed = 0;
        pthread_mutex_unlock(&sv->lock);
        if (reload) {
            reload_scene(sv);
            continue;
        }
        pthread_mutex_lock(&sv->lock);
        prism_render_options full = sv->opt;
        unsigned gen = sv->generation;
        int pass = sv->pass;
        sv->n_passes = pass_count(&full);
        prism_render_options o = pass_options(&full, pass);
        sv->pass_w = o.width, sv->pass_h = o.height, sv->pass_spp = prism_pixel_sample_count(&o);
        sv->tiles_done = 0, sv->tiles_total = 0;
        atomic_store(&sv->cancel, 0);
        pthread_mutex_unlock(&sv->lock);
        o.progress = on_progress;
        o.progress_user = sv;
        o.cancel = &sv->cancel;
        prism_image *img = NULL;
        prism_error err = {0};
        /* Only this thread replaces the scene, so it may read it unlocked. */
        prism_status st = prism_render(sv->scene, &o, &img, &err);
        unsigned char *png = NULL;
        size_t png_size = 0;
        if (st == PRISM_OK && encode_png(sv, img, o.compat, &png, &png_size) != 0)
            st = PRISM_ERR_IO;
        prism_image_free(img);
        pthread_mutex_lock(&sv->lock);
        if (gen == sv->generation) {
            if (st == PRISM_OK) {
                free(sv->png);
                sv->png = png, png = NULL;
                sv->png_size = png_size;
                sv->png_generation = gen;
                sv->png_pass = pass;
                sv->pass = pass + 1;
                sv->done = sv->pass >= sv->n_passes;
            } else if (st != PRISM_ERR_INTERRUPTED) {
                prism_error_format(&err, sv->error, sizeof sv->error);
                sv->done = 1;
            }
        }
        pthread_mutex_unlock(&sv->lock);
        free(png);
    }
}

/* ---- HTTP ---------------------------------------------------------------- */

static enum MHD_Result send_bytes(struct MHD_Connection *c, unsigned code, const char *type, const void *data,
                                  size_t size, enum MHD_ResponseMemoryMode mode, const char *disposition)
{
    struct MHD_Response *r = MHD_create_response_from_buffer(size, (void *)data, mode);
    if (!r)
        return MHD_NO;
    MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, type);
    MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
    MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
    if (disposition)
        MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_DISPOSITION, disposition);
    enum MHD_Result ret = MHD_queue_response(c, code, r);
    MHD_destroy_response(r);
    return ret;
}

static enum MHD_Result send_text(struct MHD_Connection *c, unsigned code, const char *text)
{
    return send_bytes(c, code, "text/plain; charset=utf-8", text, strlen(text), MHD_RESPMEM_MUST_COPY, NULL);
}

/* A cJSON tree as the response (deleted here). */
static enum MHD_Result send_json(struct MHD_Connection *c, unsigned code, cJSON *j)
{
    char *text = j ? cJSON_PrintUnformatted(j) : NULL;
    cJSON_Delete(j);
    if (!text)
        return send_text(c, MHD_HTTP_INTERNAL_SERVER_ERROR, "out of memory\n");
    enum MHD_Result r = send_bytes(c, code, "application/json", text, strlen(text), MHD_RESPMEM_MUST_FREE, NULL);
    if (r != MHD_YES)
        free(text);
    return r;
}

static enum MHD_Result send_error_json(struct MHD_Connection *c, unsigned code, const char *msg)
{
    cJSON *j = cJSON_CreateObject();
    if (j)
        cJSON_AddStringToObject(j, "error", msg);
    return send_json(c, code, j);
}

static const char *mime_of(const char *name)
{
    const char *dot = strrchr(name, '.');
    if (dot && !strcmp(dot, ".html"))
        return "text/html; charset=utf-8";
    if (dot && !strcmp(dot, ".js"))
        return "text/javascript; charset=utf-8";
    if (dot && !strcmp(dot, ".css"))
        return "text/css; charset=utf-8";
    return "application/octet-stream";
}

/* An integer query argument in [lo, hi]: 1 found, 0 absent, -1 malformed. */
static int int_arg(struct MHD_Connection *c, const char *name, int lo, int hi, int *out)
{
    const char *v = MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND, name);
    if (!v)
        return 0;
    char *end;
    errno = 0;
    long x = strtol(v, &end, 10);
    if (errno || end == v || *end || x < lo || x > hi)
        return -1;
    *out = (int)x;
    return 1;
}

static cJSON *status_json(server *sv)
{
    cJSON *j = cJSON_CreateObject();
    if (!j)
        return NULL;
    pthread_mutex_lock(&sv->lock);
    cJSON_AddStringToObject(j, "scene", sv->scene_path);
    cJSON_AddNumberToObject(j, "generation", sv->generation);
    cJSON_AddNumberToObject(j, "scene_version", sv->scene_version);
    if (sv->error[0])
        cJSON_AddStringToObject(j, "error", sv->error);
    else
        cJSON_AddNullToObject(j, "error");
    cJSON_AddNumberToObject(j, "pass", sv->pass);
    cJSON_AddNumberToObject(j, "passes", sv->n_passes);
    cJSON_AddNumberToObject(j, "pass_width", sv->pass_w);
    cJSON_AddNumberToObject(j, "pass_height", sv->pass_h);
    cJSON_AddNumberToObject(j, "pass_spp", sv->pass_spp);
    cJSON_AddNumberToObject(j, "progress", sv->tiles_total ? (double)sv->tiles_done / sv->tiles_total : 0);
    cJSON_AddBoolToObject(j, "done", sv->done);
    cJSON_AddNumberToObject(j, "image_generation", sv->png ? (double)sv->png_generation : -1);
    cJSON_AddNumberToObject(j, "image_pass", sv->png ? sv->png_pass : -1);
    if (sv->have_opt) {
        cJSON *o = cJSON_AddObjectToObject(j, "options");
        if (o) {
            cJSON_AddNumberToObject(o, "width", sv->opt.width);
            cJSON_AddNumberToObject(o, "height", sv->opt.height);
            cJSON_AddNumberToObject(o, "spp", sv->opt.spp);
            cJSON_AddNumberToObject(o, "samples", prism_pixel_sample_count(&sv->opt));
            cJSON_AddNumberToObject(o, "depth", sv->opt.max_depth);
            cJSON_AddBoolToObject(o, "compat", sv->opt.compat);
            cJSON_AddBoolToObject(o, "spectral", sv->opt.spectral);
            cJSON_AddBoolToObject(o, "caustics", sv->opt.caustics);
            cJSON_AddNumberToObject(o, "wavelengths", sv->opt.n_wavelengths);
        }
    }
    pthread_mutex_unlock(&sv->lock);
    return j;
}

static enum MHD_Result serve_tree(server *sv, struct MHD_Connection *c)
{
    int x = 0, y = 0, k = 0;
    if (int_arg(c, "x", 0, SERVE_MAX_SIZE - 1, &x) != 1 || int_arg(c, "y", 0, SERVE_MAX_SIZE - 1, &y) != 1 ||
        int_arg(c, "k", 0, SERVE_MAX_SPP - 1, &k) < 0)
        return send_error_json(c, MHD_HTTP_BAD_REQUEST, "tree wants x and y (pixels) and optionally k (sample)");
    pthread_mutex_lock(&sv->lock);
    prism_render_options opt = sv->opt;
    int have = sv->have_opt;
    pthread_mutex_unlock(&sv->lock);
    if (!have)
        return send_error_json(c, MHD_HTTP_CONFLICT, "no scene is loaded");
    if (x >= opt.width || y >= opt.height || k >= prism_pixel_sample_count(&opt))
        return send_error_json(c, MHD_HTTP_BAD_REQUEST, "pixel or sample outside the image");
    pthread_rwlock_rdlock(&sv->scene_lock);
    prism_ray_tree *tree = NULL;
    prism_error err = {0};
    prism_status st = prism_trace_pixel(sv->scene, &opt, x, y, k, &tree, &err);
    pthread_rwlock_unlock(&sv->scene_lock);
    if (st != PRISM_OK) {
        char msg[1200];
        prism_error_format(&err, msg, sizeof msg);
        return send_error_json(c, MHD_HTTP_BAD_REQUEST, msg);
    }
    cJSON *j = ray_tree_json(tree, &opt, x, y, k);
    prism_ray_tree_free(tree);
    return send_json(c, MHD_HTTP_OK, j);
}

/* POST /api/options: the query's values over the current ones. */
static enum MHD_Result set_options(server *sv, struct MHD_Connection *c)
{
    pthread_mutex_lock(&sv->lock);
    inspect_options want = sv->want;
    pthread_mutex_unlock(&sv->lock);
    int bad = 0, v;
    int r;
    if ((r = int_arg(c, "width", 1, SERVE_MAX_SIZE, &v)) > 0)
        want.width = v, want.height = 0;
    bad |= r < 0;
    if ((r = int_arg(c, "height", 1, SERVE_MAX_SIZE, &v)) > 0)
        want.height = v;
    bad |= r < 0;
    if ((r = int_arg(c, "spp", 1, SERVE_MAX_SPP, &v)) > 0)
        want.spp = v;
    bad |= r < 0;
    if ((r = int_arg(c, "depth", 0, 64, &v)) > 0)
        want.depth = v;
    bad |= r < 0;
    if ((r = int_arg(c, "compat", 0, 1, &v)) > 0)
        want.compat = v;
    bad |= r < 0;
    if ((r = int_arg(c, "spectral", 0, 1, &v)) > 0)
        want.spectral = v;
    bad |= r < 0;
    if ((r = int_arg(c, "wavelengths", 1, 64, &v)) > 0)
        want.n_wavelengths = v;
    bad |= r < 0;
    if (bad)
        return send_error_json(c, MHD_HTTP_BAD_REQUEST,
                               "options: width/height 1..4096, spp 1..4096, depth 0..64, compat/spectral 0 or 1, "
                               "wavelengths 1..64");
    pthread_rwlock_rdlock(&sv->scene_lock);
    prism_render_options opt;
    int size_ok = !sv->scene || (want.width && want.height) || options_for(sv->scene, &want, &opt) == 0;
    if (sv->scene && size_ok)
        options_for(sv->scene, &want, &opt);
    pthread_rwlock_unlock(&sv->scene_lock);
    if (!size_ok)
        return send_error_json(c, MHD_HTTP_BAD_REQUEST, "the scene's aspect ratio gives an impossible size");
    pthread_mutex_lock(&sv->lock);
    sv->want = want;
    if (sv->scene) {
        sv->opt = opt;
        sv->generation++;
        sv->pass = 0;
        sv->done = 0;
        atomic_store(&sv->cancel, 1);
        pthread_cond_signal(&sv->wake);
    }
    pthread_mutex_unlock(&sv->lock);
    return send_json(c, MHD_HTTP_OK, status_json(sv));
}

static enum MHD_Result serve_image(server *sv, struct MHD_Connection *c)
{
    pthread_mutex_lock(&sv->lock);
    unsigned char *copy = sv->png ? malloc(sv->png_size) : NULL;
    size_t n = sv->png_size;
    if (copy)
        memcpy(copy, sv->png, n);
    pthread_mutex_unlock(&sv->lock);
    if (!copy)
        return send_text(c, MHD_HTTP_NOT_FOUND, "no image yet\n");
    const char *dl = MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND, "download");
    char disposition[300];
    const char *base = strrchr(sv->scene_path, '/');
    base = base ? base + 1 : sv->scene_path;
    /* The scene's own name, with only harmless characters. */
    size_t j = 0;
    char name[200];
    for (const char *p = base; *p && *p != '.' && j < sizeof name - 1; p++)
        name[j++] = (char)((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') ||
                                   *p == '-' || *p == '_'
                               ? *p
                               : '_');
    name[j] = 0;
    snprintf(disposition, sizeof disposition, "attachment; filename=\"%s.png\"", j ? name : "prism");
    enum MHD_Result r =
        send_bytes(c, MHD_HTTP_OK, "image/png", copy, n, MHD_RESPMEM_MUST_FREE, dl ? disposition : NULL);
    if (r != MHD_YES)
        free(copy);
    return r;
}

static enum MHD_Result serve_scene(server *sv, struct MHD_Connection *c)
{
    pthread_mutex_lock(&sv->lock);
    char *copy = sv->scene_json ? malloc(sv->scene_json_size + 1) : NULL;
    if (copy)
        memcpy(copy, sv->scene_json, sv->scene_json_size + 1);
    size_t n = sv->scene_json_size;
    pthread_mutex_unlock(&sv->lock);
    if (!copy)
        return send_error_json(c, MHD_HTTP_CONFLICT, "no scene is loaded");
    enum MHD_Result r = send_bytes(c, MHD_HTTP_OK, "application/json", copy, n, MHD_RESPMEM_MUST_FREE, NULL);
    if (r != MHD_YES)
        free(copy);
    return r;
}

static enum MHD_Result add_header_size(void *cls, enum MHD_ValueKind kind, const char *key, const char *value)
{
    (void)kind;
    *(size_t *)cls += strlen(key) + (value ? strlen(value) : 0) + 4;
    return MHD_YES;
}

/* URLs are taken as they come, without %-decoding: every name served is
 * plain, so an escaped one can only be an attempt at something else (404). */
static size_t keep_escapes(void *cls, struct MHD_Connection *c, char *s)
{
    (void)cls, (void)c;
    return strlen(s);
}

static int has_body(struct MHD_Connection *c)
{
    const char *len = MHD_lookup_connection_value(c, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_LENGTH);
    const char *te = MHD_lookup_connection_value(c, MHD_HEADER_KIND, MHD_HTTP_HEADER_TRANSFER_ENCODING);
    return te || (len && strcmp(len, "0") != 0);
}

static enum MHD_Result handle(void *cls, struct MHD_Connection *c, const char *url, const char *method,
                              const char *version, const char *upload_data, size_t *upload_data_size, void **con_cls)
{
    (void)version, (void)upload_data, (void)con_cls;
    server *sv = cls;
    /* The page never sends a body: a request with one is malformed here. */
    if (*upload_data_size || has_body(c)) {
        *upload_data_size = 0;
        return send_text(c, MHD_HTTP_BAD_REQUEST, "request bodies are not accepted\n");
    }
    size_t header_bytes = 0;
    MHD_get_connection_values(c, MHD_HEADER_KIND, add_header_size, &header_bytes);
    if (strlen(url) > SERVE_MAX_URL || header_bytes > SERVE_MAX_HEADERS)
        return send_text(c, MHD_HTTP_BAD_REQUEST, "request too large\n");
    int get = !strcmp(method, MHD_HTTP_METHOD_GET) || !strcmp(method, MHD_HTTP_METHOD_HEAD);
    int post = !strcmp(method, MHD_HTTP_METHOD_POST);
    if (!strcmp(url, "/api/options")) {
        if (!post)
            return send_text(c, MHD_HTTP_METHOD_NOT_ALLOWED, "POST only\n");
        return set_options(sv, c);
    }
    if (!get)
        return send_text(c, post ? MHD_HTTP_METHOD_NOT_ALLOWED : MHD_HTTP_BAD_REQUEST, "GET or HEAD only\n");
    if (!strcmp(url, "/api/status"))
        return send_json(c, MHD_HTTP_OK, status_json(sv));
    if (!strcmp(url, "/api/image.png"))
        return serve_image(sv, c);
    if (!strcmp(url, "/api/scene"))
        return serve_scene(sv, c);
    if (!strcmp(url, "/api/tree"))
        return serve_tree(sv, c);
    const char *name = !strcmp(url, "/") ? "index.html" : url[0] == '/' ? url + 1 : NULL;
    for (const web_asset *a = web_assets; name && a->name; a++)
        if (!strcmp(a->name, name))
            return send_bytes(c, MHD_HTTP_OK, mime_of(a->name), a->data, a->size, MHD_RESPMEM_PERSISTENT, NULL);
    for (size_t i = 0; i < N_VENDOR; i++)
        if (!strcmp(vendor_files[i].url, url)) {
            if (!vendor_files[i].data)
                return send_text(c, MHD_HTTP_NOT_FOUND, "three.js is not installed (Debian package libjs-three)\n");
            return send_bytes(c, MHD_HTTP_OK, mime_of(vendor_files[i].file), vendor_files[i].data,
                              vendor_files[i].size, MHD_RESPMEM_PERSISTENT, NULL);
        }
    return send_text(c, MHD_HTTP_NOT_FOUND, "not found\n");
}

/* ---- the command --------------------------------------------------------- */

static void load_vendor_files(void)
{
    for (size_t i = 0; i < N_VENDOR; i++) {
        FILE *fp = fopen(vendor_files[i].file, "rb");
        if (!fp)
            continue;
        fseek(fp, 0, SEEK_END);
        long n = ftell(fp);
        fseek(fp, 0, SEEK_SET);
        char *buf = n > 0 ? malloc((size_t)n) : NULL;
        if (buf && fread(buf, 1, (size_t)n, fp) == (size_t)n) {
            vendor_files[i].data = buf;
            vendor_files[i].size = (size_t)n;
        } else {
            free(buf);
        }
        fclose(fp);
    }
}

static void free_vendor_files(void)
{
    for (size_t i = 0; i < N_VENDOR; i++) {
        free(vendor_files[i].data);
        vendor_files[i].data = NULL;
    }
}

/* A listening socket on addr:port (IPv4 or IPv6 literal); -1 after one line. */
static int listen_on(const char *addr, int port, char *url, size_t url_size)
{
    struct sockaddr_storage ss;
    memset(&ss, 0, sizeof ss);
    socklen_t len;
    struct sockaddr_in *v4 = (struct sockaddr_in *)&ss;
    struct sockaddr_in6 *v6 = (struct sockaddr_in6 *)&ss;
    int family;
    if (inet_pton(AF_INET, addr, &v4->sin_addr) == 1) {
        family = v4->sin_family = AF_INET;
        v4->sin_port = htons((uint16_t)port);
        len = sizeof *v4;
    } else if (inet_pton(AF_INET6, addr, &v6->sin6_addr) == 1) {
        family = v6->sin6_family = AF_INET6;
        v6->sin6_port = htons((uint16_t)port);
        len = sizeof *v6;
    } else {
        cli_error("--listen wants an IPv4 or IPv6 address such as 127.0.0.1 or ::1, not '%s'", addr);
        return -1;
    }
    int fd = socket(family, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) {
        cli_error("cannot create a socket: %s", strerror(errno));
        return -1;
    }
    int one = 1;
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (bind(fd, (struct sockaddr *)&ss, len) != 0 || listen(fd, 64) != 0) {
        cli_error("cannot listen on %s port %d: %s", addr, port, strerror(errno));
        close(fd);
        return -1;
    }
    struct sockaddr_storage got;
    socklen_t glen = sizeof got;
    int actual = port;
    if (getsockname(fd, (struct sockaddr *)&got, &glen) == 0)
        actual = ntohs(family == AF_INET ? ((struct sockaddr_in *)&got)->sin_port
                                         : ((struct sockaddr_in6 *)&got)->sin6_port);
    snprintf(url, url_size, family == AF_INET ? "http://%s:%d/" : "http://[%s]:%d/", addr, actual);
    return fd;
}

static const char serve_details[] =
    "Serves a page at http://127.0.0.1:PORT/ (only this machine can reach it unless\n"
    "--listen names another address) that shows the render refining, and on a click\n"
    "the pixel's ray tree in 3D and as a table. It renders again when SCENE changes\n"
    "on disk; a parse error is shown in the page. Port 0 picks a free port; the URL\n"
    "is printed on standard error. Ctrl-C stops the server (exit status 130).\n";

int cmd_serve(int argc, char **argv)
{
    inspect_options io;
    inspect_options_default(&io);
    int port = 8000;
    const char *listen_addr = "127.0.0.1";
    const cli_option options[] = {
        INSPECT_RENDER_OPTIONS(io),
        CLI_INT("port", 'p', "N", &port, 0, 65535, "TCP port (default 8000; 0: any free port)"),
        CLI_STRING("listen", 0, "ADDR", &listen_addr, "address to listen on (default 127.0.0.1, this machine only)"),
        CLI_END,
    };
    const cli_command cmd = {"serve", "SCENE", "Serves the inspector's page: the render and any pixel's ray tree in 3D.",
                             serve_details, options, 1, 1};
    int first;
    int status = cli_parse(&cmd, argc, argv, &first);
    if (status != CLI_CONTINUE)
        return status;
    if (io.width > SERVE_MAX_SIZE || io.height > SERVE_MAX_SIZE || io.spp > SERVE_MAX_SPP)
        return cli_usage_error(&cmd, "serve renders at most %dx%d pixels and %d spp", SERVE_MAX_SIZE, SERVE_MAX_SIZE,
                               SERVE_MAX_SPP);
    char why[512];
    if (mhd_runtime_load(why, sizeof why) != 0) {
        cli_error("%s", why);
        return CLI_EXIT_FAILURE;
    }

    server *sv = calloc(1, sizeof *sv);
    if (!sv) {
        cli_error("out of memory");
        return CLI_EXIT_FAILURE;
    }
    sv->scene_path = argv[first];
    sv->want = io;
    /* A scene that does not load now is a usage error, as for render; later
     * edits that break it are shown in the page instead. */
    prism_error err = {0};
    prism_scene *probe = NULL;
    prism_status st = inspect_load_scene(sv->scene_path, &io, &probe, &err);
    prism_scene_free(probe);
    if (st != PRISM_OK) {
        cli_report(&err);
        free(sv);
        return cli_exit_status(st, 0);
    }
    char url[128];
    int fd = listen_on(listen_addr, port, url, sizeof url);
    if (fd < 0) {
        free(sv);
        return CLI_EXIT_USAGE;
    }
    snprintf(sv->tmpdir, sizeof sv->tmpdir, "/tmp/prism-serve-XXXXXX");
    if (!mkdtemp(sv->tmpdir)) {
        cli_error("cannot create a temporary directory: %s", strerror(errno));
        close(fd);
        free(sv);
        return CLI_EXIT_FAILURE;
    }
    load_vendor_files();
    pthread_mutex_init(&sv->lock, NULL);
    pthread_cond_init(&sv->wake, NULL);
    pthread_rwlock_init(&sv->scene_lock, NULL);
    sv->file_changed = 1; /* the first load */

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    struct MHD_Daemon *d = MHD_start_daemon(
        MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_AUTO, 0, NULL, NULL, handle, sv, MHD_OPTION_LISTEN_SOCKET, fd,
        MHD_OPTION_THREAD_POOL_SIZE, 4, MHD_OPTION_CONNECTION_LIMIT, SERVE_MAX_CONNECTIONS,
        MHD_OPTION_CONNECTION_TIMEOUT, 30, MHD_OPTION_CONNECTION_MEMORY_LIMIT, SERVE_CONNECTION_MEMORY, MHD_OPTION_STRICT_FOR_CLIENT, 1,
        MHD_OPTION_UNESCAPE_CALLBACK, keep_escapes, NULL, MHD_OPTION_END);
    pthread_t render_thread, watch_thread;
    int threads_ok = d && pthread_create(&render_thread, NULL, render_loop, sv) == 0;
    int watcher_ok = threads_ok && pthread_create(&watch_thread, NULL, watcher, sv) == 0;
    int rc;
    if (!d || !threads_ok || !watcher_ok) {
        cli_error("cannot start the HTTP server on %s", url);
        rc = CLI_EXIT_FAILURE;
        g_stop = 1;
    } else {
        fprintf(stderr, "prism: serving %s at %s (Ctrl-C stops)\n", sv->scene_path, url);
        fflush(stderr);
        while (!g_stop) {
            struct timespec ts = {0, 50000000L};
            nanosleep(&ts, NULL);
        }
        rc = CLI_EXIT_INTERRUPTED;
    }
    pthread_mutex_lock(&sv->lock);
    sv->stop = 1;
    atomic_store(&sv->cancel, 1);
    pthread_cond_broadcast(&sv->wake);
    pthread_mutex_unlock(&sv->lock);
    if (threads_ok)
        pthread_join(render_thread, NULL);
    if (watcher_ok)
        pthread_join(watch_thread, NULL);
    if (d)
        MHD_stop_daemon(d); /* closes the listening socket */
    else
        close(fd);
    rmdir(sv->tmpdir);
    free_vendor_files();
    prism_scene_free(sv->scene);
    free(sv->png);
    free(sv->scene_json);
    pthread_rwlock_destroy(&sv->scene_lock);
    pthread_cond_destroy(&sv->wake);
    pthread_mutex_destroy(&sv->lock);
    free(sv);
    return rc;
}
