/* ray_parser_material.c - material blocks of the .ray format: the field
 * table (course fields and Prism's optics extensions), the dispersion syntax
 * (abbe, cauchy, sellmeier, glass), texture and checker maps, inheritance
 * from the scope's default and named materials (docs/scene-format.md). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ray_parser_private.h"

/* map("file"): loads (once) and returns the texture id in *id. */
static bool texture_map(parser *p, int *id)
{
    if (!rp_expect(p, RAY_TOK_IDENT, "map"))
        return false;
    if (!rp_expect(p, RAY_TOK_LPAREN, "'(' after map"))
        return false;
    ray_token at = p->tok;
    char rel[RAY_MAX_TOKEN + 1], path[PATH_CAP];
    if (!rp_name_token(p, rel, sizeof rel, "a quoted file name"))
        return false;
    if (!rp_resolve_path(p, &at, rel, path))
        return false;
    prism_error terr;
    memset(&terr, 0, sizeof terr);
    *id = texture_cache_load(&p->tex, p->s, path, &terr);
    if (*id < 0 && terr.code == PRISM_ERR_LIMIT)
        return rp_error_at(p, terr.code, at.line, at.col, "texture \"%s\": %s", rel, terr.msg);
    if (*id < 0)
        return rp_error_at(p, terr.code, at.line, at.col, "expected a readable PNG or BMP texture, found \"%s\" (%s)",
                        rel, terr.msg);
    return rp_expect(p, RAY_TOK_RPAREN, "')' closing map(...)");
}

/* Prism extension: `checker((r,g,b), (r,g,b), n)`, a procedural
 * checkerboard with n squares per unit of (u,v), as on Whitted's floor. */
static bool checker_map(parser *p, int *tex_id)
{
    rp_next(p);
    texture t;
    memset(&t, 0, sizeof t);
    t.kind = TEX_CHECKER;
    ray_token at;
    if (!rp_expect(p, RAY_TOK_LPAREN, "'(' after checker") || !rp_rgb_tuple(p, &t.even, "a colour (r,g,b)") ||
        !rp_expect(p, RAY_TOK_COMMA, "','") || !rp_rgb_tuple(p, &t.odd, "a colour (r,g,b)") ||
        !rp_expect(p, RAY_TOK_COMMA, "','"))
        return false;
    at = p->tok;
    if (!rp_number(p, &t.checks_per_unit, "the number of squares per unit"))
        return false;
    if (!(t.checks_per_unit > 0) || t.checks_per_unit > 1e6)
        return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected squares per unit in (0, 1e6], found %g",
                        t.checks_per_unit);
    if (!rp_expect(p, RAY_TOK_RPAREN, "')' closing checker(...)"))
        return false;
    int id = scene_add_texture(p->s, &t);
    if (id < 0)
        return rp_nomem(p);
    *tex_id = id;
    return true;
}

static bool parse_color(parser *p, material *m, int i)
{
    if (rp_is_word(p, "map"))
        return texture_map(p, &m->color_map[i]);
    if (rp_is_word(p, "checker"))
        return checker_map(p, &m->color_map[i]);
    m->color_map[i] = -1;
    return rp_rgb_tuple(p, &m->color[i], "a colour (r,g,b)");
}
static void copy_color(material *d, const material *s, int i)
{
    d->color[i] = s->color[i];
    d->color_map[i] = s->color_map[i];
}

static bool parse_scalar(parser *p, material *m, int i)
{
    if (rp_is_word(p, "map"))
        return texture_map(p, &m->scalar_map[i]);
    ray_token at = p->tok;
    double x;
    if (!rp_number(p, &x, "a number or map(\"file\")"))
        return false;
    if (i == MAT_INDEX && !(x > 0))
        return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected a refractive index > 0, found %g", x);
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
    if (rp_is_word(p, "none"))
        m->fresnel = FRESNEL_NONE;
    else if (rp_is_word(p, "schlick"))
        m->fresnel = FRESNEL_SCHLICK;
    else if (rp_is_word(p, "exact"))
        m->fresnel = FRESNEL_EXACT;
    else
        return rp_expected(p, "none, schlick or exact");
    return rp_next(p);
}
static void copy_fresnel(material *d, const material *s, int i) { (void)i, d->fresnel = s->fresnel; }

static bool parse_model(parser *p, material *m, int i)
{
    (void)i;
    if (rp_is_word(p, "course"))
        m->model = SHADING_COURSE;
    else if (rp_is_word(p, "physical"))
        m->model = SHADING_PHYSICAL;
    else
        return rp_expected(p, "course or physical");
    return rp_next(p);
}
static void copy_model(material *d, const material *s, int i) { (void)i, d->model = s->model; }

static bool parse_index_outside(parser *p, material *m, int i)
{
    (void)i;
    ray_token at = p->tok;
    double x;
    if (!rp_number(p, &x, "a refractive index"))
        return false;
    if (!(x > 0))
        return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected a refractive index > 0, found %g", x);
    m->index_outside = x;
    return true;
}
static void copy_index_outside(material *d, const material *s, int i) { (void)i, d->index_outside = s->index_outside; }

static bool parse_transmission(parser *p, material *m, int i)
{
    (void)i;
    if (rp_is_word(p, "distance"))
        m->transmission = TRANSMIT_DISTANCE;
    else if (rp_is_word(p, "surface"))
        m->transmission = TRANSMIT_SURFACE;
    else
        return rp_expected(p, "distance or surface");
    return rp_next(p);
}
static void copy_transmission(material *d, const material *s, int i) { (void)i, d->transmission = s->transmission; }

/* Dispersion (Prism extension, docs/scene-format.md): `abbe = V` (with
 * `index` as n_d), `cauchy = (A, B)` (B in um^2), `sellmeier = (B1,B2,B3,
 * C1,C2,C3)` (C in um^2), or `glass = NAME` from the built-in catalogue.
 * The index for RGB paths is resolved when the material is used
 * (rp_finalize_material), since `index` may come before or after `abbe`. */
static bool parse_abbe(parser *p, material *m, int i)
{
    (void)i;
    ray_token at = p->tok;
    double v;
    if (!rp_number(p, &v, "an Abbe number"))
        return false;
    if (!(v > 0))
        return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected an Abbe number > 0, found %g", v);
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
    if (!rp_tuple(p, c, 2, "Cauchy coefficients (A, B)"))
        return false;
    if (!(c[0] > 0) || c[1] < 0)
        return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected Cauchy A > 0 and B >= 0, found (%g, %g)",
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
    if (!rp_tuple(p, c, 6, "Sellmeier coefficients (B1, B2, B3, C1, C2, C3)"))
        return false;
    for (int k = 0; k < 6; k++)
        if (c[k] < 0)
            return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col,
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
        return rp_expected(p, "a glass name (BK7, fused_silica, SF11, water, diamond)");
    char name[64];
    snprintf(name, sizeof name, "%.*s", (int)p->tok.len, p->tok.start);
    if (!dispersion_from_glass(name, &m->disp))
        return rp_expected(p, "a glass name (BK7, fused_silica, SF11, water, diamond)");
    return rp_next(p);
}
static void copy_disp(material *d, const material *s, int i) { (void)i, d->disp = s->disp; }

/* Resolves what depends on several fields, once the material is complete. */
void rp_finalize_material(material *m)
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

static uint64_t field_bit(bool (*parse)(parser *, material *, int))
{
    for (size_t f = 0; f < N_MFIELDS; f++)
        if (mfields[f].parse == parse)
            return (uint64_t)1 << f;
    return 0;
}

/* The shading model, unless the block names it (`model = course|physical`):
 * a block that asks for Fresnel (schlick, exact) gets the physical model,
 * `fresnel = none` the course's; otherwise it is inherited. */
static void choose_model(material *m, uint64_t set)
{
    if ((set & field_bit(parse_fresnel)) && !(set & field_bit(parse_model)))
        m->model = m->fresnel == FRESNEL_NONE ? SHADING_COURSE : SHADING_PHYSICAL;
}

static const char *named_name(const void *user, uint32_t i) { return ((const parser *)user)->named[i].name; }

static const named_material *find_named(const parser *p, const char *name)
{
    long i = name_table_find(&p->named_index, name, named_name, p);
    return i < 0 ? NULL : &p->named[i];
}

static bool register_named(parser *p, const char *name, const material *m)
{
    named_material *old = (named_material *)find_named(p, name);
    if (old) {
        old->m = *m; /* a redefinition replaces the old one */
        return true;
    }
    if (p->n_named == p->cap_named) {
        size_t ncap = p->cap_named ? 2 * p->cap_named : 8;
        named_material *nn = realloc(p->named, ncap * sizeof *nn);
        if (!nn)
            return rp_nomem(p);
        p->named = nn;
        p->cap_named = ncap;
    }
    char *copy = strdup(name);
    if (!copy || !name_table_insert(&p->named_index, copy, (uint32_t)p->n_named)) {
        free(copy);
        return rp_nomem(p);
    }
    p->named[p->n_named].name = copy;
    p->named[p->n_named].m = *m;
    p->n_named++;
    return true;
}

/* MAT := '{' mfield* '}' | IDENT (a name given by `name`). */
bool rp_material_expr(parser *p, const material *parent, mat_block *out)
{
    if (p->tok.kind == RAY_TOK_IDENT || p->tok.kind == RAY_TOK_STRING) {
        ray_token at = p->tok;
        char name[RAY_MAX_TOKEN + 1];
        snprintf(name, sizeof name, "%.*s", (int)at.len, at.start);
        const named_material *nm = find_named(p, name);
        if (!nm)
            return rp_error_at(p, PRISM_ERR_PARSE, at.line, at.col,
                            "expected a material block or the name of a defined material, found '%s'", name);
        out->m = nm->m;
        out->set = ~(uint64_t)0;
        return rp_next(p);
    }
    if (!rp_expect(p, RAY_TOK_LBRACE, "'{' starting a material or a material name"))
        return false;
    out->m = *parent;
    out->set = 0;
    char name[RAY_MAX_TOKEN + 1] = "";
    while (p->tok.kind != RAY_TOK_RBRACE) {
        if (rp_failed(p))
            return false;
        if (rp_accept(p, RAY_TOK_SEMI))
            continue;
        if (rp_is_word(p, "name")) {
            /* Course form `name foo;`; `name = foo;` is accepted too. */
            rp_next(p);
            rp_accept(p, RAY_TOK_EQUALS);
            if (!rp_name_token(p, name, sizeof name, "a material name"))
                return false;
            continue;
        }
        size_t f = 0;
        while (f < N_MFIELDS && !rp_is_word(p, mfields[f].name))
            f++;
        if (f == N_MFIELDS)
            return rp_expected(p, "a material field (emissive, ambient, specular, diffuse, reflective, transmissive, "
                               "shininess, index, name, fresnel, index_outside, transmission, abbe, cauchy, sellmeier, glass, model) "
                               "or '}'");
        ray_token key = p->tok;
        rp_next(p);
        if (!rp_equals(p, &key) || !mfields[f].parse(p, &out->m, mfields[f].arg))
            return false;
        out->set |= (uint64_t)1 << f;
    }
    choose_model(&out->m, out->set);
    if (!rp_next(p))
        return false;
    if (name[0])
        return register_named(p, name, &out->m);
    return true;
}

/* The block's own fields applied to another parent. */
material rp_resolve_block(const mat_block *b, const material *parent)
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
bool rp_material_assignment(parser *p, const ray_token *key, material *m)
{
    mat_block b;
    if (!rp_equals(p, key) || !rp_material_expr(p, m, &b))
        return false;
    *m = b.m;
    m->line = key->line;
    rp_accept(p, RAY_TOK_SEMI);
    return !rp_failed(p);
}

void rp_named_free(parser *p)
{
    for (size_t i = 0; i < p->n_named; i++)
        free(p->named[i].name);
    free(p->named);
    p->named = NULL;
    p->n_named = p->cap_named = 0;
    name_table_free(&p->named_index);
}
