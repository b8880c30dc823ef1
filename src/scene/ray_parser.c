/* ray_parser.c - recursive-descent parser for the `.ray` scene format: one
 * function per rule of shared/scenes/sbt/FORMAT.md ("Grammar"), filling a
 * scene (scene.h). Decisions on the format's ambiguities and the extensions
 * (file meshes, texcoords, optics fields) are documented in docs/scene-format.md.
 * Errors are sticky: the first one recorded wins, later rules see end of file. */
#include "ray_parser.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../base/file_read.h"
#include "ray_lexer.h"
#include "ray_parser_private.h"

/* ------------------------------------------------------------ camera, lights */

static bool camera_block(parser *p)
{
    ray_token kw = p->tok;
    rp_next(p);
    if (!rp_expect(p, RAY_TOK_LBRACE, "'{' after camera"))
        return false;
    camera_desc *c = &p->s->camera;
    bool has_view = false, has_up = false;
    while (p->tok.kind != RAY_TOK_RBRACE) {
        if (rp_failed(p))
            return false;
        if (rp_accept(p, RAY_TOK_SEMI))
            continue;
        ray_token key = p->tok;
        if (rp_is_word(p, "position") || rp_is_word(p, "viewdir") || rp_is_word(p, "updir")) {
            rp_next(p);
            vec3 v;
            ray_token at = p->tok;
            if (!rp_equals(p, &key) || (at = p->tok, !rp_vec3_tuple(p, &v, "a vector (x,y,z)")))
                return false;
            /* The image plane is built from viewdir and updir: a zero (or
             * underflowing) or overflowing length leaves it without a direction. */
            double len2 = v3_length2(v);
            if (!ray_token_is(&key, "position") && !(len2 > 0 && isfinite(len2)))
                return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col,
                                "expected a non-zero, finite %.*s, found (%g,%g,%g)", (int)key.len,
                                key.start, v.x, v.y, v.z);
            if (ray_token_is(&key, "position")) {
                c->position = v;
            } else if (ray_token_is(&key, "viewdir")) {
                c->look = v, has_view = true;
            } else {
                c->up = v, has_up = true;
            }
        } else if (rp_is_word(p, "fov") || rp_is_word(p, "aspectratio")) {
            rp_next(p);
            ray_token at;
            double x;
            if (!rp_equals(p, &key))
                return false;
            at = p->tok;
            if (!rp_number(p, &x, "a number"))
                return false;
            if (ray_token_is(&key, "fov")) {
                if (!(x > 0 && x < 180))
                    return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col,
                                    "expected a field of view in (0, 180) degrees, found %g", x);
                c->fov_deg = x;
            } else {
                /* The image height is width / aspect, in 1..65536 pixels. */
                if (!(x > 0))
                    return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected an aspect ratio > 0, found %g",
                                    x);
                if (!(x >= 1.0 / 65536 && x <= 65536))
                    return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col,
                                    "expected an aspect ratio in [1/65536, 65536], found %g", x);
                c->aspect = x;
            }
        } else if (rp_is_word(p, "quaternian")) {
            /* Orientation from a unit quaternion (r,i,j,k): look = q(0,0,-1)q*,
             * up = q(0,1,0)q*. The course's own formula is not reproduced. */
            rp_next(p);
            ray_token at;
            double q[4];
            if (!rp_equals(p, &key))
                return false;
            at = p->tok;
            if (!rp_tuple(p, q, 4, "a quaternion (r,i,j,k)"))
                return false;
            double len = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
            if (!(len > 0) || !isfinite(len))
                return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected a non-zero quaternion, found zero");
            double w = q[0] / len, x = q[1] / len, y = q[2] / len, z = q[3] / len;
            /* Columns of the rotation matrix: -col2 is the view, col1 the up. */
            c->look = v3(-(2 * (x * z + w * y)), -(2 * (y * z - w * x)), -(1 - 2 * (x * x + y * y)));
            c->up = v3(2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x));
            has_view = has_up = true;
        } else {
            return rp_expected(p, "a camera field (position, viewdir, updir, fov, aspectratio, quaternian) or '}'");
        }
        rp_accept(p, RAY_TOK_SEMI);
    }
    if (has_view != has_up)
        return rp_error_at(p, PRISM_ERR_PARSE, p->tok.line, p->tok.col, "expected %s in this camera (line %d), found '}'",
                        has_view ? "updir with viewdir" : "viewdir with updir", kw.line);
    /* updir x viewdir spans the image's horizontal: parallel vectors leave none. */
    double cross2 = v3_length2(v3_cross(c->up, c->look));
    if (!(cross2 > 0 && isfinite(cross2)))
        return rp_error_at(p, PRISM_ERR_RANGE, p->tok.line, p->tok.col,
                        "expected updir not parallel to viewdir in this camera (line %d), found updir (%g,%g,%g) and "
                        "viewdir (%g,%g,%g)",
                        kw.line, c->up.x, c->up.y, c->up.z, c->look.x, c->look.y, c->look.z);
    return rp_next(p);
}

/* point_light, area_light, directional_light, ambient_light. An area_light
 * is a point light spread over a disk of bottom_radius facing down (-y,
 * docs/scene-format.md): it takes the point light's fields. */
static bool light_block(parser *p)
{
    ray_token kw = p->tok;
    bool area = ray_token_is(&kw, "area_light");
    bool point = area || ray_token_is(&kw, "point_light"), dir = ray_token_is(&kw, "directional_light");
    char kwname[32];
    snprintf(kwname, sizeof kwname, "%.*s", (int)kw.len, kw.start);
    rp_next(p);
    char buf[64];
    snprintf(buf, sizeof buf, "'{' after %s", kwname);
    if (!rp_expect(p, RAY_TOK_LBRACE, buf))
        return false;
    light l;
    memset(&l, 0, sizeof l);
    l.kind = area ? LIGHT_AREA : point ? LIGHT_POINT : LIGHT_DIRECTIONAL;
    l.normal = v3(0, -1, 0);
    l.atten_const = 0, l.atten_linear = 0, l.atten_quad = 1;
    bool has_pos = false, has_color = false;
    ray_token dir_at = p->tok;
    while (p->tok.kind != RAY_TOK_RBRACE) {
        if (rp_failed(p))
            return false;
        if (rp_accept(p, RAY_TOK_SEMI))
            continue;
        ray_token key = p->tok;
        bool is_color = rp_is_word(p, "color") || rp_is_word(p, "colour");
        bool is_pos = (point && rp_is_word(p, "position")) || (dir && rp_is_word(p, "direction"));
        if (is_color || is_pos) {
            bool *seen = is_color ? &has_color : &has_pos;
            if (*seen)
                return rp_error_at(p, PRISM_ERR_PARSE, key.line, key.col, "expected one '%.*s' in %s, found a second",
                                (int)key.len, key.start, kwname);
            *seen = true;
            rp_next(p);
            if (!rp_equals(p, &key))
                return false;
            if (is_color) {
                if (!rp_rgb_tuple(p, &l.color, "a colour (r,g,b)"))
                    return false;
            } else {
                vec3 v;
                dir_at = p->tok;
                if (!rp_vec3_tuple(p, &v, "a vector (x,y,z)"))
                    return false;
                if (point)
                    l.position = v;
                else
                    l.direction = v;
            }
        } else if (dir && rp_is_word(p, "angular_radius")) {
            /* Prism extension: a visible sun disk, in degrees. */
            rp_next(p);
            double deg;
            ray_token at = p->tok;
            if (!rp_equals(p, &key) || !rp_number(p, &deg, "an angle in degrees"))
                return false;
            if (deg < 0 || deg > 90)
                return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected an angular radius in 0..90 degrees, found %g", deg);
            l.angular_radius = deg * M_PI / 180;
        } else if (area && rp_is_word(p, "bottom_radius")) {
            rp_next(p);
            double x;
            ray_token at = p->tok;
            if (!rp_equals(p, &key) || (at = p->tok, !rp_number(p, &x, "a radius")))
                return false;
            if (!(x >= 0 && x < 1e30))
                return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected an area light radius >= 0, found %g", x);
            l.radius = x;
        } else if (point && (rp_is_word(p, "constant_attenuation_coeff") || rp_is_word(p, "linear_attenuation_coeff") ||
                             rp_is_word(p, "quadratic_attenuation_coeff"))) {
            rp_next(p);
            double x;
            ray_token at = p->tok;
            if (!rp_equals(p, &key) || (at = p->tok, !rp_number(p, &x, "a number")))
                return false;
            /* f = min(1, 1/(a + b d + c d^2)) is a fraction only for a, b, c >= 0. */
            if (!(x >= 0))
                return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col,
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
                     area ? "an area_light field (position, color, bottom_radius, constant_attenuation_coeff, "
                            "linear_attenuation_coeff, quadratic_attenuation_coeff) or '}'"
                     : point ? "a point_light field (position, color, constant_attenuation_coeff, "
                             "linear_attenuation_coeff, quadratic_attenuation_coeff) or '}'"
                     : dir ? "a directional_light field (direction, color, angular_radius) or '}'"
                           : "the ambient_light field color or '}'");
            return rp_expected(p, what);
        }
        rp_accept(p, RAY_TOK_SEMI);
    }
    if ((point || dir) && !has_pos)
        return rp_expected(p, area ? "'position' in area_light" : point ? "'position' in point_light"
                                                                      : "'direction' in directional_light");
    if (!has_color)
        return rp_expected(p, area ? "'color' in area_light" : point ? "'color' in point_light" : dir ? "'color' in directional_light"
                                                                   : "'color' in ambient_light");
    if (!rp_next(p))
        return false;
    if (!point && !dir) {
        p->s->ambient = rgb_add(p->s->ambient, l.color);
        return true;
    }
    if (dir) {
        if (!(v3_length(l.direction) > 0))
            return rp_error_at(p, PRISM_ERR_RANGE, dir_at.line, dir_at.col,
                            "expected a non-zero light direction, found (0,0,0)");
        l.direction = v3_normalize(l.direction);
    }
    if (scene_add_light(p->s, &l) < 0)
        return rp_nomem(p);
    return true;
}

/* ------------------------------------------------------------------ objects */

bool rp_add_object(parser *p, object *o, const material *m)
{
    material fm = *m;
    rp_finalize_material(&fm);
    int mid = scene_add_material(p->s, &fm);
    if (mid < 0)
        return rp_nomem(p);
    o->material = (uint32_t)mid;
    o->line = p->element_line;
    if (scene_add_object(p->s, o) < 0)
        return rp_nomem(p);
    return true;
}

/* Fields every object takes: material and name. Returns 1 when handled,
 * 0 when the field is not one of them, -1 on error. */
int rp_common_field(parser *p, material *m)
{
    ray_token key = p->tok;
    if (rp_is_word(p, "material")) {
        rp_next(p);
        return rp_material_assignment(p, &key, m) ? 1 : -1;
    }
    if (rp_is_word(p, "name")) {
        rp_next(p);
        char name[RAY_MAX_TOKEN + 1];
        if (!rp_equals(p, &key) || !rp_name_token(p, name, sizeof name, "an object name"))
            return -1;
        rp_accept(p, RAY_TOK_SEMI);
        return rp_failed(p) ? -1 : 1;
    }
    return 0;
}

/* quadric's points = ((A,B),(C,D),(E,F),(G,H),(I,J)): the ten coefficients
 * of A x^2 + B y^2 + C z^2 + D xy + E xz + F yz + G x + H y + I z + J = 0 in
 * reading order, two to a pair (docs/scene-format.md). */
static bool quadric_points(parser *p, double q[10])
{
    if (!rp_expect(p, RAY_TOK_LPAREN, "'(' opening the five coefficient pairs"))
        return false;
    for (int i = 0; i < 5; i++) {
        if (i > 0 && !rp_expect(p, RAY_TOK_COMMA, "',' between the five coefficient pairs of a quadric"))
            return false;
        if (!rp_tuple(p, q + 2 * i, 2, "a coefficient pair (a,b)"))
            return false;
    }
    return rp_expect(p, RAY_TOK_RPAREN, "')' after the five coefficient pairs of a quadric");
}

/* sphere, box, square, cylinder, cone, torus, quadric { ... }. A quadric
 * without points has all coefficients 0: no surface. */
static bool simple_object(parser *p, object_kind kind, const transform *xf)
{
    ray_token kw = p->tok;
    char kwname[16];
    snprintf(kwname, sizeof kwname, "%.*s", (int)kw.len, kw.start);
    rp_next(p);
    char buf[64];
    snprintf(buf, sizeof buf, "'{' after %s", kwname);
    if (!rp_expect(p, RAY_TOK_LBRACE, buf))
        return false;
    material m = p->defmat;
    object o;
    memset(&o, 0, sizeof o);
    o.kind = kind;
    o.xf = *xf;
    o.capped = true;
    o.r_bottom = 1, o.r_top = 0, o.height = 1;
    while (p->tok.kind != RAY_TOK_RBRACE) {
        if (rp_failed(p))
            return false;
        if (rp_accept(p, RAY_TOK_SEMI))
            continue;
        int c = rp_common_field(p, &m);
        if (c < 0)
            return false;
        if (c > 0)
            continue;
        ray_token key = p->tok;
        bool cone = kind == OBJ_CONE;
        if ((kind == OBJ_CYLINDER || cone) && rp_is_word(p, "capped")) {
            rp_next(p);
            if (!rp_equals(p, &key) || !rp_boolean(p, &o.capped))
                return false;
        } else if (kind == OBJ_QUADRIC && rp_is_word(p, "points")) {
            rp_next(p);
            if (!rp_equals(p, &key) || !quadric_points(p, o.quadric))
                return false;
        } else if (cone && (rp_is_word(p, "bottom_radius") || rp_is_word(p, "top_radius") || rp_is_word(p, "height"))) {
            rp_next(p);
            if (!rp_equals(p, &key))
                return false;
            ray_token at = p->tok;
            double x;
            if (!rp_number(p, &x, "a number"))
                return false;
            if (key.start[0] == 'b')
                o.r_bottom = x;
            else if (key.start[0] == 't')
                o.r_top = x;
            else if (x > 0)
                o.height = x;
            else
                return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected a cone height > 0, found %g", x);
        } else {
            const char *what = cone ? "a cone field (material, name, bottom_radius, top_radius, height, capped) or '}'"
                               : kind == OBJ_CYLINDER ? "a cylinder field (material, name, capped) or '}'"
                               : kind == OBJ_QUADRIC  ? "a quadric field (material, name, points) or '}'"
                                                      : "an object field (material, name) or '}'";
            return rp_expected(p, what);
        }
        rp_accept(p, RAY_TOK_SEMI);
    }
    if (!rp_next(p))
        return false;
    /* The course clamps cone radii so that the quadric never degenerates. */
    if (o.r_bottom < 1e-4)
        o.r_bottom = 1e-4;
    if (o.r_top < 1e-4)
        o.r_top = 1e-4;
    return rp_add_object(p, &o, &m);
}

/* ------------------------------------------------------- elements, transforms */

static bool element(parser *p, const transform *xf);

static bool comma(parser *p) { return rp_expect(p, RAY_TOK_COMMA, "','"); }

/* The element argument of a transform and the closing ')'. */
static bool transformed(parser *p, const transform *parent, const transform *local)
{
    transform t = xf_compose(parent, local);
    if (!element(p, &t))
        return false;
    return rp_expect(p, RAY_TOK_RPAREN, "')' closing the transform");
}

static bool transform_element(parser *p, const transform *xf)
{
    ray_token kw = p->tok;
    rp_next(p);
    if (!rp_expect(p, RAY_TOK_LPAREN, "'('"))
        return false;
    transform local;
    double v[4];
    if (ray_token_is(&kw, "translate")) {
        for (int i = 0; i < 3; i++)
            if (!rp_number(p, &v[i], "a number") || !comma(p))
                return false;
        local = xf_translate(v3(v[0], v[1], v[2]));
    } else if (ray_token_is(&kw, "rotate")) {
        for (int i = 0; i < 4; i++)
            if (!rp_number(p, &v[i], "a number") || !comma(p))
                return false;
        if (!(v3_length(v3(v[0], v[1], v[2])) > 0) || !isfinite(v3_length(v3(v[0], v[1], v[2]))))
            return rp_error_at(p, PRISM_ERR_RANGE, kw.line, kw.col, "expected a non-zero rotation axis, found (0,0,0)");
        local = xf_rotate(v3(v[0], v[1], v[2]), v[3]);
    } else if (ray_token_is(&kw, "scale")) {
        if (!rp_number(p, &v[0], "a number") || !comma(p))
            return false;
        v[1] = v[2] = v[0];
        if (p->tok.kind == RAY_TOK_NUMBER) {
            if (!rp_number(p, &v[1], "a number") || !comma(p) || !rp_number(p, &v[2], "a number") || !comma(p))
                return false;
        }
        if (v[0] == 0 || v[1] == 0 || v[2] == 0)
            return rp_error_at(p, PRISM_ERR_RANGE, kw.line, kw.col,
                            "expected non-zero scale factors, found (%g,%g,%g): the transform would be singular",
                            v[0], v[1], v[2]);
        local = xf_scale(v3(v[0], v[1], v[2]));
    } else { /* transform: four rows */
        affine a;
        double rows[4][4];
        ray_token first = p->tok;
        for (int r = 0; r < 4; r++)
            if (!rp_tuple(p, rows[r], 4, "a matrix row (a,b,c,d)") || !comma(p))
                return false;
        if (rows[3][0] != 0 || rows[3][1] != 0 || rows[3][2] != 0 || rows[3][3] != 1)
            return rp_error_at(p, PRISM_ERR_RANGE, first.line, first.col,
                            "expected (0,0,0,1) as the 4th row of an affine transform, found (%g,%g,%g,%g)",
                            rows[3][0], rows[3][1], rows[3][2], rows[3][3]);
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 4; c++)
                a.m[r][c] = rows[r][c];
        if (!xf_from_affine(&a, &local))
            return rp_error_at(p, PRISM_ERR_RANGE, first.line, first.col,
                            "expected an invertible matrix, found a singular one");
    }
    return transformed(p, xf, &local);
}

/* '{' (element | material = MAT | ';')* '}': the group's material default
 * ends with the group. */
static bool group(parser *p, const transform *xf)
{
    rp_next(p);
    material saved = p->defmat;
    while (p->tok.kind != RAY_TOK_RBRACE) {
        if (rp_failed(p))
            return false;
        if (rp_accept(p, RAY_TOK_SEMI))
            continue;
        if (rp_is_word(p, "material")) {
            ray_token key = p->tok;
            rp_next(p);
            if (!rp_material_assignment(p, &key, &p->defmat))
                return false;
            continue;
        }
        if (p->tok.kind == RAY_TOK_EOF)
            return rp_expected(p, "'}' closing the group");
        if (!element(p, xf))
            return false;
    }
    p->defmat = saved;
    return rp_next(p);
}

static bool element(parser *p, const transform *xf)
{
    if (p->depth >= RAY_MAX_DEPTH)
        return rp_error_at(p, PRISM_ERR_RANGE, p->tok.line, p->tok.col,
                        "expected transforms and groups nested at most %d deep, found deeper", RAY_MAX_DEPTH);
    p->depth++;
    p->element_line = p->tok.line;
    bool ok;
    if (p->tok.kind == RAY_TOK_LBRACE)
        ok = group(p, xf);
    else if (rp_is_word(p, "sphere"))
        ok = simple_object(p, OBJ_SPHERE, xf);
    else if (rp_is_word(p, "box"))
        ok = simple_object(p, OBJ_BOX, xf);
    else if (rp_is_word(p, "square"))
        ok = simple_object(p, OBJ_SQUARE, xf);
    else if (rp_is_word(p, "cylinder"))
        ok = simple_object(p, OBJ_CYLINDER, xf);
    else if (rp_is_word(p, "cone"))
        ok = simple_object(p, OBJ_CONE, xf);
    else if (rp_is_word(p, "torus"))
        ok = simple_object(p, OBJ_TORUS, xf);
    else if (rp_is_word(p, "quadric"))
        ok = simple_object(p, OBJ_QUADRIC, xf);
    else if (rp_is_word(p, "trimesh") || rp_is_word(p, "polymesh"))
        ok = rp_trimesh(p, xf);
    else if (rp_is_word(p, "translate") || rp_is_word(p, "rotate") || rp_is_word(p, "scale") || rp_is_word(p, "transform"))
        ok = transform_element(p, xf);
    else
        ok = rp_expected(p, "a geometry (sphere, box, square, cylinder, cone, torus, quadric, trimesh, polymesh), a "
                         "transform "
                         "(translate, rotate, scale, transform) or '{'");
    p->depth--;
    if (ok)
        rp_accept(p, RAY_TOK_SEMI);
    return ok && !rp_failed(p);
}

/* ---------------------------------------------------------------- the file */

/* Prism extension: `background { color = (r,g,b); }`, what escaping rays
 * see without a cube map (the course's is black). */
static bool background_block(parser *p)
{
    rp_next(p);
    if (!rp_expect(p, RAY_TOK_LBRACE, "'{' after background"))
        return false;
    bool seen = false;
    while (p->tok.kind != RAY_TOK_RBRACE) {
        if (rp_failed(p))
            return false;
        if (rp_accept(p, RAY_TOK_SEMI))
            continue;
        ray_token key = p->tok;
        if (seen || !(rp_is_word(p, "color") || rp_is_word(p, "colour")))
            return rp_expected(p, seen ? "'}' after the background colour" : "the background field color or '}'");
        rp_next(p);
        if (!rp_equals(p, &key) || !rp_rgb_tuple(p, &p->s->background, "a colour (r,g,b)"))
            return false;
        seen = true;
    }
    if (!seen)
        return rp_expected(p, "'color' in background");
    return rp_next(p);
}

static bool item(parser *p)
{
    if (rp_accept(p, RAY_TOK_SEMI))
        return true;
    if (rp_is_word(p, "background"))
        return background_block(p);
    if (rp_is_word(p, "camera"))
        return camera_block(p);
    if (rp_is_word(p, "rain"))
        return rp_rain(p);
    if (rp_is_word(p, "point_light") || rp_is_word(p, "area_light") || rp_is_word(p, "directional_light") ||
        rp_is_word(p, "ambient_light"))
        return light_block(p);
    if (rp_is_word(p, "spot_light") || rp_is_word(p, "beam_light"))
        return rp_aimed_light_block(p);
    if (rp_is_word(p, "material")) {
        ray_token key = p->tok;
        rp_next(p);
        return rp_material_assignment(p, &key, &p->defmat);
    }
    if (p->tok.kind == RAY_TOK_LBRACE || rp_is_word(p, "sphere") || rp_is_word(p, "box") || rp_is_word(p, "square") ||
        rp_is_word(p, "cylinder") || rp_is_word(p, "cone") || rp_is_word(p, "torus") || rp_is_word(p, "quadric") ||
        rp_is_word(p, "trimesh") || rp_is_word(p, "polymesh") ||
        rp_is_word(p, "translate") || rp_is_word(p, "rotate") || rp_is_word(p, "scale") || rp_is_word(p, "transform")) {
        transform id = xf_identity();
        return element(p, &id);
    }
    return rp_expected(p, "a camera, a light (point_light, area_light, directional_light, spot_light, beam_light, "
                       "ambient_light), 'material =', a "
                       "background, rain, a geometry, a transform or a group");
}

static bool header(parser *p)
{
    if (!rp_next(p) || !ray_token_is(&p->tok, "SBT-raytracer")) {
        /* Whatever the first bytes are, the message says what is wrong. */
        char found[96] = "bytes that are not .ray tokens";
        if (!rp_failed(p))
            ray_token_describe(&p->tok, found, sizeof found);
        size_t i = 0;
        while (i < p->lx.len && strchr(" \t\r\n", p->lx.src[i]))
            i++;
        if (rp_failed(p) && i < p->lx.len && p->lx.src[i] == '/')
            return false; /* an unterminated comment: its own error is clearer */
        int line = p->tok.line ? p->tok.line : 1, col = p->tok.col ? p->tok.col : 1;
        memset(&p->e, 0, sizeof p->e);
        return rp_error_at(p, PRISM_ERR_PARSE, line, col,
                        "expected the header 'SBT-raytracer 1.0' of a .ray scene, found %s", found);
    }
    rp_next(p);
    ray_token at = p->tok;
    double version;
    if (!rp_number(p, &version, "a format version number after SBT-raytracer"))
        return false;
    if (version > 1.1)
        return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col, "expected format version at most 1.1, found %.*s",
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
    double t0 = scene_clock();
    p->file = name ? name : "";
    p->dir = base_dir ? base_dir : "";
    ray_lexer_init(&p->lx, text ? text : "", len, p->file, &p->e);
    p->defmat = material_default();
    texture_cache_init(&p->tex);
    p->s = scene_create();
    if (!p->s)
        rp_nomem(p);
    else if (len > RAY_MAX_FILE_BYTES)
        rp_error_at(p, PRISM_ERR_RANGE, 0, 0, "expected a scene of at most %u bytes, found %zu bytes",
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
        prism_scene_timings *t = &p->s->timings;
        t->parse = scene_clock() - t0 - t->meshes - t->textures;
        *out = p->s;
    }
    rp_named_free(p);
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
    file_view v;
    double t0 = scene_clock();
    prism_status st = file_view_open(path, "scene", RAY_MAX_FILE_BYTES, &v, err);
    if (st)
        return st;
    double t_read = scene_clock() - t0;
    char dir[PATH_CAP];
    dir_of(path, dir, sizeof dir);
    st = ray_parse_buffer(v.data, v.size, path, dir, out, err);
    if (st == PRISM_OK)
        (*out)->timings.read = t_read;
    file_view_close(&v);
    return st;
}
