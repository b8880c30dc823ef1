/* ray_parser_mesh.c - `trimesh`/`polymesh` of the .ray format: the point,
 * face, normal, texcoord and per-vertex material lists (or a PLY/OBJ `file`),
 * checked at the closing brace, fan-triangulated with degenerate triangles
 * dropped, and the course's `gennormals` vertex normals. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ray_parser_private.h"
#include "mesh_build_ahead.h"

typedef struct {
    double *pts;          /* 3 per point */
    size_t n_pts, cap_pts;
    uint32_t *idx;        /* face indices, all faces back to back */
    size_t *idx_at;       /* byte offset of each index token, for deferred range errors */
    size_t n_idx, cap_idx, cap_idx_at;
    uint32_t *face_len;   /* vertices of each face */
    size_t n_faces, cap_faces;
    double *normals;      /* 3 per entry */
    size_t n_normals, cap_normals;
    double *uvs;          /* 2 per entry */
    size_t n_uvs, cap_uvs;
    mat_block *vmats;
    size_t n_vmats, cap_vmats;
    bool gennormals;
    bool seen[6];         /* points faces normals texcoords materials file */
    ray_token at[6];      /* where each list was given */
    mesh *file_mesh;
} trimesh_data;

enum { TM_POINTS, TM_FACES, TM_NORMALS, TM_TEXCOORDS, TM_MATERIALS, TM_FILE };

static void trimesh_data_free(trimesh_data *d)
{
    free(d->pts);
    free(d->idx);
    free(d->idx_at);
    free(d->face_len);
    free(d->normals);
    free(d->uvs);
    free(d->vmats);
    mesh_free(d->file_mesh);
}

/* Room for one more element of size elem in *arr (counted in entries). */
static bool reserve(parser *p, void **arr, size_t n, size_t *cap, size_t elem)
{
    if (n < *cap)
        return true;
    size_t ncap = *cap ? 2 * *cap : 64;
    if (ncap > SIZE_MAX / elem)
        return rp_nomem(p);
    void *a = realloc(*arr, ncap * elem);
    if (!a)
        return rp_nomem(p);
    *arr = a;
    *cap = ncap;
    return true;
}

static bool list_too_long(parser *p, const char *what)
{
    return rp_error_at(p, PRISM_ERR_RANGE, p->tok.line, p->tok.col, "expected at most %u %s, found more",
                    (unsigned)RAY_MAX_LIST, what);
}

/* p->tok as the ',' just before the lexer, where a run stopped. */
static void run_stopped(parser *p)
{
    size_t at = p->lx.pos - 1;
    p->tok.start = p->lx.src + at;
    p->tok.offset = at;
    p->tok.line = p->lx.line;
    p->tok.col = (int)(at - p->lx.line_start) + 1;
}

/* Called just after a ',' token (p->tok): the items that follow as
 * ", (item)" with only blanks around, each read whole by fast (from just
 * after its '(' to just past its ')'; false, with nothing kept, for an item
 * it does not take), are read straight from the source. Stops with p->tok
 * the ',' before the first item fast did not take, or the token after the
 * last item when no ',' follows it. False only when the parser failed. */
static bool fast_run(parser *p, trimesh_data *d, bool (*fast)(parser *, trimesh_data *))
{
    for (;;) {
        ray_lexer saved = p->lx;
        if (!ray_lexer_take(&p->lx, '(') || !fast(p, d)) {
            if (rp_failed(p))
                return false;
            p->lx = saved;
            return true;
        }
        if (!ray_lexer_take(&p->lx, ','))
            return rp_next(p);
        run_stopped(p);
    }
}

/* '(' item, item, ... ')' calling item(p, d) for each, and run (if not
 * NULL: the items that follow read straight from the source, as fast_run
 * leaves p->tok) after each ','. */
static bool list(parser *p, trimesh_data *d, bool (*item)(parser *, trimesh_data *),
                 bool (*run)(parser *, trimesh_data *), const char *what)
{
    char buf[96];
    snprintf(buf, sizeof buf, "'(' starting the list of %s", what);
    if (!rp_expect(p, RAY_TOK_LPAREN, buf))
        return false;
    if (rp_accept(p, RAY_TOK_RPAREN))
        return true;
    for (;;) {
        if (!item(p, d))
            return false;
        if (run && p->tok.kind == RAY_TOK_COMMA && !rp_failed(p) && !run(p, d))
            return false;
        if (rp_accept(p, RAY_TOK_COMMA))
            continue;
        if (p->tok.kind == RAY_TOK_RPAREN)
            return rp_next(p);
        return rp_expected(p, "',' or ')'");
    }
}

/* Mesh values are stored in float and multiplied pairwise by the triangle
 * test: the same cap as the PLY and OBJ loaders (ply.c, MESH_MAX_COORD). */
static bool float_range(parser *p, const ray_token *at, const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (fabs(v[i]) > 1e12)
            return rp_error_at(p, PRISM_ERR_RANGE, at->line, at->col,
                            "expected mesh values of magnitude at most 1e12, found %g", v[i]);
    return true;
}

/* One tuple of `arity` numbers appended to a growing list of doubles. */
static bool tuple_item(parser *p, double **arr, size_t *n, size_t *cap, int arity, const char *list,
                       const char *what)
{
    if (*n >= RAY_MAX_LIST)
        return list_too_long(p, list);
    if (!reserve(p, (void **)arr, *n, cap, (size_t)arity * sizeof(double)))
        return false;
    ray_token at = p->tok;
    double *v = *arr + (size_t)arity * *n;
    if (!rp_tuple(p, v, arity, what) || !float_range(p, &at, v, arity))
        return false;
    (*n)++;
    return true;
}

/* fast_run for a list of plain tuples: ray_lexer_tuples reads the run
 * straight into the list, in steps of the room reserve makes (at most
 * RAY_MAX_LIST tuples in all); then p->tok as fast_run leaves it: the ','
 * before the first tuple not taken, or the token after the last one. */
static bool tuple_run(parser *p, double **arr, size_t *n, size_t *cap, int arity)
{
    bool ended = false;
    while (*n < RAY_MAX_LIST) {
        if (!reserve(p, (void **)arr, *n, cap, (size_t)arity * sizeof(double)))
            return false;
        size_t room = (*cap < RAY_MAX_LIST ? *cap : RAY_MAX_LIST) - *n;
        size_t k = ray_lexer_tuples(&p->lx, *arr + (size_t)arity * *n, NULL, room, arity, 1e12, false, &ended);
        *n += k;
        if (ended)
            return rp_next(p);
        if (k < room)
            break;
    }
    run_stopped(p);
    return true;
}

static bool fast_point(parser *p, trimesh_data *d) { return tuple_run(p, &d->pts, &d->n_pts, &d->cap_pts, 3); }
static bool fast_normal(parser *p, trimesh_data *d)
{
    return tuple_run(p, &d->normals, &d->n_normals, &d->cap_normals, 3);
}
static bool fast_uv(parser *p, trimesh_data *d) { return tuple_run(p, &d->uvs, &d->n_uvs, &d->cap_uvs, 2); }

static bool point_item(parser *p, trimesh_data *d)
{
    return tuple_item(p, &d->pts, &d->n_pts, &d->cap_pts, 3, "points", "a point (x,y,z)");
}

static bool normal_item(parser *p, trimesh_data *d)
{
    return tuple_item(p, &d->normals, &d->n_normals, &d->cap_normals, 3, "normals", "a normal (x,y,z)");
}

static bool uv_item(parser *p, trimesh_data *d)
{
    return tuple_item(p, &d->uvs, &d->n_uvs, &d->cap_uvs, 2, "texture coordinates", "texture coordinates (u,v)");
}

static bool material_item(parser *p, trimesh_data *d)
{
    if (d->n_vmats >= RAY_MAX_LIST)
        return list_too_long(p, "materials");
    if (!reserve(p, (void **)&d->vmats, d->n_vmats, &d->cap_vmats, sizeof(mat_block)))
        return false;
    /* Parsed against the scope's default; re-resolved against the mesh's
     * material at the closing brace. */
    if (!rp_material_expr(p, &p->defmat, &d->vmats[d->n_vmats]))
        return false;
    d->n_vmats++;
    return true;
}

/* A face of 3 to 16 plain indices read straight from the source, the lexer
 * just after its '(': true with the lexer past its ')'; false for anything
 * the general path must see (and report), the lexer then to be put back
 * (the parser's error set only when memory failed). */
static bool fast_face_indices(parser *p, trimesh_data *d)
{
    enum { MAX_FAST = 16 };
    double v[MAX_FAST];
    size_t at[MAX_FAST];
    if (d->n_faces >= RAY_MAX_LIST)
        return false;
    size_t k = ray_lexer_number_list(&p->lx, v, at, MAX_FAST);
    bool ok = k >= 3 && d->n_idx + k <= (size_t)RAY_MAX_LIST * 4;
    for (size_t i = 0; ok && i < k; i++)
        ok = v[i] >= 0 && v[i] == floor(v[i]) && v[i] < (double)UINT32_MAX;
    if (ok) {
        while (ok && d->n_idx + k > d->cap_idx)
            ok = reserve(p, (void **)&d->idx, d->cap_idx, &d->cap_idx, sizeof(uint32_t));
        while (ok && d->n_idx + k > d->cap_idx_at)
            ok = reserve(p, (void **)&d->idx_at, d->cap_idx_at, &d->cap_idx_at, sizeof(size_t));
        ok = ok && reserve(p, (void **)&d->face_len, d->n_faces, &d->cap_faces, sizeof(uint32_t));
    }
    if (!ok)
        return false;
    for (size_t i = 0; i < k; i++) {
        d->idx[d->n_idx] = (uint32_t)v[i];
        d->idx_at[d->n_idx] = at[i];
        d->n_idx++;
    }
    d->face_len[d->n_faces++] = (uint32_t)k;
    return true;
}

/* The faces after a ',': runs of triangles read by ray_lexer_tuples (whole
 * indices with their offsets, 64 at a time into the lists' room), then
 * fast_run with fast_face_indices for the rest (a face of more vertices,
 * or anything the general path must see). */
static bool face_run(parser *p, trimesh_data *d)
{
    enum { CHUNK = 64 };
    double v[3 * CHUNK];
    size_t at[3 * CHUNK];
    for (;;) {
        size_t room = CHUNK;
        if (room > RAY_MAX_LIST - d->n_faces)
            room = RAY_MAX_LIST - d->n_faces;
        if (room > ((size_t)RAY_MAX_LIST * 4 - d->n_idx) / 3)
            room = ((size_t)RAY_MAX_LIST * 4 - d->n_idx) / 3;
        bool ok = room > 0;
        while (ok && d->n_idx + 3 * room > d->cap_idx)
            ok = reserve(p, (void **)&d->idx, d->cap_idx, &d->cap_idx, sizeof(uint32_t));
        while (ok && d->n_idx + 3 * room > d->cap_idx_at)
            ok = reserve(p, (void **)&d->idx_at, d->cap_idx_at, &d->cap_idx_at, sizeof(size_t));
        while (ok && d->n_faces + room > d->cap_faces)
            ok = reserve(p, (void **)&d->face_len, d->cap_faces, &d->cap_faces, sizeof(uint32_t));
        if (!ok) {
            if (rp_failed(p))
                return false;
            break;
        }
        bool ended = false;
        size_t k = ray_lexer_tuples(&p->lx, v, at, room, 3, (double)UINT32_MAX, true, &ended);
        for (size_t i = 0; i < 3 * k; i++)
            d->idx[d->n_idx + i] = (uint32_t)v[i], d->idx_at[d->n_idx + i] = at[i];
        for (size_t f = 0; f < k; f++)
            d->face_len[d->n_faces + f] = 3;
        d->n_idx += 3 * k, d->n_faces += k;
        if (ended)
            return rp_next(p);
        if (k < room)
            break;
    }
    run_stopped(p);
    return fast_run(p, d, fast_face_indices);
}

/* fast_face_indices at a face's '(' token, then the token after its ')';
 * false, with nothing consumed, for anything the general path must see;
 * true also when memory or that token failed (the parser's error is set). */
static bool fast_face(parser *p, trimesh_data *d)
{
    ray_lexer saved = p->lx;
    if (!fast_face_indices(p, d)) {
        if (!rp_failed(p))
            p->lx = saved;
        return rp_failed(p);
    }
    rp_next(p);
    return true;
}

/* ( i, j, k [, l ...] ): indices are checked against the points at '}'. */
static bool face_item(parser *p, trimesh_data *d)
{
    if (d->n_faces >= RAY_MAX_LIST)
        return list_too_long(p, "faces");
    ray_token open = p->tok;
    if (open.kind == RAY_TOK_LPAREN && !rp_failed(p) && fast_face(p, d))
        return !rp_failed(p);
    if (!rp_expect(p, RAY_TOK_LPAREN, "'(' starting a face (i,j,k,...)"))
        return false;
    uint32_t count = 0;
    for (;;) {
        ray_token at = p->tok;
        double x;
        if (!rp_number(p, &x, "a vertex index"))
            return false;
        if (x < 0)
            return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected a vertex index >= 0, found %.*s",
                            (int)at.len, at.start);
        if (x != floor(x) || x >= (double)UINT32_MAX)
            return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected an integer vertex index, found %.*s",
                            (int)at.len, at.start);
        if (count >= RAY_MAX_POLYGON)
            return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected at most %u vertices in a face, found more",
                            (unsigned)RAY_MAX_POLYGON);
        if (d->n_idx >= (size_t)RAY_MAX_LIST * 4)
            return list_too_long(p, "face indices");
        if (!reserve(p, (void **)&d->idx, d->n_idx, &d->cap_idx, sizeof(uint32_t)) ||
            !reserve(p, (void **)&d->idx_at, d->n_idx, &d->cap_idx_at, sizeof(size_t)))
            return false;
        d->idx[d->n_idx] = (uint32_t)x;
        d->idx_at[d->n_idx] = at.offset;
        d->n_idx++;
        count++;
        if (rp_accept(p, RAY_TOK_COMMA))
            continue;
        if (p->tok.kind == RAY_TOK_RPAREN)
            break;
        return rp_expected(p, "',' or ')'");
    }
    if (!rp_next(p))
        return false;
    if (count < 3)
        return rp_error_at(p, PRISM_ERR_PARSE, open.line, open.col, "expected at least 3 vertex indices in a face, found %u",
                        (unsigned)count);
    if (!reserve(p, (void **)&d->face_len, d->n_faces, &d->cap_faces, sizeof(uint32_t)))
        return false;
    d->face_len[d->n_faces++] = count;
    return true;
}

static bool count_matches(parser *p, const trimesh_data *d, int which, size_t n, size_t want, const char *what)
{
    if (!d->seen[which] || n == want)
        return true;
    return rp_error_at(p, PRISM_ERR_PARSE, d->at[which].line, d->at[which].col,
                    "expected %zu %s (one per point), found %zu", want, what, n);
}

/* Vertex normals as the course computes them for `gennormals`: the MEAN of
 * the unit normals of the adjacent faces, left unnormalized. Its length
 * (1 on flat ground, less where the surface bends) weights the vertex in
 * the barycentric interpolation, which normalizes only at the hit; storing
 * unit normals instead turns highlights and reflections by a degree or two
 * (polymesh/dragon2: 35.2 -> 61.2 dB). Returns false on out of memory. */
static bool course_vertex_normals(mesh *me)
{
    size_t nv = me->n_vertices ? me->n_vertices : 1;
    float *n = calloc(nv * 3, sizeof(float));
    double *acc = calloc(nv * 3, sizeof(double));
    uint32_t *faces = calloc(nv, sizeof(uint32_t));
    if (!n || !acc || !faces) {
        free(n);
        free(acc);
        free(faces);
        return false;
    }
    for (size_t t = 0; t < me->n_triangles; t++) {
        const uint32_t *ix = me->indices + 3 * t;
        const float *a = me->positions + 3 * ix[0], *b = me->positions + 3 * ix[1], *c = me->positions + 3 * ix[2];
        vec3 fn = v3_normalize(v3_cross(v3(b[0] - a[0], b[1] - a[1], b[2] - a[2]),
                                        v3(c[0] - a[0], c[1] - a[1], c[2] - a[2])));
        for (int k = 0; k < 3; k++) {
            acc[3 * ix[k]] += fn.x;
            acc[3 * ix[k] + 1] += fn.y;
            acc[3 * ix[k] + 2] += fn.z;
            faces[ix[k]]++;
        }
    }
    for (size_t v = 0; v < me->n_vertices; v++)
        for (int k = 0; k < 3; k++)
            n[3 * v + k] = faces[v] ? (float)(acc[3 * v + k] / faces[v]) : 0.0f;
    free(acc);
    free(faces);
    free(me->normals);
    me->normals = n;
    return true;
}

/* The lists given in the block agree with its points, and every face
 * index names one of them. */
static bool lists_agree(parser *p, const trimesh_data *d, size_t nv)
{
    if (!count_matches(p, d, TM_NORMALS, d->n_normals, nv, "normals") ||
        !count_matches(p, d, TM_TEXCOORDS, d->n_uvs, nv, "texture coordinates") ||
        !count_matches(p, d, TM_MATERIALS, d->n_vmats, nv, "materials"))
        return false;
    for (size_t i = 0; i < d->n_idx; i++) {
        if (d->idx[i] >= nv) {
            int line, col;
            ray_lexer_position(&p->lx, d->idx_at[i], &line, &col);
            return rp_error_at(p, PRISM_ERR_RANGE, line, col,
                               "expected a vertex index below %zu (the number of points), found %u", nv,
                               (unsigned)d->idx[i]);
        }
    }
    return true;
}

/* A triangle that draws nothing: a repeated vertex, or zero area at the
 * float positions the mesh stores. */
static bool degenerate(const float *pos, uint32_t a, uint32_t b, uint32_t c)
{
    if (a == b || b == c || a == c)
        return true;
    const float *pa = pos + 3 * a, *pb = pos + 3 * b, *pc = pos + 3 * c;
    double e1[3] = {pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]};
    double e2[3] = {pc[0] - pa[0], pc[1] - pa[1], pc[2] - pa[2]};
    double cx = e1[1] * e2[2] - e1[2] * e2[1], cy = e1[2] * e2[0] - e1[0] * e2[2], cz = e1[0] * e2[1] - e1[1] * e2[0];
    return cx == 0 && cy == 0 && cz == 0;
}

/* Fan triangulation from each face's first vertex into tri (room for every
 * fan triangle), degenerate triangles dropped; returns how many remain. */
static size_t fan_triangles(const trimesh_data *d, const float *pos, uint32_t *tri)
{
    size_t nt = 0, k = 0;
    for (size_t f = 0; f < d->n_faces; f++) {
        const uint32_t *fi = d->idx + k;
        for (uint32_t j = 1; j + 1 < d->face_len[f]; j++) {
            uint32_t a = fi[0], b = fi[j], c = fi[j + 1];
            if (degenerate(pos, a, b, c))
                continue;
            tri[3 * nt] = a, tri[3 * nt + 1] = b, tri[3 * nt + 2] = c;
            nt++;
        }
        k += d->face_len[f];
    }
    return nt;
}

/* n doubles as a new float array (NULL when out of memory). */
static float *floats_of(const double *v, size_t n)
{
    float *f = malloc((n ? n : 1) * sizeof(float));
    if (f)
        for (size_t i = 0; i < n; i++)
            f[i] = (float)v[i];
    return f;
}

/* The mesh of the block's own lists: positions and triangles, and the
 * normals and texture coordinates when given. NULL when out of memory. */
static mesh *mesh_of_lists(const trimesh_data *d)
{
    size_t nv = d->n_pts, n_fan = 0;
    for (size_t f = 0; f < d->n_faces; f++)
        n_fan += d->face_len[f] - 2;
    float *pos = floats_of(d->pts, 3 * nv);
    uint32_t *tri = malloc((n_fan ? n_fan : 1) * 3 * sizeof(uint32_t));
    mesh *me = NULL;
    if (pos && tri) {
        size_t nt = fan_triangles(d, pos, tri);
        if ((me = mesh_create(nv, nt)) != NULL) {
            memcpy(me->positions, pos, nv * 3 * sizeof(float));
            memcpy(me->indices, tri, nt * 3 * sizeof(uint32_t));
        }
    }
    free(pos);
    free(tri);
    if (me && nv && ((d->seen[TM_NORMALS] && !(me->normals = floats_of(d->normals, 3 * nv))) ||
                     (d->seen[TM_TEXCOORDS] && !(me->uvs = floats_of(d->uvs, 2 * nv))))) {
        mesh_free(me);
        me = NULL;
    }
    return me;
}

/* Each vertex's material of the `materials` list, resolved against the
 * mesh's material m and added to the scene. */
static bool vertex_materials(parser *p, const trimesh_data *d, const material *m, mesh *me)
{
    size_t nv = me->n_vertices;
    me->vertex_material = malloc(nv * sizeof(uint32_t));
    if (!me->vertex_material)
        return rp_nomem(p);
    for (size_t i = 0; i < nv; i++) {
        material vm = rp_resolve_block(&d->vmats[i], m);
        rp_finalize_material(&vm);
        int id = scene_add_material(p->s, &vm);
        if (id < 0)
            return rp_nomem(p);
        me->vertex_material[i] = (uint32_t)id;
    }
    return true;
}

/* The finished mesh me (owned) as an object of the scene. */
static bool add_mesh_object(parser *p, mesh *me, const material *m, const transform *xf)
{
    int mi = scene_add_mesh(p->s, me);
    if (mi < 0) {
        mesh_free(me);
        return rp_nomem(p);
    }
    mesh_build_ahead_add(&p->s->build_ahead, me); /* final now: its tree on the other core */
    object o;
    memset(&o, 0, sizeof o);
    o.kind = OBJ_MESH;
    o.xf = *xf;
    o.mesh = (uint32_t)mi;
    return rp_add_object(p, &o, m);
}

/* Builds the mesh from the lists (or the file) at the closing brace. */
static bool trimesh_finish(parser *p, trimesh_data *d, const material *m, const transform *xf)
{
    mesh *me;
    if (d->file_mesh) {
        me = d->file_mesh;
        d->file_mesh = NULL;
        if (!count_matches(p, d, TM_MATERIALS, d->n_vmats, me->n_vertices, "materials")) {
            mesh_free(me);
            return false;
        }
    } else {
        if (!lists_agree(p, d, d->n_pts))
            return false;
        if (!(me = mesh_of_lists(d)))
            return rp_nomem(p);
        /* A file's mesh was taken from the memory budget when it was read (trimesh_file). */
        prism_error berr;
        memset(&berr, 0, sizeof berr);
        if (scene_take_mesh_memory(p->s, me, p->file, &berr) != PRISM_OK) {
            mesh_free(me);
            return rp_error_at(p, PRISM_ERR_LIMIT, p->tok.line, p->tok.col, "this trimesh: %s", berr.msg);
        }
    }
    /* A mesh with no triangles left draws nothing: it is not added. */
    if (me->n_triangles == 0) {
        mesh_free(me);
        return true;
    }
    if (d->gennormals && !course_vertex_normals(me)) {
        mesh_free(me);
        return rp_nomem(p);
    }
    if (d->seen[TM_MATERIALS] && me->n_vertices && !vertex_materials(p, d, m, me)) {
        mesh_free(me);
        return false;
    }
    return add_mesh_object(p, me, m, xf);
}

static bool trimesh_file(parser *p, trimesh_data *d)
{
    ray_token at = p->tok;
    char rel[RAY_MAX_TOKEN + 1], path[PATH_CAP];
    if (!rp_name_token(p, rel, sizeof rel, "a quoted mesh file name") || !rp_resolve_path(p, &at, rel, path))
        return false;
    prism_error merr;
    memset(&merr, 0, sizeof merr);
    mesh *me = NULL;
    double t0 = scene_clock();
    prism_status st = prism_mesh_load(path, &me, &merr);
    p->s->timings.meshes += scene_clock() - t0;
    if (st != PRISM_OK) {
        char where[64] = "";
        if (merr.line > 0)
            snprintf(where, sizeof where, " at %d:%d", merr.line, merr.col > 0 ? merr.col : 1);
        return rp_error_at(p, merr.code ? merr.code : PRISM_ERR_IO, at.line, at.col,
                        "expected a readable PLY or OBJ mesh, found \"%s\" (%s%s)", rel, merr.msg, where);
    }
    if (scene_take_mesh_memory(p->s, me, path, &merr) != PRISM_OK) {
        mesh_free(me);
        return rp_error_at(p, PRISM_ERR_LIMIT, at.line, at.col, "mesh \"%s\": %s", rel, merr.msg);
    }
    if (d->file_mesh)
        memory_budget_give(&p->s->budget, mesh_memory_bytes(d->file_mesh));
    mesh_free(d->file_mesh);
    d->file_mesh = me;
    return true;
}

bool rp_trimesh(parser *p, const transform *xf)
{
    rp_next(p);
    if (!rp_expect(p, RAY_TOK_LBRACE, "'{' after trimesh"))
        return false;
    material m = p->defmat;
    trimesh_data d;
    memset(&d, 0, sizeof d);
    static const char *const lists[] = {"points", "faces", "normals", "texcoords", "materials", "file"};
    bool ok = true;
    while (ok && p->tok.kind != RAY_TOK_RBRACE) {
        if (rp_failed(p)) {
            ok = false;
            break;
        }
        if (rp_accept(p, RAY_TOK_SEMI))
            continue;
        int c = rp_common_field(p, &m);
        if (c < 0) {
            ok = false;
            break;
        }
        if (c > 0)
            continue;
        ray_token key = p->tok;
        if (rp_is_word(p, "gennormals")) {
            d.gennormals = true;
            rp_next(p);
            rp_accept(p, RAY_TOK_SEMI);
            continue;
        }
        int which = -1;
        for (int i = 0; i < 6; i++)
            if (rp_is_word(p, lists[i]))
                which = i;
        if (which < 0) {
            ok = rp_expected(p, "a trimesh field (points, faces, normals, materials, gennormals, texcoords, file, "
                             "material, name) or '}'");
            break;
        }
        if (d.seen[which]) {
            ok = rp_error_at(p, PRISM_ERR_PARSE, key.line, key.col, "expected one '%s' in trimesh, found a second",
                          lists[which]);
            break;
        }
        bool geometry_list = which == TM_POINTS || which == TM_FACES || which == TM_NORMALS || which == TM_TEXCOORDS;
        if ((which == TM_FILE && (d.seen[TM_POINTS] || d.seen[TM_FACES] || d.seen[TM_NORMALS] ||
                                  d.seen[TM_TEXCOORDS])) ||
            (geometry_list && d.seen[TM_FILE])) {
            ok = rp_error_at(p, PRISM_ERR_PARSE, key.line, key.col,
                          "expected either file or points/faces/normals/texcoords in trimesh, found both");
            break;
        }
        d.seen[which] = true;
        d.at[which] = key;
        rp_next(p);
        if (!rp_equals(p, &key)) {
            ok = false;
            break;
        }
        switch (which) {
        case TM_POINTS: ok = list(p, &d, point_item, fast_point, "points"); break;
        case TM_FACES: ok = list(p, &d, face_item, face_run, "faces"); break;
        case TM_NORMALS: ok = list(p, &d, normal_item, fast_normal, "normals"); break;
        case TM_TEXCOORDS: ok = list(p, &d, uv_item, fast_uv, "texture coordinates"); break;
        case TM_MATERIALS: ok = list(p, &d, material_item, NULL, "materials"); break;
        default: ok = trimesh_file(p, &d); break;
        }
        if (ok)
            rp_accept(p, RAY_TOK_SEMI);
        ok = ok && !rp_failed(p);
    }
    if (ok && rp_next(p)) {
        double t0 = scene_clock();
        ok = trimesh_finish(p, &d, &m, xf);
        if (p->s)
            p->s->timings.meshes += scene_clock() - t0;
    } else {
        ok = false;
    }
    trimesh_data_free(&d);
    return ok;
}
