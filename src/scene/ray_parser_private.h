/* ray_parser_private.h - what the files of the .ray parser share: the parser
 * state and its primitives (ray_parser_tokens.c), material blocks
 * (ray_parser_material.c), meshes (ray_parser_mesh.c); the grammar and the
 * entry points of ray_parser.h are in ray_parser.c. Not for other modules. */
#ifndef PRISM_RAY_PARSER_PRIVATE_H
#define PRISM_RAY_PARSER_PRIVATE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "ray_lexer.h"
#include "ray_parser.h"
#include "texture.h"

#include "../base/name_table.h"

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
    name_table named_index; /* name -> index into named */
    texture_cache tex;
    int depth;
    int element_line; /* line of the element being parsed: an object's keyword (inspector) */
} parser;

/* Primitives (ray_parser_tokens.c). Errors are sticky: the first one recorded
 * wins and every later call sees end of file; each returns false on error. */
bool rp_failed(const parser *p);
bool rp_next(parser *p); /* advances the lookahead */
bool rp_error_at(parser *p, prism_status code, int line, int col, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 6)))
#endif
    ;
bool rp_expected(parser *p, const char *what); /* "expected WHAT, found <token>" */
bool rp_expect(parser *p, ray_token_kind kind, const char *what);
bool rp_accept(parser *p, ray_token_kind kind); /* consumes it if present */
bool rp_is_word(const parser *p, const char *w);
bool rp_number(parser *p, double *out, const char *what);
bool rp_tuple(parser *p, double *v, int n, const char *what);
bool rp_vec3_tuple(parser *p, vec3 *out, const char *what);
bool rp_rgb_tuple(parser *p, rgb *out, const char *what);
bool rp_equals(parser *p, const ray_token *key);
bool rp_boolean(parser *p, bool *out);
bool rp_name_token(parser *p, char *buf, size_t size, const char *what);
bool rp_resolve_path(parser *p, const ray_token *at, const char *rel, char *out);
bool rp_nomem(parser *p);

/* Materials (ray_parser_material.c). */
bool rp_material_expr(parser *p, const material *parent, mat_block *out);
material rp_resolve_block(const mat_block *b, const material *parent);
bool rp_material_assignment(parser *p, const ray_token *key, material *m);
void rp_finalize_material(material *m);
void rp_named_free(parser *p);

/* Objects (ray_parser.c) and meshes (ray_parser_mesh.c). */
bool rp_add_object(parser *p, object *o, const material *m);
int rp_common_field(parser *p, material *m);
bool rp_trimesh(parser *p, const transform *xf);

/* spot_light and beam_light blocks (ray_parser_lights.c). */
bool rp_aimed_light_block(parser *p);

/* Rain (ray_parser_rain.c). */
bool rp_rain(parser *p);

#endif
