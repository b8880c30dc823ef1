/* ply.c - Stanford PLY reader: ascii, binary_little_endian, binary_big_endian.
 * Reads vertex x y z (and nx ny nz, u v / s t / texture_u texture_v when all
 * present) and the face list vertex_indices; other elements and properties are
 * skipped. Format: Turk 1994, "The PLY polygon file format". */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mesh_io.h"
#include "../base/big_malloc.h"
#include "../base/error.h"

#define MAX_ELEMS 16
#define MAX_PROPS 64
/* Largest vertex value (also in obj.c and ray_parser_mesh.c): the watertight
 * triangle test forms products of three coordinates relative to the ray
 * origin in float, and 3 (2e12)^3 = 2.4e37 stays below FLT_MAX = 3.4e38
 * (tests/render/test_torture.c). */
#define MESH_MAX_COORD 1e12

typedef enum { T_NONE, T_I8, T_U8, T_I16, T_U16, T_I32, T_U32, T_F32, T_F64 } ptype;

typedef struct {
    char name[64];
    ptype type;       /* value type, or list item type */
    ptype count_type; /* T_NONE unless a list */
} pprop;

typedef struct {
    char name[64];
    size_t count;
    pprop props[MAX_PROPS];
    int n_props;
    int line;         /* header line of its `element` statement, for errors */
} pelem;

enum { FMT_ASCII, FMT_LE, FMT_BE };

typedef struct {
    const char *name; /* file name for messages */
    const char *base, *p, *end;
    const char *tok;  /* start of the last value read (or tried), for error positions */
    const char *line_start; /* ascii: first byte of the current line */
    int line;         /* ascii: current line, 1-based */
    int format;
    int header_end_line; /* line of end_header */
    prism_error *err;
} reader;

static const int type_size[] = {0, 1, 1, 2, 2, 4, 4, 4, 8};

static ptype parse_type(const char *s)
{
    static const struct {
        const char *name;
        ptype t;
    } names[] = {{"char", T_I8},    {"int8", T_I8},     {"uchar", T_U8},   {"uint8", T_U8},    {"short", T_I16},
                 {"int16", T_I16},  {"ushort", T_U16},  {"uint16", T_U16}, {"int", T_I32},     {"int32", T_I32},
                 {"uint", T_U32},   {"uint32", T_U32},  {"float", T_F32},  {"float32", T_F32}, {"double", T_F64},
                 {"float64", T_F64}};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (strcmp(s, names[i].name) == 0)
            return names[i].t;
    return T_NONE;
}

/* ---- value readers ---- */

static int read_binary(reader *r, ptype t, double *out)
{
    int n = type_size[t];
    r->tok = r->p;
    if (r->end - r->p < n)
        return 0;
    unsigned char b[8];
    memcpy(b, r->p, (size_t)n);
    r->p += n;
    if (r->format == FMT_BE)
        for (int i = 0; i < n / 2; i++) {
            unsigned char x = b[i];
            b[i] = b[n - 1 - i];
            b[n - 1 - i] = x;
        }
    /* Little-endian host assumed for the memcpy below (x86-64, arm64). */
    switch (t) {
    case T_I8: *out = (int8_t)b[0]; break;
    case T_U8: *out = b[0]; break;
    case T_I16: { int16_t v; memcpy(&v, b, 2); *out = v; break; }
    case T_U16: { uint16_t v; memcpy(&v, b, 2); *out = v; break; }
    case T_I32: { int32_t v; memcpy(&v, b, 4); *out = v; break; }
    case T_U32: { uint32_t v; memcpy(&v, b, 4); *out = v; break; }
    case T_F32: { float v; memcpy(&v, b, 4); *out = v; break; }
    case T_F64: { double v; memcpy(&v, b, 8); *out = v; break; }
    default: return 0;
    }
    return 1;
}

/* Next whitespace-separated token as a number; counts lines. */
static int read_ascii(reader *r, ptype t, double *out)
{
    while (r->p < r->end && (*r->p == ' ' || *r->p == '\t' || *r->p == '\r' || *r->p == '\n')) {
        if (*r->p == '\n') {
            r->line++;
            r->line_start = r->p + 1;
        }
        r->p++;
    }
    r->tok = r->p;
    if (r->p >= r->end)
        return 0;
    char *e;
    errno = 0;
    double v = strtod(r->p, &e);
    if (e == r->p || (e < r->end && *e != ' ' && *e != '\t' && *e != '\r' && *e != '\n'))
        return 0;
    if (t != T_F32 && t != T_F64 && v != floor(v))
        return 0;
    r->p = e;
    *out = v;
    return 1;
}

static int read_value(reader *r, ptype t, double *out)
{
    return r->format == FMT_ASCII ? read_ascii(r, t, out) : read_binary(r, t, out);
}

/* An error at the value last read: line and column in ascii, byte offset in binary. */
static prism_status fail(reader *r, const char *msg, size_t item)
{
    if (r->format == FMT_ASCII)
        return prism_set_error(r->err, PRISM_ERR_PARSE, r->name, r->line, (int)(r->tok - r->line_start) + 1,
                               "%s (item %zu)", msg, item);
    return prism_set_error(r->err, PRISM_ERR_PARSE, r->name, 0, 0, "%s (item %zu, byte offset %td)", msg, item,
                           r->tok - r->base);
}

/* ---- header ---- */

static prism_status parse_header(reader *r, const char *data, size_t size, pelem *el, int *n_el)
{
    const char *p = data, *end = data + size;
    int line = 0;
    *n_el = 0;
    int have_format = 0;
    for (;;) {
        if (p >= end && line == 0)
            return prism_set_error(r->err, PRISM_ERR_PARSE, r->name, 1, 1, "not a PLY file (no 'ply' magic)");
        if (p >= end)
            return prism_set_error(r->err, PRISM_ERR_PARSE, r->name, line, 0, "header has no end_header");
        const char *eol = memchr(p, '\n', (size_t)(end - p));
        if (!eol)
            eol = end;
        line++;
        char buf[256];
        size_t len = (size_t)(eol - p);
        if (len >= sizeof buf)
            return prism_set_error(r->err, PRISM_ERR_PARSE, r->name, line, 0, "header line too long");
        memcpy(buf, p, len);
        buf[len] = 0;
        if (len && buf[len - 1] == '\r')
            buf[--len] = 0;
        p = eol < end ? eol + 1 : end;
        char w[4][64];
        int nw = sscanf(buf, "%63s %63s %63s %63s", w[0], w[1], w[2], w[3]);
        if (line == 1) {
            if (nw < 1 || strcmp(w[0], "ply") != 0)
                return prism_set_error(r->err, PRISM_ERR_PARSE, r->name, 1, 1, "not a PLY file (no 'ply' magic)");
            continue;
        }
        if (nw <= 0 || strcmp(w[0], "comment") == 0 || strcmp(w[0], "obj_info") == 0)
            continue;
        if (strcmp(w[0], "end_header") == 0)
            break;
        if (strcmp(w[0], "format") == 0) {
            if (nw < 2)
                return prism_set_error(r->err, PRISM_ERR_PARSE, r->name, line, 0, "format needs a type");
            if (strcmp(w[1], "ascii") == 0)
                r->format = FMT_ASCII;
            else if (strcmp(w[1], "binary_little_endian") == 0)
                r->format = FMT_LE;
            else if (strcmp(w[1], "binary_big_endian") == 0)
                r->format = FMT_BE;
            else
                return prism_set_error(r->err, PRISM_ERR_PARSE, r->name, line, 0, "unknown format '%s'", w[1]);
            have_format = 1;
        } else if (strcmp(w[0], "element") == 0) {
            if (nw < 3 || *n_el >= MAX_ELEMS)
                return prism_set_error(r->err, PRISM_ERR_PARSE, r->name, line, 0, "bad element line");
            char *e;
            errno = 0;
            unsigned long long cnt = strtoull(w[2], &e, 10);
            if (*e || errno || w[2][0] == '-' || cnt > SIZE_MAX / 64)
                return prism_set_error(r->err, PRISM_ERR_PARSE, r->name, line, 0, "bad element count '%s'", w[2]);
            pelem *x = &el[(*n_el)++];
            memset(x, 0, sizeof *x);
            snprintf(x->name, sizeof x->name, "%s", w[1]);
            x->count = (size_t)cnt;
            x->line = line;
        } else if (strcmp(w[0], "property") == 0) {
            if (*n_el == 0)
                return prism_set_error(r->err, PRISM_ERR_PARSE, r->name, line, 0, "property before element");
            pelem *x = &el[*n_el - 1];
            if (x->n_props >= MAX_PROPS)
                return prism_set_error(r->err, PRISM_ERR_PARSE, r->name, line, 0, "too many properties");
            pprop *pr = &x->props[x->n_props++];
            if (nw >= 2 && strcmp(w[1], "list") == 0) {
                if (nw < 4 || sscanf(buf, "%*s %*s %*s %*s %63s", pr->name) != 1)
                    return prism_set_error(r->err, PRISM_ERR_PARSE, r->name, line, 0, "bad list property");
                pr->count_type = parse_type(w[2]);
                pr->type = parse_type(w[3]);
                if (pr->count_type == T_NONE || pr->type == T_NONE || pr->count_type == T_F32 ||
                    pr->count_type == T_F64)
                    return prism_set_error(r->err, PRISM_ERR_PARSE, r->name, line, 0, "bad list types");
            } else {
                if (nw < 3)
                    return prism_set_error(r->err, PRISM_ERR_PARSE, r->name, line, 0, "bad property line");
                pr->type = parse_type(w[1]);
                pr->count_type = T_NONE;
                snprintf(pr->name, sizeof pr->name, "%s", w[2]);
                if (pr->type == T_NONE)
                    return prism_set_error(r->err, PRISM_ERR_PARSE, r->name, line, 0, "unknown type '%s'", w[1]);
            }
        } else {
            return prism_set_error(r->err, PRISM_ERR_PARSE, r->name, line, 0, "unexpected header keyword '%s'", w[0]);
        }
    }
    if (!have_format)
        return prism_set_error(r->err, PRISM_ERR_PARSE, r->name, line, 0, "header has no format line");
    r->p = p;
    r->tok = p;
    r->line_start = p;
    r->line = line + 1;
    r->header_end_line = line;
    return PRISM_OK;
}

static int find_prop(const pelem *e, const char *name)
{
    for (int i = 0; i < e->n_props; i++)
        if (strcmp(e->props[i].name, name) == 0)
            return i;
    return -1;
}

/* Smallest byte count one item of e can take, to reject counts larger than the file. */
static size_t min_item_size(const pelem *e, int format)
{
    size_t s = 0;
    for (int i = 0; i < e->n_props; i++)
        s += format == FMT_ASCII ? 2 : (size_t)type_size[e->props[i].count_type != T_NONE ? e->props[i].count_type
                                                                                            : e->props[i].type];
    return s;
}

/* ---- fast paths for the common binary little-endian layouts ----
 * They consume items while every value is plainly valid and stop before the
 * first item that is not (a bad value, the end of the file, a layout they do
 * not cover); the generic reader then resumes at that item, so errors read
 * the same either way. Dragon (871k triangles): 0.18 -> 0.05 s. */

/* Room in *tris (capacity *cap triangles, n_tris used) for a face of cnt
 * corners, growing it geometrically. 0 on out of memory. */
static int reserve_tris(uint32_t **tris, size_t *cap, size_t n_tris, size_t cnt)
{
    if (n_tris + (cnt - 2) <= *cap)
        return 1;
    size_t nc = *cap * 2 > n_tris + cnt ? *cap * 2 : n_tris + cnt;
    uint32_t *nt = realloc(*tris, nc * 3 * sizeof *nt);
    if (!nt)
        return 0;
    *tris = nt;
    *cap = nc;
    return 1;
}

/* Where vertex property k goes: dst[k] + 3*i or 2*i (NULL: skipped). */
typedef struct {
    float *dst[MAX_PROPS];
    int stride[MAX_PROPS];
} vertex_roles;

static size_t fast_vertices(reader *r, const pelem *x, const vertex_roles *vr)
{
    if (r->format != FMT_LE)
        return 0;
    size_t size = 0;
    for (int k = 0; k < x->n_props; k++) {
        if (x->props[k].count_type != T_NONE || (vr->dst[k] && x->props[k].type != T_F32))
            return 0;
        size += (size_t)type_size[x->props[k].type];
    }
    size_t i = 0;
    for (; i < x->count && (size_t)(r->end - r->p) >= size; i++) {
        const char *q = r->p;
        for (int k = 0; k < x->n_props; k++) {
            if (vr->dst[k]) {
                float v;
                memcpy(&v, q, 4);
                if (!(fabsf(v) <= (float)MESH_MAX_COORD)) /* also NaN */
                    return i;
                vr->dst[k][(size_t)vr->stride[k] * i] = v;
            }
            q += type_size[x->props[k].type];
        }
        r->p = q;
    }
    return i;
}

/* A face element holding only its index list, uchar counts and 32-bit
 * indices. The triangle array grows as in the generic path. */
static size_t fast_faces(reader *r, const pelem *x, size_t nv, uint32_t **tris, size_t *cap, size_t *n_tris)
{
    const pprop *pr = &x->props[0];
    if (r->format != FMT_LE || x->n_props != 1 || (pr->count_type != T_U8 && pr->count_type != T_I8) ||
        (pr->type != T_I32 && pr->type != T_U32))
        return 0;
    size_t i = 0;
    for (; i < x->count; i++) {
        if (r->end - r->p < 1)
            return i;
        size_t cnt = pr->count_type == T_U8 ? (unsigned char)r->p[0] : (size_t)(signed char)r->p[0];
        if (pr->count_type == T_I8 && (signed char)r->p[0] < 0)
            return i;
        if (cnt < 3 || (size_t)(r->end - r->p - 1) / 4 < cnt)
            return i;
        const char *q = r->p + 1;
        for (size_t j = 0; j < cnt; j++) {
            uint32_t ix;
            memcpy(&ix, q + 4 * j, 4);
            /* int32 -1 reads as 0xffffffff: out of range either way. */
            if (ix >= nv)
                return i;
        }
        if (!reserve_tris(tris, cap, *n_tris, cnt))
            return i; /* the generic path reports it */
        uint32_t first, prev;
        memcpy(&first, q, 4);
        memcpy(&prev, q + 4, 4);
        uint32_t *t = *tris + 3 * *n_tris;
        for (size_t j = 2; j < cnt; j++) {
            uint32_t ix;
            memcpy(&ix, q + 4 * j, 4);
            t[0] = first, t[1] = prev, t[2] = ix;
            t += 3;
            prev = ix;
        }
        *n_tris += cnt - 2;
        r->p = q + 4 * cnt;
    }
    return i;
}

prism_status ply_parse(const char *name, const char *data, size_t size, mesh **out, prism_error *err)
{
    reader r = {name, data, data, data + size, data, data, 0, FMT_ASCII, 0, err};
    pelem *el = malloc(MAX_ELEMS * sizeof *el);
    mesh *m = NULL;
    uint32_t *tris = NULL;
    prism_status st = PRISM_OK;
    *out = NULL;
    if (!el)
        return prism_set_error(err, PRISM_ERR_NOMEM, name, 0, 0, "out of memory");
    int n_el;
    st = parse_header(&r, data, size, el, &n_el);
    if (st)
        goto done;

    const pelem *ev = NULL, *ef = NULL;
    for (int i = 0; i < n_el; i++) {
        if (!ev && strcmp(el[i].name, "vertex") == 0)
            ev = &el[i];
        if (!ef && strcmp(el[i].name, "face") == 0)
            ef = &el[i];
    }
    if (!ev) {
        st = prism_set_error(err, PRISM_ERR_PARSE, name, r.header_end_line, 0,
                             "expected a vertex element in the header, found none");
        goto done;
    }
    int px = find_prop(ev, "x"), py = find_prop(ev, "y"), pz = find_prop(ev, "z");
    if (px < 0 || py < 0 || pz < 0) {
        st = prism_set_error(err, PRISM_ERR_PARSE, name, ev->line, 0, "vertex element lacks x, y or z");
        goto done;
    }
    int pn[3] = {find_prop(ev, "nx"), find_prop(ev, "ny"), find_prop(ev, "nz")};
    int has_n = pn[0] >= 0 && pn[1] >= 0 && pn[2] >= 0;
    int pu = find_prop(ev, "u"), pv = find_prop(ev, "v");
    if (pu < 0 || pv < 0) {
        pu = find_prop(ev, "s");
        pv = find_prop(ev, "t");
    }
    if (pu < 0 || pv < 0) {
        pu = find_prop(ev, "texture_u");
        pv = find_prop(ev, "texture_v");
    }
    int has_uv = pu >= 0 && pv >= 0;
    int pf = -1;
    if (ef) {
        pf = find_prop(ef, "vertex_indices");
        if (pf < 0)
            pf = find_prop(ef, "vertex_index");
        if (pf < 0 || ef->props[pf].count_type == T_NONE) {
            st = prism_set_error(err, PRISM_ERR_PARSE, name, ef->line, 0, "face element lacks a vertex_indices list");
            goto done;
        }
    }
    /* Counts larger than the file are rejected before anything is allocated. */
    {
        size_t need = 0;
        for (int i = 0; i < n_el; i++) {
            size_t s = min_item_size(&el[i], r.format);
            if (s && el[i].count > (size_t)(r.end - r.p) / s) {
                st = prism_set_error(err, PRISM_ERR_PARSE, name, el[i].line, 0,
                                     "element '%s' count %zu is larger than the file allows", el[i].name, el[i].count);
                goto done;
            }
            need += el[i].count * s;
        }
        if (need > (size_t)(r.end - r.p)) {
            st = prism_set_error(err, PRISM_ERR_PARSE, name, r.header_end_line, 0,
                                 "element counts are larger than the file allows");
            goto done;
        }
    }
    size_t nv = ev->count, nf = ef ? ef->count : 0;
    if (nv > UINT32_MAX) {
        st = prism_set_error(err, PRISM_ERR_RANGE, name, ev->line, 0, "too many vertices");
        goto done;
    }
    m = mesh_create(nv, 0);
    size_t cap = nf ? nf : 1, n_tris = 0;
    tris = big_malloc(cap * 3 * sizeof *tris);
    if (!m || !tris || (has_n && !(m->normals = malloc((nv ? nv : 1) * 3 * sizeof(float)))) ||
        (has_uv && !(m->uvs = malloc((nv ? nv : 1) * 2 * sizeof(float))))) {
        st = prism_set_error(err, PRISM_ERR_NOMEM, name, 0, 0, "out of memory");
        goto done;
    }

    vertex_roles vr;
    memset(&vr, 0, sizeof vr);
    vr.dst[px] = m->positions, vr.dst[py] = m->positions + 1, vr.dst[pz] = m->positions + 2;
    vr.stride[px] = vr.stride[py] = vr.stride[pz] = 3;
    for (int a = 0; has_n && a < 3; a++)
        vr.dst[pn[a]] = m->normals + a, vr.stride[pn[a]] = 3;
    if (has_uv)
        vr.dst[pu] = m->uvs, vr.dst[pv] = m->uvs + 1, vr.stride[pu] = vr.stride[pv] = 2;
    for (int e = 0; e < n_el; e++) {
        const pelem *x = &el[e];
        if (x->n_props == 0)
            continue; /* its items take no bytes: a huge count must not spin */
        size_t i0 = x == ev ? fast_vertices(&r, x, &vr) : x == ef ? fast_faces(&r, x, nv, &tris, &cap, &n_tris) : 0;
        for (size_t i = i0; i < x->count; i++) {
            for (int k = 0; k < x->n_props; k++) {
                const pprop *pr = &x->props[k];
                double v;
                if (pr->count_type == T_NONE) {
                    if (!read_value(&r, pr->type, &v)) {
                        st = fail(&r, r.p >= r.end ? "file ends early" : "bad number", i);
                        goto done;
                    }
                    if (x == ev) {
                        int role = k == px ? 0 : k == py ? 1 : k == pz ? 2 : -1;
                        if (role >= 0 || (has_n && (k == pn[0] || k == pn[1] || k == pn[2])) ||
                            (has_uv && (k == pu || k == pv))) {
                            if (!isfinite(v)) {
                                st = fail(&r, "non-finite vertex coordinate", i);
                                goto done;
                            }
                            if (fabs(v) > MESH_MAX_COORD) {
                                st = fail(&r, "vertex value beyond the limit of 1e12 in magnitude", i);
                                goto done;
                            }
                        }
                        if (role >= 0)
                            m->positions[3 * i + (size_t)role] = (float)v;
                        else if (has_n && k == pn[0])
                            m->normals[3 * i] = (float)v;
                        else if (has_n && k == pn[1])
                            m->normals[3 * i + 1] = (float)v;
                        else if (has_n && k == pn[2])
                            m->normals[3 * i + 2] = (float)v;
                        else if (has_uv && k == pu)
                            m->uvs[2 * i] = (float)v;
                        else if (has_uv && k == pv)
                            m->uvs[2 * i + 1] = (float)v;
                    }
                    continue;
                }
                double cnt_d;
                if (!read_value(&r, pr->count_type, &cnt_d) || cnt_d < 0) {
                    st = fail(&r, r.p >= r.end ? "file ends early" : "bad list count", i);
                    goto done;
                }
                /* Each list value takes at least its size (binary) or a digit
                 * and a space (ascii): a longer list than the rest of the file
                 * is refused before anything is reserved for it. */
                size_t per = r.format == FMT_ASCII ? 2 : (size_t)type_size[pr->type];
                if (cnt_d > (double)((size_t)(r.end - r.p) / per + 1)) {
                    st = fail(&r, "file ends early (list longer than the rest of the file)", i);
                    goto done;
                }
                size_t cnt = (size_t)cnt_d;
                int is_face = x == ef && k == pf;
                if (is_face && cnt < 3) {
                    st = fail(&r, "face with fewer than 3 vertices", i);
                    goto done;
                }
                if (is_face && !reserve_tris(&tris, &cap, n_tris, cnt)) {
                    st = prism_set_error(err, PRISM_ERR_NOMEM, name, 0, 0, "out of memory");
                    goto done;
                }
                uint32_t first = 0, prev = 0;
                for (size_t j = 0; j < cnt; j++) {
                    if (!read_value(&r, pr->type, &v)) {
                        st = fail(&r, r.p >= r.end ? "file ends early" : "bad list value", i);
                        goto done;
                    }
                    if (!is_face)
                        continue;
                    if (!(v >= 0 && v < (double)nv)) {
                        st = fail(&r, "vertex index out of range", i);
                        goto done;
                    }
                    uint32_t ix = (uint32_t)v;
                    /* Fan: (first, prev, ix) for every corner after the second. */
                    if (j == 0)
                        first = ix;
                    else if (j >= 2) {
                        tris[3 * n_tris] = first;
                        tris[3 * n_tris + 1] = prev;
                        tris[3 * n_tris + 2] = ix;
                        n_tris++;
                    }
                    prev = ix;
                }
            }
        }
    }
    free(m->indices);
    m->indices = tris;
    m->n_triangles = n_tris;
    tris = NULL;
    *out = m;
    m = NULL;
done:
    free(el);
    free(tris);
    mesh_free(m);
    return st;
}
