/* ray_parser.h - recursive-descent parser for SBT-raytracer 1.0 `.ray` scenes
 * (grammar: shared/scenes/sbt/FORMAT.md; Prism's decisions and extensions:
 * docs/scene-format.md). Tokens come from ray_lexer.h; the scene model it
 * fills is scene.h. */
#ifndef PRISM_RAY_PARSER_H
#define PRISM_RAY_PARSER_H

#include <stddef.h>

#include "scene.h"

/* Limits that keep hostile input from exhausting the stack or memory. */
#define RAY_MAX_DEPTH 256            /* nested transforms and groups */
#define RAY_MAX_LIST (1u << 24)      /* entries in one trimesh list (points, faces, ...) */
#define RAY_MAX_POLYGON (1u << 16)   /* vertices of one face */
#define RAY_MAX_FILE_BYTES (1u << 30) /* size of a scene file */

/* Parses the file at path; map() and file= paths are relative to its directory. */
prism_status ray_parse_file(const char *path, scene **out, prism_error *err);
/* Parses NUL-terminated text; name is used in errors and its directory part
 * (if any) is the base for relative paths. */
prism_status ray_parse_string(const char *text, const char *name, scene **out, prism_error *err);
/* As ray_parse_string, for len bytes with an explicit base directory ("" = cwd). */
prism_status ray_parse_buffer(const char *text, size_t len, const char *name, const char *base_dir, scene **out,
                              prism_error *err);

#endif
