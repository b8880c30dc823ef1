/* scene_load.c - the public scene loaders of prism.h: prism_scene_load
 * dispatches on the extension (.ray -> ray_parser.c; .ply/.obj -> a mesh
 * framed by a default camera, lights and floor), and prism_scene_set_cubemap
 * finds the six faces of an environment cube map from any one of them.
 * prism_scene_aspect lives with the renderer (render/render.c). */
#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>

#include "ray_parser.h"
#include "scene.h"
#include "texture.h"

static bool has_ext(const char *path, const char *ext)
{
    size_t n = strlen(path), e = strlen(ext);
    return n >= e && strcasecmp(path + n - e, ext) == 0;
}

/* A scene for viewing one mesh: the mesh (grey, slightly glossy) in front
 * of a camera on +z looking down -z with +y up, whose 40-degree vertical
 * field of view holds the bounding sphere; a point light above-left of the
 * camera, a weaker directional fill from the upper right, some ambient light,
 * and an infinite floor plane just below the mesh. */
static prism_status mesh_scene(const char *path, scene **out, prism_error *err)
{
    mesh *me = NULL;
    double t0 = scene_clock();
    prism_status st = prism_mesh_load(path, &me, err);
    if (st != PRISM_OK)
        return st;
    if (me->n_triangles == 0 || me->n_vertices == 0) {
        mesh_free(me);
        return prism_set_error(err, PRISM_ERR_PARSE, path, 0, 0, "expected a mesh with triangles, found none");
    }
    /* Scanned meshes rarely carry normals; smooth ones read better than facets. */
    if (!me->normals && mesh_generate_normals(me) != 0) {
        mesh_free(me);
        return prism_set_error(err, PRISM_ERR_NOMEM, path, 0, 0, "out of memory");
    }
    vec3 lo = v3(INFINITY, INFINITY, INFINITY), hi = v3(-INFINITY, -INFINITY, -INFINITY);
    for (size_t i = 0; i < me->n_vertices; i++) {
        const float *p = me->positions + 3 * i;
        vec3 v = v3(p[0], p[1], p[2]);
        lo = v3_min(lo, v);
        hi = v3_max(hi, v);
    }
    vec3 c = v3_scale(v3_add(lo, hi), 0.5);
    double r = 0.5 * v3_length(v3_sub(hi, lo));
    if (!(r > 0) || !isfinite(r))
        r = 1;
    scene *s = scene_create();
    if (!s) {
        mesh_free(me);
        return prism_set_error(err, PRISM_ERR_NOMEM, path, 0, 0, "out of memory");
    }
    if ((st = scene_take_mesh_memory(s, me, path, err)) != PRISM_OK) {
        mesh_free(me);
        scene_free(s);
        return st;
    }
    const double fov = 40;
    /* Distance at which the bounding sphere fills the vertical field of view, plus 10%. */
    double dist = 1.1 * r / sin(0.5 * fov * M_PI / 180);
    s->camera.position = v3(c.x, c.y, c.z + dist);
    s->camera.look = v3(0, 0, -1);
    s->camera.up = v3(0, 1, 0);
    s->camera.fov_deg = fov;
    s->camera.aspect = 4.0 / 3.0;
    s->ambient = rgb_gray(0.15);
    s->background = rgb_gray(0.05);

    light key = {0};
    key.kind = LIGHT_POINT;
    key.position = v3(c.x - 0.6 * dist, c.y + 0.8 * dist, c.z + dist);
    key.color = rgb_gray(0.9);
    key.atten_const = 1; /* no falloff: the mesh's units are unknown */
    light fill = {0};
    fill.kind = LIGHT_DIRECTIONAL;
    fill.direction = v3_normalize(v3(-0.5, -0.6, -0.6));
    fill.color = rgb_gray(0.3);

    material grey = material_default();
    grey.color[MAT_KD] = rgb_gray(0.7);
    grey.color[MAT_KA] = rgb_gray(0.7);
    grey.color[MAT_KS] = rgb_gray(0.2);
    grey.scalar[MAT_SHININESS] = 32;
    /* Schlick from R0 = kr, like polished plastic; the physical model is
     * also two-sided (the course's back-face rule is the course model's),
     * so meshes from the web with mixed winding show no holes. */
    grey.color[MAT_KR] = rgb_gray(0.04);
    grey.model = SHADING_PHYSICAL;
    grey.fresnel = FRESNEL_SCHLICK;
    material floor = material_default();
    floor.color[MAT_KD] = rgb_gray(0.5);
    floor.color[MAT_KA] = rgb_gray(0.5);

    bool ok = scene_add_light(s, &key) >= 0 && scene_add_light(s, &fill) >= 0;
    int m_grey = scene_add_material(s, &grey), m_floor = scene_add_material(s, &floor);
    int mi = scene_add_mesh(s, me);
    if (mi < 0)
        mesh_free(me);
    ok = ok && m_grey >= 0 && m_floor >= 0 && mi >= 0;

    object o = {0};
    o.kind = OBJ_MESH;
    o.xf = xf_identity();
    o.material = (uint32_t)m_grey;
    o.mesh = (uint32_t)mi;
    ok = ok && scene_add_object(s, &o) >= 0;

    /* The plane z = 0 turned to y = 0 (normal +z -> +y), 1% of the size below the mesh. */
    object pl = {0};
    pl.kind = OBJ_PLANE;
    pl.material = (uint32_t)m_floor;
    transform rot = xf_rotate(v3(1, 0, 0), -M_PI / 2), mov = xf_translate(v3(0, lo.y - 0.01 * r, 0));
    pl.xf = xf_compose(&mov, &rot);
    ok = ok && scene_add_object(s, &pl) >= 0;
    if (!ok) {
        scene_free(s);
        return prism_set_error(err, PRISM_ERR_NOMEM, path, 0, 0, "out of memory");
    }
    s->timings.meshes = scene_clock() - t0;
    *out = s;
    return PRISM_OK;
}

void prism_scene_get_timings(const prism_scene *s, prism_scene_timings *out)
{
    if (!out)
        return;
    if (s)
        *out = s->timings;
    else
        memset(out, 0, sizeof *out);
}

prism_status prism_scene_load(const char *path, prism_scene **out, prism_error *err)
{
    if (!out)
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, NULL, 0, 0, "prism_scene_load: out is NULL");
    *out = NULL;
    if (!path || !path[0])
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, NULL, 0, 0, "prism_scene_load: no path given");
    scene *s = NULL;
    prism_status st;
    if (has_ext(path, ".ply") || has_ext(path, ".obj"))
        st = mesh_scene(path, &s, err);
    else /* .ray, and anything else: the header check says if it is not a scene */
        st = ray_parse_file(path, &s, err);
    if (st != PRISM_OK)
        return st;
    st = scene_prepare(s, err);
    if (st != PRISM_OK) {
        scene_free(s);
        return st;
    }
    *out = s;
    return PRISM_OK;
}

prism_status prism_scene_load_ray_text(const char *text, size_t len, const char *name, const char *base_dir,
                                       prism_scene **out, prism_error *err)
{
    if (!out)
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, NULL, 0, 0, "prism_scene_load_ray_text: out is NULL");
    *out = NULL;
    scene *s = NULL;
    prism_status st = ray_parse_buffer(text, len, name ? name : "<text>", base_dir ? base_dir : "", &s, err);
    if (st == PRISM_OK && (st = scene_prepare(s, err)) != PRISM_OK) {
        scene_free(s);
        s = NULL;
    }
    *out = s;
    return st;
}

/* ---- cube maps ---- */

/* Writes into out the name with the sign word and axis letter at [at, at+len)
 * replaced for face f (0..5 = +x -x +y -y +z -z), keeping the style (long or
 * short word, case) of the original. */
static bool face_name(const char *path, size_t at, size_t word_len, bool long_word, size_t axis_at, int f, char *out,
                      size_t size)
{
    static const char *const words[2][2] = {{"pos", "neg"}, {"positive", "negative"}};
    const char *w = words[long_word][f & 1];
    bool upper_first = isupper((unsigned char)path[at]) != 0;
    bool upper_all = upper_first && isupper((unsigned char)path[at + 1]);
    char word[16];
    size_t n = strlen(w);
    for (size_t i = 0; i < n; i++)
        word[i] = (char)((upper_all || (i == 0 && upper_first)) ? toupper((unsigned char)w[i]) : w[i]);
    word[n] = '\0';
    char axis = "xyz"[f / 2];
    if (isupper((unsigned char)path[axis_at]))
        axis = (char)toupper((unsigned char)axis);
    int k = snprintf(out, size, "%.*s%s%.*s%c%s", (int)at, path, word, (int)(axis_at - at - word_len),
                     path + at + word_len, axis, path + axis_at + 1);
    return k >= 0 && (size_t)k < size;
}

prism_status prism_scene_set_cubemap(prism_scene *s, const char *face_path, prism_error *err)
{
    if (!s || !face_path)
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, NULL, 0, 0, "prism_scene_set_cubemap: NULL argument");
    /* The last pos/neg/positive/negative in the file name (not the
     * directories) followed by an optional '_' or '-' and x, y or z. */
    const char *slash = strrchr(face_path, '/');
    size_t base = slash ? (size_t)(slash - face_path) + 1 : 0, n = strlen(face_path);
    size_t best_at = 0, best_len = 0, best_axis = 0;
    bool found = false, best_long = false;
    for (size_t i = base; i < n; i++) {
        for (int lw = 1; lw >= 0; lw--) {
            const char *cands[2] = {lw ? "positive" : "pos", lw ? "negative" : "neg"};
            for (int c = 0; c < 2; c++) {
                size_t wl = strlen(cands[c]);
                if (i + wl >= n || strncasecmp(face_path + i, cands[c], wl) != 0)
                    continue;
                size_t j = i + wl;
                if (face_path[j] == '_' || face_path[j] == '-')
                    j++;
                if (j < n && strchr("xyzXYZ", face_path[j]) && face_path[j] &&
                    (j + 1 >= n || !isalpha((unsigned char)face_path[j + 1]))) {
                    if (!found || i >= best_at) {
                        found = true;
                        best_at = i, best_len = wl, best_axis = j, best_long = lw;
                    }
                    goto next_i; /* the long word wins over its prefix */
                }
            }
        }
    next_i:;
    }
    if (!found)
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, face_path, 0, 0,
                               "expected a cube map face name containing pos/neg/positive/negative and x, y or z "
                               "(e.g. autumn_positive_x.png), found none");
    int ids[6];
    texture_cache cache;
    texture_cache_init(&cache);
    for (int f = 0; f < 6; f++) {
        char path[4096];
        if (!face_name(face_path, best_at, best_len, best_long, best_axis, f, path, sizeof path)) {
            texture_cache_free(&cache);
            return prism_set_error(err, PRISM_ERR_RANGE, face_path, 0, 0, "cube map path too long");
        }
        ids[f] = texture_cache_load(&cache, s, path, err);
        if (ids[f] < 0) {
            texture_cache_free(&cache);
            return err ? err->code : PRISM_ERR_IO;
        }
    }
    texture_cache_free(&cache);
    for (int f = 0; f < 6; f++)
        s->cubemap[f] = ids[f];
    s->has_cubemap = true;
    return PRISM_OK;
}
