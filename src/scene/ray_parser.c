/* ray_parser.c - recursive-descent parser for the `.ray` scene format: one
 * function per rule of shared/scenes/sbt/FORMAT.md ("Grammar"), filling a
 * scene (scene.h). Decisions on the format's ambiguities and the extensions
 * (file meshes, texcoords, optics fields) are documented in docs/scene-format.md.
 * Errors are sticky: the first one recorded wins, later rules see end of file. */
#include "ray_parser.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "file_read.h"
#include "ray_lexer.h"
#include "texture.h"

#define PATH_CAP 4096

/* A parsed material block: the material resolved against the parent it was
 * parsed with, plus which table fields it set, so that it can be re-resolved
 * against another parent (per-vertex materials inherit from the mesh's
 * material, which may be given after them). */
typedef struct {
    material m;
    uint64_t set; /* bit i: mfields[i] given; all ones for a named reference */
} mat_block;

typedef struct {
    char *name;
    material m;
} named_material;

typedef struct {
    ray_lexer lx;
    ray_token tok; /* one token of lookahead */
    prism_error e; /* first error; copied to the caller at the end */
    scene *s;
    const char *file;
    const char *dir; /* prefix for relative paths: "" or ends with '/' */
    material defmat; /* the default material of the current scope */
    named_material *named;
    size_t n_named, cap_named;
    texture_cache tex;
    int depth;
} parser;

/* ------------------------------------------------------------------ tokens */

static bool failed(const parser *p) { return p->e.code != PRISM_OK; }

static bool next(parser *p)
{
    if (failed(p)) {
        p->tok.kind = RAY_TOK_EOF;
        return false;
    }
    if (!ray_lexer_next(&p->lx, &p->tok)) {
        p->tok.kind = RAY_TOK_EOF;
        p->tok.len = 0;
        return false;
    }
    return true;
}

static bool error_at(parser *p, prism_status code, int line, int col, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 6)))
#endif
    ;

static bool error_at(parser *p, prism_status code, int line, int col, const char *fmt, ...)
{
    if (failed(p))
        return false;
    char msg[sizeof p->e.msg];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    prism_set_error(&p->e, code, p->file, line, col, "%s", msg);
    return false;
}

/* "expected WHAT, found <current token>" at the current token. */
static bool expected(parser *p, const char *what)
{
    if (failed(p))
        return false;
    char found[96];
    ray_token_describe(&p->tok, found, sizeof found);
    return error_at(p, PRISM_ERR_PARSE, p->tok.line, p->tok.col, "expected %s, found %s", what, found);
}

static bool expect(parser *p, ray_token_kind kind, const char *what)
{
    if (p->tok.kind != kind)
        return expected(p, what);
    return next(p);
}

/* Consumes the token if it has the kind; true when it did. */
static bool accept(parser *p, ray_token_kind kind)
{
    if (p->tok.kind != kind || failed(p))
        return false;
    next(p);
    return true;
}

static bool is_word(const parser *p, const char *w) { return ray_token_is(&p->tok, w); }

static bool number(parser *p, double *out, const char *what)
{
    *out = 0;
    if (p->tok.kind != RAY_TOK_NUMBER)
        return expected(p, what);
    *out = p->tok.number;
    return next(p);
}

/* ( n, n, ... ) with exactly n numbers; arity errors point at the '('. */
static bool tuple(parser *p, double *v, int n, const char *what)
{
    ray_token open = p->tok;
    char buf[128];
    snprintf(buf, sizeof buf, "'(' starting %s", what);
    if (!expect(p, RAY_TOK_LPAREN, buf))
        return false;
    int count = 0;
    if (p->tok.kind != RAY_TOK_RPAREN) {
        for (;;) {
            double x;
            if (!number(p, &x, "a number"))
                return false;
            if (count < n)
                v[count] = x;
            if (count < INT32_MAX)
                count++;
            if (accept(p, RAY_TOK_COMMA))
                continue;
            if (p->tok.kind == RAY_TOK_RPAREN)
                break;
            return expected(p, "',' or ')'");
        }
    }
    if (!next(p))
        return false;
    if (count != n)
        return error_at(p, PRISM_ERR_PARSE, open.line, open.col, "expected %d numbers in %s, found %d", n, what,
                        count);
    return true;
}

static bool vec3_tuple(parser *p, vec3 *out, const char *what)
{
    double v[3];
    if (!tuple(p, v, 3, what))
        return false;
    *out = v3(v[0], v[1], v[2]);
    return true;
}

/* Largest colour component: the course's scenes stay below 10; this bound
 * keeps radiance far from overflow through a few bounces (pixels are float). */
#define RAY_MAX_COLOR 1e6

static bool rgb_tuple(parser *p, rgb *out, const char *what)
{
    ray_token at = p->tok;
    double v[3];
    if (!tuple(p, v, 3, what))
        return false;
    for (int i = 0; i < 3; i++)
        if (!(v[i] >= 0 && v[i] <= RAY_MAX_COLOR))
            return error_at(p, PRISM_ERR_RANGE, at.line, at.col,
                            "expected colour components in [0, %g], found (%g,%g,%g)", RAY_MAX_COLOR, v[0], v[1],
                            v[2]);
    *out = rgb_make(v[0], v[1], v[2]);
    return true;
}

/* `=` after a field name. */
static bool equals(parser *p, const ray_token *key)
{
    char buf[96];
    snprintf(buf, sizeof buf, "'=' after '%.*s'", (int)(key->len > 40 ? 40 : key->len), key->start);
    return expect(p, RAY_TOK_EQUALS, buf);
}

static bool boolean(parser *p, bool *out)
{
    if (is_word(p, "true"))
        *out = true;
    else if (is_word(p, "false"))
        *out = false;
    else
        return expected(p, "true or false");
    return next(p);
}

/* An identifier or a quoted string, copied into buf. */
static bool name_token(parser *p, char *buf, size_t size, const char *what)
{
    if (p->tok.kind != RAY_TOK_IDENT && p->tok.kind != RAY_TOK_STRING)
        return expected(p, what);
    snprintf(buf, size, "%.*s", (int)p->tok.len, p->tok.start);
    return next(p);
}

/* dir + rel unless rel is absolute. */
static bool resolve_path(parser *p, const ray_token *at, const char *rel, char *out)
{
    int n = rel[0] == '/' ? snprintf(out, PATH_CAP, "%s", rel) : snprintf(out, PATH_CAP, "%s%s", p->dir, rel);
    if (n < 0 || n >= PATH_CAP)
        return error_at(p, PRISM_ERR_RANGE, at->line, at->col, "expected a path of at most %d bytes, found a longer one",
                        PATH_CAP - 1);
    return true;
}

static bool nomem(parser *p)
{
    return error_at(p, PRISM_ERR_NOMEM, p->tok.line, p->tok.col, "out of memory");
}

/* ---------------------------------------------------------------- materials */

/* map("file"): loads (once) and returns the texture id in *id. */
static bool texture_map(parser *p, int *id)
{
    if (!expect(p, RAY_TOK_IDENT, "map"))
        return false;
    if (!expect(p, RAY_TOK_LPAREN, "'(' after map"))
        return false;
    ray_token at = p->tok;
    char rel[RAY_MAX_TOKEN + 1], path[PATH_CAP];
    if (!name_token(p, rel, sizeof rel, "a quoted file name"))
        return false;
    if (!resolve_path(p, &at, rel, path))
        return false;
    prism_error terr;
    memset(&terr, 0, sizeof terr);
    *id = texture_cache_load(&p->tex, p->s, path, &terr);
    if (*id < 0)
        return error_at(p, terr.code, at.line, at.col, "expected a readable PNG or BMP texture, found \"%s\" (%s)",
                        rel, terr.msg);
    return expect(p, RAY_TOK_RPAREN, "')' closing map(...)");
}

/* Prism extension: `checker((r,g,b), (r,g,b), n)`, a procedural
 * checkerboard with n squares per unit of (u,v), as on Whitted's floor. */
static bool checker_map(parser *p, int *tex_id)
{
    next(p);
    texture t;
    memset(&t, 0, sizeof t);
    t.kind = TEX_CHECKER;
    ray_token at;
    if (!expect(p, RAY_TOK_LPAREN, "'(' after checker") || !rgb_tuple(p, &t.even, "a colour (r,g,b)") ||
        !expect(p, RAY_TOK_COMMA, "','") || !rgb_tuple(p, &t.odd, "a colour (r,g,b)") ||
        !expect(p, RAY_TOK_COMMA, "','"))
        return false;
    at = p->tok;
    if (!number(p, &t.checks_per_unit, "the number of squares per unit"))
        return false;
    if (!(t.checks_per_unit > 0) || t.checks_per_unit > 1e6)
        return error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected squares per unit in (0, 1e6], found %g",
                        t.checks_per_unit);
    if (!expect(p, RAY_TOK_RPAREN, "')' closing checker(...)"))
        return false;
    int id = scene_add_texture(p->s, &t);
    if (id < 0)
        return nomem(p);
    *tex_id = id;
    return true;
}

static bool parse_color(parser *p, material *m, int i)
{
    if (is_word(p, "map"))
        return texture_map(p, &m->color_map[i]);
    if (is_word(p, "checker"))
        return checker_map(p, &m->color_map[i]);
    m->color_map[i] = -1;
    return rgb_tuple(p, &m->color[i], "a colour (r,g,b)");
}
static void copy_color(material *d, const material *s, int i)
{
    d->color[i] = s->color[i];
    d->color_map[i] = s->color_map[i];
}

static bool parse_scalar(parser *p, material *m, int i)
{
    if (is_word(p, "map"))
        return texture_map(p, &m->scalar_map[i]);
    ray_token at = p->tok;
    double x;
    if (!number(p, &x, "a number or map(\"file\")"))
        return false;
    if (i == MAT_INDEX && !(x > 0))
        return error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected a refractive index > 0, found %g", x);
    m->scalar[i] = x;
    m->scalar_map[i] = -1;
    return true;
}
static void copy_scalar(material *d, const material *s, int i)
{
    d->scalar[i] = s->scalar[i];
    d->scalar_map[i] = s->scalar_map[i];
}

static bool parse_fresnel(parser *p, material *m, int i)
{
    (void)i;
    if (is_word(p, "none"))
        m->fresnel = FRESNEL_NONE;
    else if (is_word(p, "schlick"))
        m->fresnel = FRESNEL_SCHLICK;
    else if (is_word(p, "exact"))
        m->fresnel = FRESNEL_EXACT;
    else
        return expected(p, "none, schlick or exact");
    return next(p);
}
static void copy_fresnel(material *d, const material *s, int i) { (void)i, d->fresnel = s->fresnel; }

static bool parse_model(parser *p, material *m, int i)
{
    (void)i;
    if (is_word(p, "course"))
        m->model = SHADING_COURSE;
    else if (is_word(p, "physical"))
        m->model = SHADING_PHYSICAL;
    else
        return expected(p, "course or physical");
    return next(p);
}
static void copy_model(material *d, const material *s, int i) { (void)i, d->model = s->model; }

static bool parse_index_outside(parser *p, material *m, int i)
{
    (void)i;
    ray_token at = p->tok;
    double x;
    if (!number(p, &x, "a refractive index"))
        return false;
    if (!(x > 0))
        return error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected a refractive index > 0, found %g", x);
    m->index_outside = x;
    return true;
}
static void copy_index_outside(material *d, const material *s, int i) { (void)i, d->index_outside = s->index_outside; }

static bool parse_transmission(parser *p, material *m, int i)
{
    (void)i;
    if (is_word(p, "distance"))
        m->transmission = TRANSMIT_DISTANCE;
    else if (is_word(p, "surface"))
        m->transmission = TRANSMIT_SURFACE;
    else
        return expected(p, "distance or surface");
    return next(p);
}
static void copy_transmission(material *d, const material *s, int i) { (void)i, d->transmission = s->transmission; }

/* Dispersion (Prism extension, docs/scene-format.md): `abbe = V` (with
 * `index` as n_d), `cauchy = (A, B)` (B in um^2), `sellmeier = (B1,B2,B3,
 * C1,C2,C3)` (C in um^2), or `glass = NAME` from the built-in catalogue.
 * The index for RGB paths is resolved when the material is used
 * (finalize_material), since `index` may come before or after `abbe`. */
static bool parse_abbe(parser *p, material *m, int i)
{
    (void)i;
    ray_token at = p->tok;
    double v;
    if (!number(p, &v, "an Abbe number"))
        return false;
    if (!(v > 0))
        return error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected an Abbe number > 0, found %g", v);
    memset(&m->disp, 0, sizeof m->disp);
    m->disp.kind = DISPERSION_ABBE;
    m->disp.c[3] = v;
    return true;
}

static bool parse_cauchy(parser *p, material *m, int i)
{
    (void)i;
    ray_token at = p->tok;
    double c[2];
    if (!tuple(p, c, 2, "Cauchy coefficients (A, B)"))
        return false;
    if (!(c[0] > 0) || c[1] < 0)
        return error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected Cauchy A > 0 and B >= 0, found (%g, %g)",
                        c[0], c[1]);
    memset(&m->disp, 0, sizeof m->disp);
    m->disp.kind = DISPERSION_CAUCHY;
    m->disp.c[0] = c[0], m->disp.c[1] = c[1];
    return true;
}

static bool parse_sellmeier(parser *p, material *m, int i)
{
    (void)i;
    ray_token at = p->tok;
    double c[6];
    if (!tuple(p, c, 6, "Sellmeier coefficients (B1, B2, B3, C1, C2, C3)"))
        return false;
    for (int k = 0; k < 6; k++)
        if (c[k] < 0)
            return error_at(p, PRISM_ERR_RANGE, at.line, at.col,
                            "expected non-negative Sellmeier coefficients, found %g", c[k]);
    memset(&m->disp, 0, sizeof m->disp);
    m->disp.kind = DISPERSION_SELLMEIER;
    memcpy(m->disp.c, c, sizeof c);
    return true;
}

static bool parse_glass(parser *p, material *m, int i)
{
    (void)i;
    if (p->tok.kind != RAY_TOK_IDENT && p->tok.kind != RAY_TOK_STRING)
        return expected(p, "a glass name (BK7, fused_silica, SF11, water, diamond)");
    char name[64];
    snprintf(name, sizeof name, "%.*s", (int)p->tok.len, p->tok.start);
    if (!dispersion_from_glass(name, &m->disp))
        return expected(p, "a glass name (BK7, fused_silica, SF11, water, diamond)");
    return next(p);
}
static void copy_disp(material *d, const material *s, int i) { (void)i, d->disp = s->disp; }

/* Resolves what depends on several fields, once the material is complete. */
static void finalize_material(material *m)
{
    if (m->disp.kind == DISPERSION_ABBE)
        m->disp = dispersion_from_abbe(m->scalar[MAT_INDEX], m->disp.c[3]);
    else if (m->disp.kind != DISPERSION_NONE)
        m->scalar[MAT_INDEX] = dispersion_index(&m->disp, PRISM_LAMBDA_D); /* n_d for RGB paths */
}

/* The material fields: adding one is one line here (plus its parse/copy pair). */
typedef struct {
    const char *name;
    bool (*parse)(parser *p, material *m, int arg); /* reads the value after '=' */
    void (*copy)(material *dst, const material *src, int arg); /* copies what parse wrote */
    int arg;
} material_field;

static const material_field mfields[] = {
    {"emissive", parse_color, copy_color, MAT_KE},
    {"ambient", parse_color, copy_color, MAT_KA},
    {"specular", parse_color, copy_color, MAT_KS},
    {"diffuse", parse_color, copy_color, MAT_KD},
    {"reflective", parse_color, copy_color, MAT_KR},
    {"transmissive", parse_color, copy_color, MAT_KT},
    {"shininess", parse_scalar, copy_scalar, MAT_SHININESS},
    {"index", parse_scalar, copy_scalar, MAT_INDEX},
    /* Prism extensions (docs/scene-format.md). */
    {"fresnel", parse_fresnel, copy_fresnel, 0},
    {"index_outside", parse_index_outside, copy_index_outside, 0},
    {"transmission", parse_transmission, copy_transmission, 0},
    {"abbe", parse_abbe, copy_disp, 0},
    {"cauchy", parse_cauchy, copy_disp, 0},
    {"sellmeier", parse_sellmeier, copy_disp, 0},
    {"glass", parse_glass, copy_disp, 0},
    {"model", parse_model, copy_model, 0},
};
#define N_MFIELDS (sizeof mfields / sizeof mfields[0])
_Static_assert(N_MFIELDS <= 64, "mat_block.set has one bit per material field");
static uint64_t field_bit(const char *name)
{
    for (size_t f = 0; f < N_MFIELDS; f++)
        if (strcmp(mfields[f].name, name) == 0)
            return (uint64_t)1 << f;
    return 0;
}

/* The shading model, unless the block names it (`model = course|physical`):
 * a block that asks for Fresnel (schlick, exact) gets the physical model,
 * `fresnel = none` the course's; otherwise it is inherited. */
static void choose_model(material *m, uint64_t set)
{
    if ((set & field_bit("fresnel")) && !(set & field_bit("model")))
        m->model = m->fresnel == FRESNEL_NONE ? SHADING_COURSE : SHADING_PHYSICAL;
}

static const named_material *find_named(const parser *p, const char *name)
{
    for (size_t i = p->n_named; i-- > 0;)
        if (strcmp(p->named[i].name, name) == 0)
            return &p->named[i];
    return NULL;
}

static bool register_named(parser *p, const char *name, const material *m)
{
    for (size_t i = 0; i < p->n_named; i++)
        if (strcmp(p->named[i].name, name) == 0) {
            p->named[i].m = *m; /* a redefinition replaces the old one */
            return true;
        }
    if (p->n_named == p->cap_named) {
        size_t ncap = p->cap_named ? 2 * p->cap_named : 8;
        named_material *nn = realloc(p->named, ncap * sizeof *nn);
        if (!nn)
            return nomem(p);
        p->named = nn;
        p->cap_named = ncap;
    }
    char *copy = strdup(name);
    if (!copy)
        return nomem(p);
    p->named[p->n_named].name = copy;
    p->named[p->n_named].m = *m;
    p->n_named++;
    return true;
}

/* MAT := '{' mfield* '}' | IDENT (a name given by `name`). */
static bool material_expr(parser *p, const material *parent, mat_block *out)
{
    if (p->tok.kind == RAY_TOK_IDENT || p->tok.kind == RAY_TOK_STRING) {
        ray_token at = p->tok;
        char name[RAY_MAX_TOKEN + 1];
        snprintf(name, sizeof name, "%.*s", (int)at.len, at.start);
        const named_material *nm = find_named(p, name);
        if (!nm)
            return error_at(p, PRISM_ERR_PARSE, at.line, at.col,
                            "expected a material block or the name of a defined material, found '%s'", name);
        out->m = nm->m;
        out->set = ~(uint64_t)0;
        return next(p);
    }
    if (!expect(p, RAY_TOK_LBRACE, "'{' starting a material or a material name"))
        return false;
    out->m = *parent;
    out->set = 0;
    char name[RAY_MAX_TOKEN + 1] = "";
    while (p->tok.kind != RAY_TOK_RBRACE) {
        if (failed(p))
            return false;
        if (accept(p, RAY_TOK_SEMI))
            continue;
        if (is_word(p, "name")) {
            /* Course form `name foo;`; `name = foo;` is accepted too. */
            next(p);
            accept(p, RAY_TOK_EQUALS);
            if (!name_token(p, name, sizeof name, "a material name"))
                return false;
            continue;
        }
        size_t f = 0;
        while (f < N_MFIELDS && !is_word(p, mfields[f].name))
            f++;
        if (f == N_MFIELDS)
            return expected(p, "a material field (emissive, ambient, specular, diffuse, reflective, transmissive, "
                               "shininess, index, name, fresnel, index_outside, transmission, abbe, cauchy, sellmeier, glass, model) "
                               "or '}'");
        ray_token key = p->tok;
        next(p);
        if (!equals(p, &key) || !mfields[f].parse(p, &out->m, mfields[f].arg))
            return false;
        out->set |= (uint64_t)1 << f;
    }
    choose_model(&out->m, out->set);
    if (!next(p))
        return false;
    if (name[0])
        return register_named(p, name, &out->m);
    return true;
}

/* The block's own fields applied to another parent. */
static material resolve_block(const mat_block *b, const material *parent)
{
    if (b->set == ~(uint64_t)0)
        return b->m;
    material m = *parent;
    for (size_t f = 0; f < N_MFIELDS; f++)
        if (b->set & ((uint64_t)1 << f))
            mfields[f].copy(&m, &b->m, mfields[f].arg);
    choose_model(&m, b->set);
    return m;
}

/* `material = MAT opt;` after the keyword: *m = the result. */
static bool material_assignment(parser *p, const ray_token *key, material *m)
{
    mat_block b;
    if (!equals(p, key) || !material_expr(p, m, &b))
        return false;
    *m = b.m;
    accept(p, RAY_TOK_SEMI);
    return !failed(p);
}

/* ------------------------------------------------------------ camera, lights */

static bool camera_block(parser *p)
{
    ray_token kw = p->tok;
    next(p);
    if (!expect(p, RAY_TOK_LBRACE, "'{' after camera"))
        return false;
    camera_desc *c = &p->s->camera;
    bool has_view = false, has_up = false;
    while (p->tok.kind != RAY_TOK_RBRACE) {
        if (failed(p))
            return false;
        if (accept(p, RAY_TOK_SEMI))
            continue;
        ray_token key = p->tok;
        if (is_word(p, "position") || is_word(p, "viewdir") || is_word(p, "updir")) {
            next(p);
            vec3 v;
            ray_token at = p->tok;
            if (!equals(p, &key) || (at = p->tok, !vec3_tuple(p, &v, "a vector (x,y,z)")))
                return false;
            /* The image plane is built from viewdir and updir: a zero (or
             * underflowing) or overflowing length leaves it without a direction. */
            double len2 = v3_length2(v);
            if (!ray_token_is(&key, "position") && !(len2 > 0 && isfinite(len2)))
                return error_at(p, PRISM_ERR_RANGE, at.line, at.col,
                                "expected a non-zero, finite %.*s, found (%g,%g,%g)", (int)key.len,
                                key.start, v.x, v.y, v.z);
            if (ray_token_is(&key, "position")) {
                c->position = v;
            } else if (ray_token_is(&key, "viewdir")) {
                c->look = v, has_view = true;
            } else {
                c->up = v, has_up = true;
            }
        } else if (is_word(p, "fov") || is_word(p, "aspectratio")) {
            next(p);
            ray_token at;
            double x;
            if (!equals(p, &key))
                return false;
            at = p->tok;
            if (!number(p, &x, "a number"))
                return false;
            if (ray_token_is(&key, "fov")) {
                if (!(x > 0 && x < 180))
                    return error_at(p, PRISM_ERR_RANGE, at.line, at.col,
                                    "expected a field of view in (0, 180) degrees, found %g", x);
                c->fov_deg = x;
            } else {
                /* The image height is width / aspect, in 1..65536 pixels. */
                if (!(x > 0))
                    return error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected an aspect ratio > 0, found %g",
                                    x);
                if (!(x >= 1.0 / 65536 && x <= 65536))
                    return error_at(p, PRISM_ERR_RANGE, at.line, at.col,
                                    "expected an aspect ratio in [1/65536, 65536], found %g", x);
                c->aspect = x;
            }
        } else if (is_word(p, "quaternian")) {
            /* Orientation from a unit quaternion (r,i,j,k): look = q(0,0,-1)q*,
             * up = q(0,1,0)q*. The course's own formula is not reproduced. */
            next(p);
            ray_token at;
            double q[4];
            if (!equals(p, &key))
                return false;
            at = p->tok;
            if (!tuple(p, q, 4, "a quaternion (r,i,j,k)"))
                return false;
            double len = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
            if (!(len > 0) || !isfinite(len))
                return error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected a non-zero quaternion, found zero");
            double w = q[0] / len, x = q[1] / len, y = q[2] / len, z = q[3] / len;
            /* Columns of the rotation matrix: -col2 is the view, col1 the up. */
            c->look = v3(-(2 * (x * z + w * y)), -(2 * (y * z - w * x)), -(1 - 2 * (x * x + y * y)));
            c->up = v3(2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x));
            has_view = has_up = true;
        } else {
            return expected(p, "a camera field (position, viewdir, updir, fov, aspectratio, quaternian) or '}'");
        }
        accept(p, RAY_TOK_SEMI);
    }
    if (has_view != has_up)
        return error_at(p, PRISM_ERR_PARSE, p->tok.line, p->tok.col, "expected %s in this camera (line %d), found '}'",
                        has_view ? "updir with viewdir" : "viewdir with updir", kw.line);
    /* updir x viewdir spans the image's horizontal: parallel vectors leave none. */
    double cross2 = v3_length2(v3_cross(c->up, c->look));
    if (!(cross2 > 0 && isfinite(cross2)))
        return error_at(p, PRISM_ERR_RANGE, p->tok.line, p->tok.col,
                        "expected updir not parallel to viewdir in this camera (line %d), found updir (%g,%g,%g) and "
                        "viewdir (%g,%g,%g)",
                        kw.line, c->up.x, c->up.y, c->up.z, c->look.x, c->look.y, c->look.z);
    return next(p);
}

/* point_light, directional_light, ambient_light. */
static bool light_block(parser *p)
{
    ray_token kw = p->tok;
    bool point = ray_token_is(&kw, "point_light"), dir = ray_token_is(&kw, "directional_light");
    char kwname[32];
    snprintf(kwname, sizeof kwname, "%.*s", (int)kw.len, kw.start);
    next(p);
    char buf[64];
    snprintf(buf, sizeof buf, "'{' after %s", kwname);
    if (!expect(p, RAY_TOK_LBRACE, buf))
        return false;
    light l;
    memset(&l, 0, sizeof l);
    l.kind = point ? LIGHT_POINT : LIGHT_DIRECTIONAL;
    l.atten_const = 0, l.atten_linear = 0, l.atten_quad = 1;
    bool has_pos = false, has_color = false;
    ray_token dir_at = p->tok;
    while (p->tok.kind != RAY_TOK_RBRACE) {
        if (failed(p))
            return false;
        if (accept(p, RAY_TOK_SEMI))
            continue;
        ray_token key = p->tok;
        bool is_color = is_word(p, "color") || is_word(p, "colour");
        bool is_pos = (point && is_word(p, "position")) || (dir && is_word(p, "direction"));
        if (is_color || is_pos) {
            bool *seen = is_color ? &has_color : &has_pos;
            if (*seen)
                return error_at(p, PRISM_ERR_PARSE, key.line, key.col, "expected one '%.*s' in %s, found a second",
                                (int)key.len, key.start, kwname);
            *seen = true;
            next(p);
            if (!equals(p, &key))
                return false;
            if (is_color) {
                if (!rgb_tuple(p, &l.color, "a colour (r,g,b)"))
                    return false;
            } else {
                vec3 v;
                dir_at = p->tok;
                if (!vec3_tuple(p, &v, "a vector (x,y,z)"))
                    return false;
                if (point)
                    l.position = v;
                else
                    l.direction = v;
            }
        } else if (dir && is_word(p, "angular_radius")) {
            /* Prism extension: a visible sun disk, in degrees. */
            next(p);
            double deg;
            ray_token at = p->tok;
            if (!equals(p, &key) || !number(p, &deg, "an angle in degrees"))
                return false;
            if (deg < 0 || deg > 90)
                return error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected an angular radius in 0..90 degrees, found %g", deg);
            l.angular_radius = deg * M_PI / 180;
        } else if (point && (is_word(p, "constant_attenuation_coeff") || is_word(p, "linear_attenuation_coeff") ||
                             is_word(p, "quadratic_attenuation_coeff"))) {
            next(p);
            double x;
            ray_token at = p->tok;
            if (!equals(p, &key) || (at = p->tok, !number(p, &x, "a number")))
                return false;
            /* f = min(1, 1/(a + b d + c d^2)) is a fraction only for a, b, c >= 0. */
            if (!(x >= 0))
                return error_at(p, PRISM_ERR_RANGE, at.line, at.col,
                                "expected an attenuation coefficient >= 0, found %g", x);
            if (key.start[0] == 'c')
                l.atten_const = x;
            else if (key.start[0] == 'l')
                l.atten_linear = x;
            else
                l.atten_quad = x;
        } else {
            char what[160];
            snprintf(what, sizeof what, "%s",
                     point ? "a point_light field (position, color, constant_attenuation_coeff, "
                             "linear_attenuation_coeff, quadratic_attenuation_coeff) or '}'"
                     : dir ? "a directional_light field (direction, color, angular_radius) or '}'"
                           : "the ambient_light field color or '}'");
            return expected(p, what);
        }
        accept(p, RAY_TOK_SEMI);
    }
    if ((point || dir) && !has_pos)
        return expected(p, point ? "'position' in point_light" : "'direction' in directional_light");
    if (!has_color)
        return expected(p, point ? "'color' in point_light" : dir ? "'color' in directional_light"
                                                                   : "'color' in ambient_light");
    if (!next(p))
        return false;
    if (!point && !dir) {
        p->s->ambient = rgb_add(p->s->ambient, l.color);
        return true;
    }
    if (dir) {
        if (!(v3_length(l.direction) > 0))
            return error_at(p, PRISM_ERR_RANGE, dir_at.line, dir_at.col,
                            "expected a non-zero light direction, found (0,0,0)");
        l.direction = v3_normalize(l.direction);
    }
    if (scene_add_light(p->s, &l) < 0)
        return nomem(p);
    return true;
}

/* ------------------------------------------------------------------ objects */

static bool add_object(parser *p, object *o, const material *m)
{
    material fm = *m;
    finalize_material(&fm);
    int mid = scene_add_material(p->s, &fm);
    if (mid < 0)
        return nomem(p);
    o->material = (uint32_t)mid;
    if (scene_add_object(p->s, o) < 0)
        return nomem(p);
    return true;
}

/* Fields every object takes: material and name. Returns 1 when handled,
 * 0 when the field is not one of them, -1 on error. */
static int common_field(parser *p, material *m)
{
    ray_token key = p->tok;
    if (is_word(p, "material")) {
        next(p);
        return material_assignment(p, &key, m) ? 1 : -1;
    }
    if (is_word(p, "name")) {
        next(p);
        char name[RAY_MAX_TOKEN + 1];
        if (!equals(p, &key) || !name_token(p, name, sizeof name, "an object name"))
            return -1;
        accept(p, RAY_TOK_SEMI);
        return failed(p) ? -1 : 1;
    }
    return 0;
}

/* sphere, box, square, cylinder, cone { ... } */
static bool simple_object(parser *p, object_kind kind, const transform *xf)
{
    ray_token kw = p->tok;
    char kwname[16];
    snprintf(kwname, sizeof kwname, "%.*s", (int)kw.len, kw.start);
    next(p);
    char buf[64];
    snprintf(buf, sizeof buf, "'{' after %s", kwname);
    if (!expect(p, RAY_TOK_LBRACE, buf))
        return false;
    material m = p->defmat;
    object o;
    memset(&o, 0, sizeof o);
    o.kind = kind;
    o.xf = *xf;
    o.capped = true;
    o.r_bottom = 1, o.r_top = 0, o.height = 1;
    while (p->tok.kind != RAY_TOK_RBRACE) {
        if (failed(p))
            return false;
        if (accept(p, RAY_TOK_SEMI))
            continue;
        int c = common_field(p, &m);
        if (c < 0)
            return false;
        if (c > 0)
            continue;
        ray_token key = p->tok;
        bool cone = kind == OBJ_CONE;
        if ((kind == OBJ_CYLINDER || cone) && is_word(p, "capped")) {
            next(p);
            if (!equals(p, &key) || !boolean(p, &o.capped))
                return false;
        } else if (cone && (is_word(p, "bottom_radius") || is_word(p, "top_radius") || is_word(p, "height"))) {
            next(p);
            if (!equals(p, &key))
                return false;
            ray_token at = p->tok;
            double x;
            if (!number(p, &x, "a number"))
                return false;
            if (key.start[0] == 'b')
                o.r_bottom = x;
            else if (key.start[0] == 't')
                o.r_top = x;
            else if (x > 0)
                o.height = x;
            else
                return error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected a cone height > 0, found %g", x);
        } else {
            const char *what = cone ? "a cone field (material, name, bottom_radius, top_radius, height, capped) or '}'"
                               : kind == OBJ_CYLINDER ? "a cylinder field (material, name, capped) or '}'"
                                                      : "an object field (material, name) or '}'";
            return expected(p, what);
        }
        accept(p, RAY_TOK_SEMI);
    }
    if (!next(p))
        return false;
    /* The course clamps cone radii so that the quadric never degenerates. */
    if (o.r_bottom < 1e-4)
        o.r_bottom = 1e-4;
    if (o.r_top < 1e-4)
        o.r_top = 1e-4;
    return add_object(p, &o, &m);
}

/* ----------------------------------------------------------------- trimesh */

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
        return nomem(p);
    void *a = realloc(*arr, ncap * elem);
    if (!a)
        return nomem(p);
    *arr = a;
    *cap = ncap;
    return true;
}

static bool list_too_long(parser *p, const char *what)
{
    return error_at(p, PRISM_ERR_RANGE, p->tok.line, p->tok.col, "expected at most %u %s, found more",
                    (unsigned)RAY_MAX_LIST, what);
}

/* '(' item, item, ... ')' calling item(p, d) for each. */
static bool list(parser *p, trimesh_data *d, bool (*item)(parser *, trimesh_data *), const char *what)
{
    char buf[96];
    snprintf(buf, sizeof buf, "'(' starting the list of %s", what);
    if (!expect(p, RAY_TOK_LPAREN, buf))
        return false;
    if (accept(p, RAY_TOK_RPAREN))
        return true;
    for (;;) {
        if (!item(p, d))
            return false;
        if (accept(p, RAY_TOK_COMMA))
            continue;
        if (p->tok.kind == RAY_TOK_RPAREN)
            return next(p);
        return expected(p, "',' or ')'");
    }
}

/* Mesh values are stored in float and multiplied pairwise by the triangle
 * test: the same cap as the PLY and OBJ loaders (ply.c, MESH_MAX_COORD). */
static bool float_range(parser *p, const ray_token *at, const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (fabs(v[i]) > 1e12)
            return error_at(p, PRISM_ERR_RANGE, at->line, at->col,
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
    if (!tuple(p, v, arity, what) || !float_range(p, &at, v, arity))
        return false;
    (*n)++;
    return true;
}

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
    if (!material_expr(p, &p->defmat, &d->vmats[d->n_vmats]))
        return false;
    d->n_vmats++;
    return true;
}

/* ( i, j, k [, l ...] ): indices are checked against the points at '}'. */
static bool face_item(parser *p, trimesh_data *d)
{
    if (d->n_faces >= RAY_MAX_LIST)
        return list_too_long(p, "faces");
    ray_token open = p->tok;
    if (!expect(p, RAY_TOK_LPAREN, "'(' starting a face (i,j,k,...)"))
        return false;
    uint32_t count = 0;
    for (;;) {
        ray_token at = p->tok;
        double x;
        if (!number(p, &x, "a vertex index"))
            return false;
        if (x < 0)
            return error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected a vertex index >= 0, found %.*s",
                            (int)at.len, at.start);
        if (x != floor(x) || x >= (double)UINT32_MAX)
            return error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected an integer vertex index, found %.*s",
                            (int)at.len, at.start);
        if (count >= RAY_MAX_POLYGON)
            return error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected at most %u vertices in a face, found more",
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
        if (accept(p, RAY_TOK_COMMA))
            continue;
        if (p->tok.kind == RAY_TOK_RPAREN)
            break;
        return expected(p, "',' or ')'");
    }
    if (!next(p))
        return false;
    if (count < 3)
        return error_at(p, PRISM_ERR_PARSE, open.line, open.col, "expected at least 3 vertex indices in a face, found %u",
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
    return error_at(p, PRISM_ERR_PARSE, d->at[which].line, d->at[which].col,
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

/* Builds the mesh from the lists at the closing brace. */
static bool trimesh_finish(parser *p, trimesh_data *d, const material *m, const transform *xf)
{
    mesh *me = NULL;
    size_t nv;
    if (d->file_mesh) {
        me = d->file_mesh;
        d->file_mesh = NULL;
        nv = me->n_vertices;
        if (!count_matches(p, d, TM_MATERIALS, d->n_vmats, nv, "materials")) {
            mesh_free(me);
            return false;
        }
    } else {
        nv = d->n_pts;
        if (!count_matches(p, d, TM_NORMALS, d->n_normals, nv, "normals") ||
            !count_matches(p, d, TM_TEXCOORDS, d->n_uvs, nv, "texture coordinates") ||
            !count_matches(p, d, TM_MATERIALS, d->n_vmats, nv, "materials"))
            return false;
        for (size_t i = 0; i < d->n_idx; i++) {
            if (d->idx[i] >= nv) {
                int line, col;
                ray_lexer_position(&p->lx, d->idx_at[i], &line, &col);
                return error_at(p, PRISM_ERR_RANGE, line, col,
                                "expected a vertex index below %zu (the number of points), found %u", nv,
                                (unsigned)d->idx[i]);
            }
        }
        /* Fan triangulation from each face's first vertex; degenerate
         * triangles (repeated vertex or zero area in float) are dropped. */
        float *pos = malloc((nv ? nv : 1) * 3 * sizeof(float));
        if (!pos)
            return nomem(p);
        for (size_t i = 0; i < 3 * nv; i++)
            pos[i] = (float)d->pts[i];
        size_t n_tri = 0, k = 0;
        for (size_t f = 0; f < d->n_faces; f++) {
            n_tri += d->face_len[f] - 2;
            k += d->face_len[f];
        }
        uint32_t *tri = malloc((n_tri ? n_tri : 1) * 3 * sizeof(uint32_t));
        if (!tri) {
            free(pos);
            return nomem(p);
        }
        size_t nt = 0;
        k = 0;
        for (size_t f = 0; f < d->n_faces; f++) {
            const uint32_t *fi = d->idx + k;
            for (uint32_t j = 1; j + 1 < d->face_len[f]; j++) {
                uint32_t a = fi[0], b = fi[j], c = fi[j + 1];
                if (a == b || b == c || a == c)
                    continue;
                const float *pa = pos + 3 * a, *pb = pos + 3 * b, *pc = pos + 3 * c;
                double e1[3] = {pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]};
                double e2[3] = {pc[0] - pa[0], pc[1] - pa[1], pc[2] - pa[2]};
                double cx = e1[1] * e2[2] - e1[2] * e2[1], cy = e1[2] * e2[0] - e1[0] * e2[2],
                       cz = e1[0] * e2[1] - e1[1] * e2[0];
                if (cx == 0 && cy == 0 && cz == 0)
                    continue;
                tri[3 * nt] = a, tri[3 * nt + 1] = b, tri[3 * nt + 2] = c;
                nt++;
            }
            k += d->face_len[f];
        }
        me = mesh_create(nv, nt);
        if (!me) {
            free(pos);
            free(tri);
            return nomem(p);
        }
        memcpy(me->positions, pos, nv * 3 * sizeof(float));
        memcpy(me->indices, tri, nt * 3 * sizeof(uint32_t));
        free(pos);
        free(tri);
        if (d->seen[TM_NORMALS] && nv) {
            me->normals = malloc(nv * 3 * sizeof(float));
            if (!me->normals) {
                mesh_free(me);
                return nomem(p);
            }
            for (size_t i = 0; i < 3 * nv; i++)
                me->normals[i] = (float)d->normals[i];
        }
        if (d->seen[TM_TEXCOORDS] && nv) {
            me->uvs = malloc(nv * 2 * sizeof(float));
            if (!me->uvs) {
                mesh_free(me);
                return nomem(p);
            }
            for (size_t i = 0; i < 2 * nv; i++)
                me->uvs[i] = (float)d->uvs[i];
        }
    }
    /* A mesh with no triangles left draws nothing: it is not added. */
    if (me->n_triangles == 0) {
        mesh_free(me);
        return true;
    }
    if (d->gennormals && !course_vertex_normals(me)) {
        mesh_free(me);
        return nomem(p);
    }
    if (d->seen[TM_MATERIALS] && nv) {
        me->vertex_material = malloc(nv * sizeof(uint32_t));
        if (!me->vertex_material) {
            mesh_free(me);
            return nomem(p);
        }
        for (size_t i = 0; i < nv; i++) {
            material vm = resolve_block(&d->vmats[i], m);
            finalize_material(&vm);
            int id = scene_add_material(p->s, &vm);
            if (id < 0) {
                mesh_free(me);
                return nomem(p);
            }
            me->vertex_material[i] = (uint32_t)id;
        }
    }
    int mi = scene_add_mesh(p->s, me);
    if (mi < 0) {
        mesh_free(me);
        return nomem(p);
    }
    object o;
    memset(&o, 0, sizeof o);
    o.kind = OBJ_MESH;
    o.xf = *xf;
    o.mesh = (uint32_t)mi;
    return add_object(p, &o, m);
}

static bool trimesh_file(parser *p, trimesh_data *d)
{
    ray_token at = p->tok;
    char rel[RAY_MAX_TOKEN + 1], path[PATH_CAP];
    if (!name_token(p, rel, sizeof rel, "a quoted mesh file name") || !resolve_path(p, &at, rel, path))
        return false;
    prism_error merr;
    memset(&merr, 0, sizeof merr);
    mesh *me = NULL;
    if (prism_mesh_load(path, &me, &merr) != PRISM_OK) {
        char where[64] = "";
        if (merr.line > 0)
            snprintf(where, sizeof where, " at %d:%d", merr.line, merr.col > 0 ? merr.col : 1);
        return error_at(p, merr.code ? merr.code : PRISM_ERR_IO, at.line, at.col,
                        "expected a readable PLY or OBJ mesh, found \"%s\" (%s%s)", rel, merr.msg, where);
    }
    mesh_free(d->file_mesh);
    d->file_mesh = me;
    return true;
}

static bool trimesh(parser *p, const transform *xf)
{
    next(p);
    if (!expect(p, RAY_TOK_LBRACE, "'{' after trimesh"))
        return false;
    material m = p->defmat;
    trimesh_data d;
    memset(&d, 0, sizeof d);
    static const char *const lists[] = {"points", "faces", "normals", "texcoords", "materials", "file"};
    bool ok = true;
    while (ok && p->tok.kind != RAY_TOK_RBRACE) {
        if (failed(p)) {
            ok = false;
            break;
        }
        if (accept(p, RAY_TOK_SEMI))
            continue;
        int c = common_field(p, &m);
        if (c < 0) {
            ok = false;
            break;
        }
        if (c > 0)
            continue;
        ray_token key = p->tok;
        if (is_word(p, "gennormals")) {
            d.gennormals = true;
            next(p);
            accept(p, RAY_TOK_SEMI);
            continue;
        }
        int which = -1;
        for (int i = 0; i < 6; i++)
            if (is_word(p, lists[i]))
                which = i;
        if (which < 0) {
            ok = expected(p, "a trimesh field (points, faces, normals, materials, gennormals, texcoords, file, "
                             "material, name) or '}'");
            break;
        }
        if (d.seen[which]) {
            ok = error_at(p, PRISM_ERR_PARSE, key.line, key.col, "expected one '%s' in trimesh, found a second",
                          lists[which]);
            break;
        }
        bool geometry_list = which == TM_POINTS || which == TM_FACES || which == TM_NORMALS || which == TM_TEXCOORDS;
        if ((which == TM_FILE && (d.seen[TM_POINTS] || d.seen[TM_FACES] || d.seen[TM_NORMALS] ||
                                  d.seen[TM_TEXCOORDS])) ||
            (geometry_list && d.seen[TM_FILE])) {
            ok = error_at(p, PRISM_ERR_PARSE, key.line, key.col,
                          "expected either file or points/faces/normals/texcoords in trimesh, found both");
            break;
        }
        d.seen[which] = true;
        d.at[which] = key;
        next(p);
        if (!equals(p, &key)) {
            ok = false;
            break;
        }
        switch (which) {
        case TM_POINTS: ok = list(p, &d, point_item, "points"); break;
        case TM_FACES: ok = list(p, &d, face_item, "faces"); break;
        case TM_NORMALS: ok = list(p, &d, normal_item, "normals"); break;
        case TM_TEXCOORDS: ok = list(p, &d, uv_item, "texture coordinates"); break;
        case TM_MATERIALS: ok = list(p, &d, material_item, "materials"); break;
        default: ok = trimesh_file(p, &d); break;
        }
        if (ok)
            accept(p, RAY_TOK_SEMI);
        ok = ok && !failed(p);
    }
    if (ok) {
        ok = next(p) && trimesh_finish(p, &d, &m, xf);
    }
    trimesh_data_free(&d);
    return ok;
}

/* ------------------------------------------------------- elements, transforms */

static bool element(parser *p, const transform *xf);

static bool comma(parser *p) { return expect(p, RAY_TOK_COMMA, "','"); }

/* The element argument of a transform and the closing ')'. */
static bool transformed(parser *p, const transform *parent, const transform *local)
{
    transform t = xf_compose(parent, local);
    if (!element(p, &t))
        return false;
    return expect(p, RAY_TOK_RPAREN, "')' closing the transform");
}

static bool transform_element(parser *p, const transform *xf)
{
    ray_token kw = p->tok;
    next(p);
    if (!expect(p, RAY_TOK_LPAREN, "'('"))
        return false;
    transform local;
    double v[4];
    if (ray_token_is(&kw, "translate")) {
        for (int i = 0; i < 3; i++)
            if (!number(p, &v[i], "a number") || !comma(p))
                return false;
        local = xf_translate(v3(v[0], v[1], v[2]));
    } else if (ray_token_is(&kw, "rotate")) {
        for (int i = 0; i < 4; i++)
            if (!number(p, &v[i], "a number") || !comma(p))
                return false;
        if (!(v3_length(v3(v[0], v[1], v[2])) > 0) || !isfinite(v3_length(v3(v[0], v[1], v[2]))))
            return error_at(p, PRISM_ERR_RANGE, kw.line, kw.col, "expected a non-zero rotation axis, found (0,0,0)");
        local = xf_rotate(v3(v[0], v[1], v[2]), v[3]);
    } else if (ray_token_is(&kw, "scale")) {
        if (!number(p, &v[0], "a number") || !comma(p))
            return false;
        v[1] = v[2] = v[0];
        if (p->tok.kind == RAY_TOK_NUMBER) {
            if (!number(p, &v[1], "a number") || !comma(p) || !number(p, &v[2], "a number") || !comma(p))
                return false;
        }
        if (v[0] == 0 || v[1] == 0 || v[2] == 0)
            return error_at(p, PRISM_ERR_RANGE, kw.line, kw.col,
                            "expected non-zero scale factors, found (%g,%g,%g): the transform would be singular",
                            v[0], v[1], v[2]);
        local = xf_scale(v3(v[0], v[1], v[2]));
    } else { /* transform: four rows */
        affine a;
        double rows[4][4];
        ray_token first = p->tok;
        for (int r = 0; r < 4; r++)
            if (!tuple(p, rows[r], 4, "a matrix row (a,b,c,d)") || !comma(p))
                return false;
        if (rows[3][0] != 0 || rows[3][1] != 0 || rows[3][2] != 0 || rows[3][3] != 1)
            return error_at(p, PRISM_ERR_RANGE, first.line, first.col,
                            "expected (0,0,0,1) as the 4th row of an affine transform, found (%g,%g,%g,%g)",
                            rows[3][0], rows[3][1], rows[3][2], rows[3][3]);
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 4; c++)
                a.m[r][c] = rows[r][c];
        if (!xf_from_affine(&a, &local))
            return error_at(p, PRISM_ERR_RANGE, first.line, first.col,
                            "expected an invertible matrix, found a singular one");
    }
    return transformed(p, xf, &local);
}

/* '{' (element | material = MAT | ';')* '}': the group's material default
 * ends with the group. */
static bool group(parser *p, const transform *xf)
{
    next(p);
    material saved = p->defmat;
    while (p->tok.kind != RAY_TOK_RBRACE) {
        if (failed(p))
            return false;
        if (accept(p, RAY_TOK_SEMI))
            continue;
        if (is_word(p, "material")) {
            ray_token key = p->tok;
            next(p);
            if (!material_assignment(p, &key, &p->defmat))
                return false;
            continue;
        }
        if (p->tok.kind == RAY_TOK_EOF)
            return expected(p, "'}' closing the group");
        if (!element(p, xf))
            return false;
    }
    p->defmat = saved;
    return next(p);
}

static bool element(parser *p, const transform *xf)
{
    if (p->depth >= RAY_MAX_DEPTH)
        return error_at(p, PRISM_ERR_RANGE, p->tok.line, p->tok.col,
                        "expected transforms and groups nested at most %d deep, found deeper", RAY_MAX_DEPTH);
    p->depth++;
    bool ok;
    if (p->tok.kind == RAY_TOK_LBRACE)
        ok = group(p, xf);
    else if (is_word(p, "sphere"))
        ok = simple_object(p, OBJ_SPHERE, xf);
    else if (is_word(p, "box"))
        ok = simple_object(p, OBJ_BOX, xf);
    else if (is_word(p, "square"))
        ok = simple_object(p, OBJ_SQUARE, xf);
    else if (is_word(p, "cylinder"))
        ok = simple_object(p, OBJ_CYLINDER, xf);
    else if (is_word(p, "cone"))
        ok = simple_object(p, OBJ_CONE, xf);
    else if (is_word(p, "trimesh") || is_word(p, "polymesh"))
        ok = trimesh(p, xf);
    else if (is_word(p, "translate") || is_word(p, "rotate") || is_word(p, "scale") || is_word(p, "transform"))
        ok = transform_element(p, xf);
    else
        ok = expected(p, "a geometry (sphere, box, square, cylinder, cone, trimesh, polymesh), a transform "
                         "(translate, rotate, scale, transform) or '{'");
    p->depth--;
    if (ok)
        accept(p, RAY_TOK_SEMI);
    return ok && !failed(p);
}

/* ---------------------------------------------------------------- the file */

/* Prism extension: `background { color = (r,g,b); }`, what escaping rays
 * see without a cube map (the course's is black). */
static bool background_block(parser *p)
{
    next(p);
    if (!expect(p, RAY_TOK_LBRACE, "'{' after background"))
        return false;
    bool seen = false;
    while (p->tok.kind != RAY_TOK_RBRACE) {
        if (failed(p))
            return false;
        if (accept(p, RAY_TOK_SEMI))
            continue;
        ray_token key = p->tok;
        if (seen || !(is_word(p, "color") || is_word(p, "colour")))
            return expected(p, seen ? "'}' after the background colour" : "the background field color or '}'");
        next(p);
        if (!equals(p, &key) || !rgb_tuple(p, &p->s->background, "a colour (r,g,b)"))
            return false;
        seen = true;
    }
    if (!seen)
        return expected(p, "'color' in background");
    return next(p);
}

static bool item(parser *p)
{
    if (accept(p, RAY_TOK_SEMI))
        return true;
    if (is_word(p, "background"))
        return background_block(p);
    if (is_word(p, "camera"))
        return camera_block(p);
    if (is_word(p, "point_light") || is_word(p, "directional_light") || is_word(p, "ambient_light"))
        return light_block(p);
    if (is_word(p, "material")) {
        ray_token key = p->tok;
        next(p);
        return material_assignment(p, &key, &p->defmat);
    }
    if (p->tok.kind == RAY_TOK_LBRACE || is_word(p, "sphere") || is_word(p, "box") || is_word(p, "square") ||
        is_word(p, "cylinder") || is_word(p, "cone") || is_word(p, "trimesh") || is_word(p, "polymesh") ||
        is_word(p, "translate") || is_word(p, "rotate") || is_word(p, "scale") || is_word(p, "transform")) {
        transform id = xf_identity();
        return element(p, &id);
    }
    return expected(p, "a camera, a light (point_light, directional_light, ambient_light), 'material =', a "
                       "background, a geometry, a transform or a group");
}

static bool header(parser *p)
{
    if (!next(p) || !ray_token_is(&p->tok, "SBT-raytracer")) {
        /* Whatever the first bytes are, the message says what is wrong. */
        char found[96] = "bytes that are not .ray tokens";
        if (!failed(p))
            ray_token_describe(&p->tok, found, sizeof found);
        size_t i = 0;
        while (i < p->lx.len && strchr(" \t\r\n", p->lx.src[i]))
            i++;
        if (failed(p) && i < p->lx.len && p->lx.src[i] == '/')
            return false; /* an unterminated comment: its own error is clearer */
        int line = p->tok.line ? p->tok.line : 1, col = p->tok.col ? p->tok.col : 1;
        memset(&p->e, 0, sizeof p->e);
        return error_at(p, PRISM_ERR_PARSE, line, col,
                        "expected the header 'SBT-raytracer 1.0' of a .ray scene, found %s", found);
    }
    next(p);
    ray_token at = p->tok;
    double version;
    if (!number(p, &version, "a format version number after SBT-raytracer"))
        return false;
    if (version > 1.1)
        return error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected format version at most 1.1, found %.*s",
                        (int)at.len, at.start);
    return true;
}

prism_status ray_parse_buffer(const char *text, size_t len, const char *name, const char *base_dir, scene **out,
                              prism_error *err)
{
    if (!out || (!text && len))
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, name, 0, 0, "ray_parse_buffer: NULL argument");
    *out = NULL;
    parser *p = calloc(1, sizeof *p);
    if (!p)
        return prism_set_error(err, PRISM_ERR_NOMEM, name, 0, 0, "out of memory");
    p->file = name ? name : "";
    p->dir = base_dir ? base_dir : "";
    ray_lexer_init(&p->lx, text ? text : "", len, p->file, &p->e);
    p->defmat = material_default();
    texture_cache_init(&p->tex);
    p->s = scene_create();
    if (!p->s)
        nomem(p);
    else if (len > RAY_MAX_FILE_BYTES)
        error_at(p, PRISM_ERR_RANGE, 0, 0, "expected a scene of at most %u bytes, found %zu bytes",
                 (unsigned)RAY_MAX_FILE_BYTES, len);
    else if (header(p))
        while (p->tok.kind != RAY_TOK_EOF && item(p))
            ;
    prism_status st = p->e.code;
    if (st != PRISM_OK) {
        if (err && err->code == PRISM_OK)
            *err = p->e;
        scene_free(p->s);
    } else {
        *out = p->s;
    }
    for (size_t i = 0; i < p->n_named; i++)
        free(p->named[i].name);
    free(p->named);
    texture_cache_free(&p->tex);
    free(p);
    return st;
}

/* The directory part of path including its '/', or "" when there is none. */
static void dir_of(const char *path, char *dir, size_t size)
{
    const char *slash = path ? strrchr(path, '/') : NULL;
    size_t n = slash ? (size_t)(slash - path) + 1 : 0;
    if (n >= size)
        n = 0;
    memcpy(dir, path, n);
    dir[n] = '\0';
}

prism_status ray_parse_string(const char *text, const char *name, scene **out, prism_error *err)
{
    char dir[PATH_CAP];
    dir_of(name, dir, sizeof dir);
    return ray_parse_buffer(text, text ? strlen(text) : 0, name, dir, out, err);
}

prism_status ray_parse_file(const char *path, scene **out, prism_error *err)
{
    if (!path || !out)
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, "", 0, 0, "ray_parse_file: NULL argument");
    *out = NULL;
    char *buf;
    size_t n;
    prism_status st = read_regular_file(path, "scene", RAY_MAX_FILE_BYTES, &buf, &n, err);
    if (st)
        return st;
    char dir[PATH_CAP];
    dir_of(path, dir, sizeof dir);
    st = ray_parse_buffer(buf, n, path, dir, out, err);
    free(buf);
    return st;
}
