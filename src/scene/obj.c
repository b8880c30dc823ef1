/* obj.c - Wavefront OBJ reader: v, vt, vn and f (v, v/vt, v//vn, v/vt/vn;
 * negative indices count back from the last vertex read). Faces are
 * fan-triangulated in file order; corners whose vt/vn differ from the v index
 * are de-indexed by giving each distinct (v, vt, vn) triple its own vertex.
 * Other statements (o, g, s, usemtl, mtllib, l, p) are ignored. */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "mesh_io.h"
#include "../base/error.h"

/* Largest value of v, vt and vn (as in ply.c, whose comment says why). */
#define MESH_MAX_COORD 1e12

typedef struct {
    void *p;
    size_t n, cap, elem; /* n elements of elem bytes */
} vec;

static int vec_push(vec *v, const void *x)
{
    if (v->n == v->cap) {
        size_t cap = v->cap ? 2 * v->cap : 1024;
        void *np = realloc(v->p, cap * v->elem);
        if (!np)
            return 0;
        v->p = np;
        v->cap = cap;
    }
    memcpy((char *)v->p + v->n * v->elem, x, v->elem);
    v->n++;
    return 1;
}

typedef struct {
    int32_t v, vt, vn; /* 0-based, -1 when absent */
} corner;

static int is_space(char c) { return c == ' ' || c == '\t' || c == '\r'; }
/* strtol skips leading white space, newlines included: only call it on a number. */
static int starts_int(const char *s, const char *eol) { return s < eol && (*s == '-' || *s == '+' || (*s >= '0' && *s <= '9')); }

/* Reads up to max floats from s; returns how many, or -1 on a bad token. */
static int read_floats(const char **s, const char *eol, float *out, int max, int *bad_col, const char *line)
{
    int n = 0;
    const char *p = *s;
    for (;;) {
        while (p < eol && is_space(*p))
            p++;
        if (p >= eol || *p == '#')
            break;
        if (n == max)
            break;
        char *e;
        double v = strtod(p, &e);
        if (e == p || (e < eol && !is_space(*e) && *e != '#') || !isfinite(v) || fabs(v) > MESH_MAX_COORD) {
            *bad_col = (int)(p - line) + 1;
            return -1;
        }
        out[n++] = (float)v;
        p = e;
    }
    *s = p;
    return n;
}

/* One index of a face corner; OBJ is 1-based, negative is relative. */
static int resolve(long i, size_t count, int32_t *out)
{
    long long r = i > 0 ? i - 1 : (long long)count + i;
    if (i == 0 || r < 0 || (size_t)r >= count || r > INT32_MAX)
        return 0;
    *out = (int32_t)r;
    return 1;
}

typedef struct {
    uint64_t key_hi; /* v | vt << 32 (+1 each so 0 = empty slot) */
    uint32_t key_lo; /* vn + 1 */
    uint32_t value;  /* new vertex index */
} slot;

static uint64_t hash3(const corner *c)
{
    uint64_t h = (uint64_t)(uint32_t)c->v * 0x9e3779b97f4a7c15ull;
    h ^= ((uint64_t)(uint32_t)c->vt + 1) * 0xc2b2ae3d27d4eb4full;
    h ^= ((uint64_t)(uint32_t)c->vn + 1) * 0x165667b19e3779f9ull;
    return h ^ (h >> 29);
}

/* The reader's state: what has been read so far, and where. */
typedef struct {
    const char *name; /* for messages */
    prism_error *err;
    int line;
    const char *ls;   /* start of the current line (columns count from it) */
    vec pos, tex, nrm; /* v, vt, vn as read */
    vec tri;          /* three corners per triangle, in file order */
    vec face;         /* the corners of the face being read */
    int any_vt, any_vn, all_vn;
} obj_reader;

static prism_status obj_error(obj_reader *rd, int col, const char *msg)
{
    return prism_set_error(rd->err, PRISM_ERR_PARSE, rd->name, rd->line, col, "%s", msg);
}

static prism_status obj_nomem(obj_reader *rd)
{
    return prism_set_error(rd->err, PRISM_ERR_NOMEM, rd->name, rd->line, 0, "out of memory");
}

static prism_status push(obj_reader *rd, vec *v, const void *x) { return vec_push(v, x) ? PRISM_OK : obj_nomem(rd); }

/* "v x y z [w]", "vt u [v [w]]", "vn x y z": s is past the keyword. */
static prism_status read_vertex(obj_reader *rd, const char *s, const char *eol)
{
    float v[4];
    int col = 0, n = read_floats(&s, eol, v, 4, &col, rd->ls);
    if (n < 0)
        return obj_error(rd, col, "bad, non-finite or too large (beyond 1e12) vertex coordinate");
    if (n < 3)
        return obj_error(rd, (int)(s - rd->ls) + 1, "vertex needs x y z");
    return push(rd, &rd->pos, v);
}

static prism_status read_texcoord(obj_reader *rd, const char *s, const char *eol)
{
    float v[3] = {0, 0, 0};
    int col = 0, n = read_floats(&s, eol, v, 3, &col, rd->ls);
    if (n < 1)
        return obj_error(rd, n < 0 ? col : (int)(s - rd->ls) + 1, "bad texture coordinate");
    return push(rd, &rd->tex, v);
}

static prism_status read_normal(obj_reader *rd, const char *s, const char *eol)
{
    float v[3];
    int col = 0, n = read_floats(&s, eol, v, 3, &col, rd->ls);
    if (n < 3)
        return obj_error(rd, n < 0 ? col : (int)(s - rd->ls) + 1, "bad normal (needs x y z)");
    return push(rd, &rd->nrm, v);
}

/* One index of a corner at *s (tok: the corner's start) into an array of
 * count elements; the messages say what was wrong with it. */
static prism_status read_index(obj_reader *rd, const char **s, const char *eol, const char *tok, size_t count,
                               const char *bad, const char *out_of_range, int32_t *out)
{
    char *e;
    long i = starts_int(*s, eol) ? strtol(*s, &e, 10) : (e = (char *)*s, 0);
    if (e == *s || !resolve(i, count, out))
        return obj_error(rd, (int)(tok - rd->ls) + 1, e == *s ? bad : out_of_range);
    *s = e;
    return PRISM_OK;
}

/* One face corner v, v/vt, v//vn or v/vt/vn at *s. */
static prism_status read_corner(obj_reader *rd, const char **s, const char *eol, corner *c)
{
    const char *tok = *s;
    prism_status st = read_index(rd, s, eol, tok, rd->pos.n, "bad face index", "vertex index out of range", &c->v);
    if (st == PRISM_OK && *s < eol && **s == '/') {
        (*s)++;
        if (*s < eol && **s != '/')
            st = read_index(rd, s, eol, tok, rd->tex.n, "bad texture index", "texture index out of range", &c->vt);
        if (st == PRISM_OK && *s < eol && **s == '/') {
            (*s)++;
            st = read_index(rd, s, eol, tok, rd->nrm.n, "bad normal index", "normal index out of range", &c->vn);
        }
    }
    if (st == PRISM_OK && *s < eol && !is_space(**s) && **s != '#')
        st = obj_error(rd, (int)(*s - rd->ls) + 1, "unexpected character in face");
    return st;
}

/* "f c1 c2 c3 ...": its corners, then its fan (0, j-1, j) in file order. */
static prism_status read_face(obj_reader *rd, const char *s, const char *eol)
{
    rd->face.n = 0;
    for (;;) {
        while (s < eol && is_space(*s))
            s++;
        if (s >= eol || *s == '#')
            break;
        corner c = {-1, -1, -1};
        prism_status st = read_corner(rd, &s, eol, &c);
        if (st != PRISM_OK)
            return st;
        if ((st = push(rd, &rd->face, &c)) != PRISM_OK)
            return st;
    }
    if (rd->face.n < 3)
        return obj_error(rd, 1, "face needs at least 3 vertices");
    const corner *fc = rd->face.p;
    for (size_t j = 0; j < rd->face.n; j++) {
        rd->any_vt |= fc[j].vt >= 0;
        rd->any_vn |= fc[j].vn >= 0;
        rd->all_vn &= fc[j].vn >= 0;
    }
    for (size_t j = 2; j < rd->face.n; j++)
        if (!vec_push(&rd->tri, &fc[0]) || !vec_push(&rd->tri, &fc[j - 1]) || !vec_push(&rd->tri, &fc[j]))
            return obj_nomem(rd);
    return PRISM_OK;
}

/* One line: a statement this loader reads, or one it does not need. */
static prism_status read_line(obj_reader *rd, const char *s, const char *eol)
{
    while (s < eol && is_space(*s))
        s++;
    if (s >= eol || *s == '#')
        return PRISM_OK;
    if (s[0] == 'v' && s + 1 < eol && is_space(s[1]))
        return read_vertex(rd, s + 1, eol);
    if (s[0] == 'v' && s + 2 < eol && s[1] == 't' && is_space(s[2]))
        return read_texcoord(rd, s + 2, eol);
    if (s[0] == 'v' && s + 2 < eol && s[1] == 'n' && is_space(s[2]))
        return read_normal(rd, s + 2, eol);
    if (s[0] == 'f' && s + 1 < eol && is_space(s[1]))
        return read_face(rd, s + 1, eol);
    return PRISM_OK;
}

/* The mesh when every corner's vt and vn are unused: the file's vertices
 * and indices as they are. */
static mesh *mesh_indexed(const obj_reader *rd)
{
    mesh *m = mesh_create(rd->pos.n, rd->tri.n / 3);
    if (!m)
        return NULL;
    if (rd->pos.n)
        memcpy(m->positions, rd->pos.p, rd->pos.n * 3 * sizeof(float));
    const corner *cs = rd->tri.p;
    for (size_t i = 0; i < rd->tri.n; i++)
        m->indices[i] = (uint32_t)cs[i].v;
    return m;
}

/* Gives each distinct corner (v, vt, vn) its own vertex: open addressing,
 * the table at most half full. idx[i] receives corner i's new vertex and
 * uniq its corner; returns how many there are. */
static size_t deindex_corners(const corner *cs, size_t n, int use_vt, int use_vn, slot *table, size_t cap,
                              uint32_t *idx, corner *uniq)
{
    size_t n_uniq = 0;
    for (size_t i = 0; i < n; i++) {
        corner c = cs[i];
        if (!use_vt)
            c.vt = -1;
        if (!use_vn)
            c.vn = -1;
        uint64_t kh = ((uint64_t)(uint32_t)(c.v + 1)) | ((uint64_t)(uint32_t)(c.vt + 1) << 32);
        uint32_t kl = (uint32_t)(c.vn + 1);
        size_t h = (size_t)hash3(&c) & (cap - 1);
        while (table[h].key_hi && !(table[h].key_hi == kh && table[h].key_lo == kl))
            h = (h + 1) & (cap - 1);
        if (!table[h].key_hi) {
            table[h].key_hi = kh;
            table[h].key_lo = kl;
            table[h].value = (uint32_t)n_uniq;
            uniq[n_uniq++] = c;
        }
        idx[i] = table[h].value;
    }
    return n_uniq;
}

/* The mesh with texture coordinates and/or normals: one vertex per
 * distinct corner. */
static mesh *mesh_deindexed(const obj_reader *rd, int use_vt, int use_vn)
{
    size_t n = rd->tri.n, cap = 16;
    while (cap < 2 * n)
        cap *= 2;
    slot *table = calloc(cap, sizeof *table);
    uint32_t *idx = malloc((n ? n : 1) * sizeof *idx);
    corner *uniq = malloc((n ? n : 1) * sizeof *uniq);
    mesh *m = NULL;
    if (!table || !idx || !uniq)
        goto done;
    size_t n_uniq = deindex_corners(rd->tri.p, n, use_vt, use_vn, table, cap, idx, uniq);
    m = mesh_create(n_uniq, n / 3);
    if (!m || (use_vt && !(m->uvs = malloc((n_uniq ? n_uniq : 1) * 2 * sizeof(float)))) ||
        (use_vn && !(m->normals = malloc((n_uniq ? n_uniq : 1) * 3 * sizeof(float))))) {
        mesh_free(m);
        m = NULL;
        goto done;
    }
    const float *P = rd->pos.p, *T = rd->tex.p, *N = rd->nrm.p;
    for (size_t k = 0; k < n_uniq; k++) {
        memcpy(m->positions + 3 * k, P + 3 * (size_t)uniq[k].v, 3 * sizeof(float));
        if (use_vt) {
            m->uvs[2 * k] = uniq[k].vt >= 0 ? T[2 * (size_t)uniq[k].vt] : 0;
            m->uvs[2 * k + 1] = uniq[k].vt >= 0 ? T[2 * (size_t)uniq[k].vt + 1] : 0;
        }
        if (use_vn)
            memcpy(m->normals + 3 * k, N + 3 * (size_t)uniq[k].vn, 3 * sizeof(float));
    }
    memcpy(m->indices, idx, n * sizeof *idx);
done:
    free(table);
    free(idx);
    free(uniq);
    return m;
}

prism_status obj_parse(const char *name, const char *data, size_t size, mesh **out, prism_error *err)
{
    obj_reader rd = {.name = name,
                     .err = err,
                     .pos = {NULL, 0, 0, 3 * sizeof(float)},
                     .tex = {NULL, 0, 0, 2 * sizeof(float)},
                     .nrm = {NULL, 0, 0, 3 * sizeof(float)},
                     .tri = {NULL, 0, 0, sizeof(corner)},
                     .face = {NULL, 0, 0, sizeof(corner)},
                     .all_vn = 1};
    prism_status st = PRISM_OK;
    *out = NULL;
    const char *p = data, *end = data + size;
    while (p < end && st == PRISM_OK) {
        const char *eol = memchr(p, '\n', (size_t)(end - p));
        if (!eol)
            eol = end;
        rd.line++;
        rd.ls = p;
        st = read_line(&rd, p, eol);
        p = eol < end ? eol + 1 : end;
    }
    if (st == PRISM_OK && (rd.tri.n / 3 > UINT32_MAX || rd.pos.n > UINT32_MAX))
        st = prism_set_error(err, PRISM_ERR_RANGE, name, 0, 0, "mesh too large");
    if (st == PRISM_OK) {
        /* Normals only when every corner names one: a mix would leave holes. */
        int use_vn = rd.any_vn && rd.all_vn, use_vt = rd.any_vt;
        mesh *m = !use_vn && !use_vt ? mesh_indexed(&rd) : mesh_deindexed(&rd, use_vt, use_vn);
        if (m)
            *out = m;
        else
            st = obj_nomem(&rd);
    }
    free(rd.pos.p);
    free(rd.tex.p);
    free(rd.nrm.p);
    free(rd.tri.p);
    free(rd.face.p);
    return st;
}
