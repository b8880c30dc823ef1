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

prism_status obj_parse(const char *name, const char *data, size_t size, mesh **out, prism_error *err)
{
    vec pos = {NULL, 0, 0, 3 * sizeof(float)}, tex = {NULL, 0, 0, 2 * sizeof(float)},
        nrm = {NULL, 0, 0, 3 * sizeof(float)}, tri = {NULL, 0, 0, sizeof(corner)}, face = {NULL, 0, 0, sizeof(corner)};
    slot *table = NULL;
    mesh *m = NULL;
    prism_status st = PRISM_OK;
    int any_vt = 0, any_vn = 0, all_vn = 1, all_vt = 1;
    *out = NULL;
    const char *p = data, *end = data + size;
    int line = 0;
    while (p < end) {
        const char *eol = memchr(p, '\n', (size_t)(end - p));
        if (!eol)
            eol = end;
        line++;
        const char *s = p, *ls = p;
        p = eol < end ? eol + 1 : end;
        while (s < eol && is_space(*s))
            s++;
        if (s >= eol || *s == '#')
            continue;
        int col = 0;
        if (s[0] == 'v' && s + 1 < eol && is_space(s[1])) {
            float v[4];
            s += 1;
            int n = read_floats(&s, eol, v, 4, &col, ls);
            if (n < 0) {
                st = prism_set_error(err, PRISM_ERR_PARSE, name, line, col,
                                     "bad, non-finite or too large (beyond 1e12) vertex coordinate");
                goto done;
            }
            if (n < 3) {
                st = prism_set_error(err, PRISM_ERR_PARSE, name, line, (int)(s - ls) + 1, "vertex needs x y z");
                goto done;
            }
            if (!vec_push(&pos, v))
                goto nomem;
        } else if (s[0] == 'v' && s + 2 < eol && s[1] == 't' && is_space(s[2])) {
            float v[3] = {0, 0, 0};
            s += 2;
            int n = read_floats(&s, eol, v, 3, &col, ls);
            if (n < 1) {
                st = prism_set_error(err, PRISM_ERR_PARSE, name, line, n < 0 ? col : (int)(s - ls) + 1,
                                     "bad texture coordinate");
                goto done;
            }
            if (!vec_push(&tex, v))
                goto nomem;
        } else if (s[0] == 'v' && s + 2 < eol && s[1] == 'n' && is_space(s[2])) {
            float v[3];
            s += 2;
            int n = read_floats(&s, eol, v, 3, &col, ls);
            if (n < 3) {
                st = prism_set_error(err, PRISM_ERR_PARSE, name, line, n < 0 ? col : (int)(s - ls) + 1,
                                     "bad normal (needs x y z)");
                goto done;
            }
            if (!vec_push(&nrm, v))
                goto nomem;
        } else if (s[0] == 'f' && s + 1 < eol && is_space(s[1])) {
            s += 1;
            face.n = 0;
            for (;;) {
                while (s < eol && is_space(*s))
                    s++;
                if (s >= eol || *s == '#')
                    break;
                corner c = {-1, -1, -1};
                const char *tok = s;
                char *e;
                long iv = starts_int(s, eol) ? strtol(s, &e, 10) : (e = (char *)s, 0);
                if (e == s || !resolve(iv, pos.n, &c.v)) {
                    st = prism_set_error(err, PRISM_ERR_PARSE, name, line, (int)(tok - ls) + 1,
                                         e == s ? "bad face index" : "vertex index out of range");
                    goto done;
                }
                s = e;
                if (s < eol && *s == '/') {
                    s++;
                    if (s < eol && *s != '/') {
                        long it = starts_int(s, eol) ? strtol(s, &e, 10) : (e = (char *)s, 0);
                        if (e == s || !resolve(it, tex.n, &c.vt)) {
                            st = prism_set_error(err, PRISM_ERR_PARSE, name, line, (int)(tok - ls) + 1,
                                                 e == s ? "bad texture index" : "texture index out of range");
                            goto done;
                        }
                        s = e;
                    }
                    if (s < eol && *s == '/') {
                        s++;
                        long in = starts_int(s, eol) ? strtol(s, &e, 10) : (e = (char *)s, 0);
                        if (e == s || !resolve(in, nrm.n, &c.vn)) {
                            st = prism_set_error(err, PRISM_ERR_PARSE, name, line, (int)(tok - ls) + 1,
                                                 e == s ? "bad normal index" : "normal index out of range");
                            goto done;
                        }
                        s = e;
                    }
                }
                if (s < eol && !is_space(*s) && *s != '#') {
                    st = prism_set_error(err, PRISM_ERR_PARSE, name, line, (int)(s - ls) + 1,
                                         "unexpected character in face");
                    goto done;
                }
                if (!vec_push(&face, &c))
                    goto nomem;
            }
            if (face.n < 3) {
                st = prism_set_error(err, PRISM_ERR_PARSE, name, line, 1, "face needs at least 3 vertices");
                goto done;
            }
            const corner *fc = face.p;
            for (size_t j = 0; j < face.n; j++) {
                any_vt |= fc[j].vt >= 0;
                any_vn |= fc[j].vn >= 0;
                all_vt &= fc[j].vt >= 0;
                all_vn &= fc[j].vn >= 0;
            }
            /* Fan in file order: (0, j-1, j). */
            for (size_t j = 2; j < face.n; j++)
                if (!vec_push(&tri, &fc[0]) || !vec_push(&tri, &fc[j - 1]) || !vec_push(&tri, &fc[j]))
                    goto nomem;
        }
        /* Anything else is a statement this loader does not need. */
    }
    if (tri.n / 3 > UINT32_MAX || pos.n > UINT32_MAX) {
        st = prism_set_error(err, PRISM_ERR_RANGE, name, 0, 0, "mesh too large");
        goto done;
    }
    size_t n_tris = tri.n / 3;
    const corner *cs = tri.p;
    /* Normals only when every corner names one: a mix would leave holes. */
    int use_vn = any_vn && all_vn, use_vt = any_vt;
    (void)all_vt;
    if (!use_vn && !use_vt) {
        m = mesh_create(pos.n, n_tris);
        if (!m)
            goto nomem;
        if (pos.n)
            memcpy(m->positions, pos.p, pos.n * 3 * sizeof(float));
        for (size_t i = 0; i < tri.n; i++)
            m->indices[i] = (uint32_t)cs[i].v;
    } else {
        /* De-index: open addressing on (v, vt, vn), table at most half full. */
        size_t cap = 16;
        while (cap < 2 * tri.n)
            cap *= 2;
        table = calloc(cap, sizeof *table);
        uint32_t *idx = malloc((tri.n ? tri.n : 1) * sizeof *idx);
        corner *uniq = malloc((tri.n ? tri.n : 1) * sizeof *uniq);
        if (!table || !idx || !uniq) {
            free(idx);
            free(uniq);
            goto nomem;
        }
        size_t n_uniq = 0;
        for (size_t i = 0; i < tri.n; i++) {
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
        m = mesh_create(n_uniq, n_tris);
        if (!m || (use_vt && !(m->uvs = malloc((n_uniq ? n_uniq : 1) * 2 * sizeof(float)))) ||
            (use_vn && !(m->normals = malloc((n_uniq ? n_uniq : 1) * 3 * sizeof(float))))) {
            free(idx);
            free(uniq);
            goto nomem;
        }
        const float *P = pos.p, *T = tex.p, *N = nrm.p;
        for (size_t k = 0; k < n_uniq; k++) {
            memcpy(m->positions + 3 * k, P + 3 * (size_t)uniq[k].v, 3 * sizeof(float));
            if (use_vt) {
                m->uvs[2 * k] = uniq[k].vt >= 0 ? T[2 * (size_t)uniq[k].vt] : 0;
                m->uvs[2 * k + 1] = uniq[k].vt >= 0 ? T[2 * (size_t)uniq[k].vt + 1] : 0;
            }
            if (use_vn)
                memcpy(m->normals + 3 * k, N + 3 * (size_t)uniq[k].vn, 3 * sizeof(float));
        }
        memcpy(m->indices, idx, tri.n * sizeof *idx);
        free(idx);
        free(uniq);
    }
    *out = m;
    m = NULL;
    goto done;
nomem:
    st = prism_set_error(err, PRISM_ERR_NOMEM, name, line, 0, "out of memory");
done:
    free(pos.p);
    free(tex.p);
    free(nrm.p);
    free(tri.p);
    free(face.p);
    free(table);
    mesh_free(m);
    return st;
}
