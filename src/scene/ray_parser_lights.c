/* ray_parser_lights.c - Prism's lights that aim (docs/scene-format.md,
 * "Spot and beam lights"): spot_light, a point light limited to a cone with
 * a soft edge, and beam_light, a collimated beam through a round aperture
 * or a rectangular slit that lights only what it meets and is not seen. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "ray_parser_private.h"

/* One vector, number or pair field: "key = value;", once per block. */
static bool once(parser *p, const ray_token *key, bool *seen, const char *block)
{
    if (*seen)
        return rp_error_at(p, PRISM_ERR_PARSE, key->line, key->col, "expected one '%.*s' in %s, found a second",
                           (int)key->len, key->start, block);
    *seen = true;
    rp_next(p);
    return rp_equals(p, key);
}

static bool unit_vector(parser *p, vec3 *out, const char *what)
{
    ray_token at = p->tok;
    vec3 v;
    if (!rp_vec3_tuple(p, &v, "a vector (x,y,z)"))
        return false;
    double len = v3_length(v);
    if (!(len > 0) || !isfinite(len))
        return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected a non-zero, finite %s, found (%g,%g,%g)",
                           what, v.x, v.y, v.z);
    *out = v3_scale(v, 1 / len);
    return true;
}

static bool number_in(parser *p, double *out, double lo, double hi, bool lo_open, const char *what)
{
    ray_token at = p->tok;
    if (!rp_number(p, out, what))
        return false;
    if (!((lo_open ? *out > lo : *out >= lo) && *out <= hi))
        return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected %s in %s%g, %g], found %g", what,
                           lo_open ? "(" : "[", lo, hi, *out);
    return true;
}

bool rp_aimed_light_block(parser *p)
{
    ray_token kw = p->tok;
    bool spot = ray_token_is(&kw, "spot_light");
    const char *name = spot ? "spot_light" : "beam_light";
    rp_next(p);
    char buf[64];
    snprintf(buf, sizeof buf, "'{' after %s", name);
    if (!rp_expect(p, RAY_TOK_LBRACE, buf))
        return false;
    light l;
    memset(&l, 0, sizeof l);
    l.kind = spot ? LIGHT_SPOT : LIGHT_BEAM;
    l.atten_quad = 1;
    bool has_pos = false, has_dir = false, has_color = false, has_angle = false, has_falloff = false;
    bool has_radius = false, has_slit = false, has_slit_dir = false, has_att[3] = {false, false, false};
    double angle = 0, falloff = 0, slit[2] = {0, 0};
    vec3 slit_dir = v3(0, 0, 0);
    ray_token slit_at = kw;
    while (p->tok.kind != RAY_TOK_RBRACE) {
        if (rp_failed(p))
            return false;
        if (rp_accept(p, RAY_TOK_SEMI))
            continue;
        ray_token key = p->tok;
        bool ok;
        if (rp_is_word(p, "position")) {
            ok = once(p, &key, &has_pos, name) && rp_vec3_tuple(p, &l.position, "a point (x,y,z)");
        } else if (rp_is_word(p, "direction")) {
            ok = once(p, &key, &has_dir, name) && unit_vector(p, &l.direction, "direction");
        } else if (rp_is_word(p, "color") || rp_is_word(p, "colour")) {
            ok = once(p, &key, &has_color, name) && rp_rgb_tuple(p, &l.color, "a colour (r,g,b)");
        } else if (spot && rp_is_word(p, "angle")) {
            ok = once(p, &key, &has_angle, name) && number_in(p, &angle, 0, 90, true, "a half angle in degrees");
        } else if (spot && rp_is_word(p, "falloff")) {
            ok = once(p, &key, &has_falloff, name) && number_in(p, &falloff, 0, 90, false, "an edge width in degrees");
        } else if (spot && (rp_is_word(p, "constant_attenuation_coeff") || rp_is_word(p, "linear_attenuation_coeff") ||
                            rp_is_word(p, "quadratic_attenuation_coeff"))) {
            int k = key.start[0] == 'c' ? 0 : key.start[0] == 'l' ? 1 : 2;
            double *dst = k == 0 ? &l.atten_const : k == 1 ? &l.atten_linear : &l.atten_quad;
            ok = once(p, &key, &has_att[k], name) && number_in(p, dst, 0, INFINITY, false, "an attenuation coefficient");
        } else if (!spot && rp_is_word(p, "radius")) {
            ok = once(p, &key, &has_radius, name) && number_in(p, &l.beam_radius, 0, INFINITY, true, "a beam radius");
            if (!isfinite(l.beam_radius))
                return rp_error_at(p, PRISM_ERR_RANGE, key.line, key.col, "expected a finite beam radius");
        } else if (!spot && rp_is_word(p, "slit")) {
            slit_at = key;
            ok = once(p, &key, &has_slit, name) && rp_tuple(p, slit, 2, "a slit size (width, height)");
            if (ok && !(slit[0] > 0 && slit[1] > 0 && isfinite(slit[0]) && isfinite(slit[1])))
                return rp_error_at(p, PRISM_ERR_RANGE, key.line, key.col,
                                   "expected a slit of finite width and height > 0, found (%g, %g)", slit[0], slit[1]);
        } else if (!spot && rp_is_word(p, "slit_direction")) {
            ok = once(p, &key, &has_slit_dir, name) && unit_vector(p, &slit_dir, "slit_direction");
        } else {
            return rp_expected(p, spot ? "a spot_light field (position, direction, color, angle, falloff, "
                                         "constant_attenuation_coeff, linear_attenuation_coeff, "
                                         "quadratic_attenuation_coeff) or '}'"
                                       : "a beam_light field (position, direction, color, radius, slit, "
                                         "slit_direction) or '}'");
        }
        if (!ok)
            return false;
        rp_accept(p, RAY_TOK_SEMI);
    }
    const char *missing = !has_pos ? "position" : !has_dir ? "direction" : !has_color ? "color"
                        : spot && !has_angle ? "angle" : NULL;
    if (!spot && !missing && has_radius == has_slit)
        return rp_error_at(p, PRISM_ERR_PARSE, p->tok.line, p->tok.col,
                           "expected either 'radius' or 'slit' in this beam_light (line %d), found %s", kw.line,
                           has_radius ? "both" : "neither");
    if (missing) {
        char what[64];
        snprintf(what, sizeof what, "'%s' in %s", missing, name);
        return rp_expected(p, what);
    }
    if (spot) {
        if (falloff > angle)
            return rp_error_at(p, PRISM_ERR_RANGE, kw.line, kw.col,
                               "expected a falloff no wider than the angle (%g degrees), found %g", angle, falloff);
        l.cos_outer = cos(angle * M_PI / 180);
        l.cos_inner = cos((angle - falloff) * M_PI / 180);
    } else if (has_slit) {
        /* The slit's width runs along slit_direction made perpendicular to
         * the beam (default: any perpendicular, horizontal when it can be). */
        vec3 u = has_slit_dir ? slit_dir : v3(0, 0, 1);
        u = v3_sub(u, v3_scale(l.direction, v3_dot(u, l.direction)));
        if (!has_slit_dir && v3_length(u) < 1e-6)
            u = v3_sub(v3(1, 0, 0), v3_scale(l.direction, l.direction.x));
        if (!(v3_length(u) > 1e-9))
            return rp_error_at(p, PRISM_ERR_RANGE, slit_at.line, slit_at.col,
                               "expected a slit_direction not parallel to the beam's direction");
        l.slit_u = v3_normalize(u);
        l.slit_w = slit[0], l.slit_h = slit[1];
    }
    if (!rp_next(p))
        return false;
    if (scene_add_light(p->s, &l) < 0)
        return rp_nomem(p);
    return true;
}
