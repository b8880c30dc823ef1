/* ray_parser_rain.c - the `rain { ... }` block, a Prism extension (docs/scene-format.md,
 * "Rain"): a world-space box of drops with either a number density and drop radius or an
 * optical depth, and the drops' material. */
#include <math.h>
#include <string.h>

#include "ray_parser_private.h"
#include "rain.h"

typedef struct {
    bool min, max, radius, density, depth, material, orders, samples;
} rain_seen;

/* `key = number` with the number in [lo, hi], the error pointing at the number. */
static bool ranged_number(parser *p, const ray_token *key, double lo, double hi, const char *what, double *out)
{
    rp_next(p);
    if (!rp_equals(p, key))
        return false;
    ray_token at = p->tok;
    if (!rp_number(p, out, what))
        return false;
    if (!(*out >= lo && *out <= hi))
        return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected %s in %g..%g, found %g", what, lo, hi,
                           *out);
    return true;
}

static bool once(parser *p, const ray_token *key, bool *seen)
{
    if (*seen)
        return rp_error_at(p, PRISM_ERR_PARSE, key->line, key->col, "expected one '%.*s' in rain, found a second",
                           (int)key->len, key->start);
    *seen = true;
    return true;
}

bool rp_rain(parser *p)
{
    ray_token block = p->tok;
    rp_next(p);
    if (!rp_expect(p, RAY_TOK_LBRACE, "'{' after rain"))
        return false;
    rain_medium m;
    memset(&m, 0, sizeof m);
    m.max_order = RAIN_DEFAULT_ORDERS;
    m.samples = RAIN_DEFAULT_SAMPLES;
    double radius = 0, density = 0, depth = 0;
    rain_seen seen = {0};
    ray_token depth_at = block;
    while (p->tok.kind != RAY_TOK_RBRACE) {
        if (rp_failed(p))
            return false;
        if (rp_accept(p, RAY_TOK_SEMI))
            continue;
        ray_token key = p->tok;
        if (rp_is_word(p, "min") || rp_is_word(p, "max")) {
            bool is_min = key.start[1] == 'i';
            if (!once(p, &key, is_min ? &seen.min : &seen.max))
                return false;
            rp_next(p);
            if (!rp_equals(p, &key) || !rp_vec3_tuple(p, is_min ? &m.lo : &m.hi, "a point (x,y,z)"))
                return false;
        } else if (rp_is_word(p, "drop_radius")) {
            if (!once(p, &key, &seen.radius) || !ranged_number(p, &key, 1e-12, 1e12, "a drop radius", &radius))
                return false;
        } else if (rp_is_word(p, "density")) {
            if (!once(p, &key, &seen.density) || !ranged_number(p, &key, 0, 1e30, "a number of drops per unit volume", &density))
                return false;
        } else if (rp_is_word(p, "optical_depth")) {
            depth_at = key;
            if (!once(p, &key, &seen.depth) || !ranged_number(p, &key, 0, 1e4, "an optical depth", &depth))
                return false;
        } else if (rp_is_word(p, "glass")) {
            if (!once(p, &key, &seen.material))
                return false;
            rp_next(p);
            char name[64];
            if (!rp_equals(p, &key) || !rp_name_token(p, name, sizeof name, "a glass name"))
                return false;
            if (!dispersion_from_glass(name, &m.disp))
                return rp_error_at(p, PRISM_ERR_PARSE, key.line, key.col,
                                   "expected a glass name (BK7, fused_silica, SF11, water, diamond), found '%s'", name);
        } else if (rp_is_word(p, "index")) {
            double n;
            if (!once(p, &key, &seen.material) || !ranged_number(p, &key, 1e-3, 100, "an index of refraction", &n))
                return false;
            m.disp = dispersion_constant(n);
        } else if (rp_is_word(p, "material")) {
            if (!once(p, &key, &seen.material))
                return false;
            rp_next(p);
            material mat = material_default();
            if (!rp_material_assignment(p, &key, &mat))
                return false;
            m.disp = mat.disp.kind != DISPERSION_NONE ? mat.disp : dispersion_constant(mat.scalar[MAT_INDEX]);
        } else if (rp_is_word(p, "orders")) {
            double x;
            if (!once(p, &key, &seen.orders) || !ranged_number(p, &key, 0, DROPLET_MAX_ORDER, "an order", &x))
                return false;
            m.max_order = (int)x;
        } else if (rp_is_word(p, "samples")) {
            double x;
            if (!once(p, &key, &seen.samples) || !ranged_number(p, &key, 1, RAIN_MAX_SAMPLES, "a sample count", &x))
                return false;
            m.samples = (int)x;
        } else {
            return rp_expected(p, "a rain field (min, max, drop_radius, density, optical_depth, glass, index, "
                                  "material, orders, samples) or '}'");
        }
        rp_accept(p, RAY_TOK_SEMI);
    }
    if (!seen.min || !seen.max)
        return rp_error_at(p, PRISM_ERR_PARSE, block.line, block.col, "expected 'min' and 'max' corners in rain");
    if (!(m.lo.x < m.hi.x && m.lo.y < m.hi.y && m.lo.z < m.hi.z))
        return rp_error_at(p, PRISM_ERR_RANGE, block.line, block.col, "expected rain's min below its max on every axis");
    if (!seen.material)
        return rp_error_at(p, PRISM_ERR_PARSE, block.line, block.col,
                           "expected the drops' material in rain (glass = water, index = N or material = ...)");
    if (seen.depth == (seen.density || seen.radius))
        return rp_error_at(p, PRISM_ERR_PARSE, block.line, block.col,
                           "expected either optical_depth or density and drop_radius in rain");
    if (seen.depth) {
        /* Across the box's thinnest side. */
        double thin = fmin(m.hi.x - m.lo.x, fmin(m.hi.y - m.lo.y, m.hi.z - m.lo.z));
        m.sigma = depth / thin;
    } else {
        if (!seen.density || !seen.radius)
            return rp_error_at(p, PRISM_ERR_PARSE, block.line, block.col,
                               "expected both density and drop_radius in rain");
        m.sigma = density * M_PI * radius * radius;
    }
    if (!isfinite(m.sigma))
        return rp_error_at(p, PRISM_ERR_RANGE, depth_at.line, depth_at.col, "rain's extinction is not finite");
    if (scene_add_rain(p->s, &m) < 0)
        return rp_nomem(p);
    return rp_next(p);
}
