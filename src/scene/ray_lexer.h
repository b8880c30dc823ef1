/* ray_lexer.h - tokens of the SBT-raytracer 1.0 `.ray` scene format.
 * Lexical rules (comments, greedy numbers, identifiers with '-', strings
 * without escapes) follow shared/scenes/sbt/FORMAT.md; docs/scene-format.md
 * records where Prism is stricter. The grammar is in ray_parser.c. */
#ifndef PRISM_RAY_LEXER_H
#define PRISM_RAY_LEXER_H

#include <stdbool.h>
#include <stddef.h>

#include "prism.h"

typedef enum {
    RAY_TOK_EOF,
    RAY_TOK_NUMBER,
    RAY_TOK_IDENT,
    RAY_TOK_STRING, /* text between the quotes: start/len exclude them */
    RAY_TOK_LPAREN,
    RAY_TOK_RPAREN,
    RAY_TOK_LBRACE,
    RAY_TOK_RBRACE,
    RAY_TOK_COMMA,
    RAY_TOK_EQUALS,
    RAY_TOK_SEMI
} ray_token_kind;

/* Longest identifier, string or number accepted (bytes). */
#define RAY_MAX_TOKEN 1024

typedef struct {
    ray_token_kind kind;
    const char *start; /* into the source; not NUL-terminated */
    size_t len;
    size_t offset;     /* byte offset of the token's first character */
    double number;     /* RAY_TOK_NUMBER: finite value */
    int line, col;     /* 1-based; col counts bytes */
} ray_token;

typedef struct {
    const char *src; /* whole input; need not be NUL-terminated */
    size_t len;
    size_t pos;
    int line;          /* of src[pos] */
    size_t line_start; /* offset of that line's first byte: columns are pos - line_start + 1 */
    const char *file;  /* name used in errors */
    prism_error *err;
} ray_lexer;

void ray_lexer_init(ray_lexer *lx, const char *src, size_t len, const char *file, prism_error *err);
/* Reads the next token; false with *err filled (PRISM_ERR_PARSE or
 * PRISM_ERR_RANGE) on malformed input. After EOF it keeps returning EOF. */
bool ray_lexer_next(ray_lexer *lx, ray_token *tok);
/* The lexer's fast path for numbers: the whole run s[0..n) converted to
 * exactly the double strtod gives, when the run is a plain decimal of at
 * most 19 significant digits with a small exponent (most of any scene);
 * false, with *out untouched, for every other run, which strtod decides. */
bool ray_decimal_exact(const char *s, size_t n, double *out);
/* The fast path for the number tuples that make most of a mesh, called
 * just after a '(' token: reads NUMBER (',' NUMBER)* ')' of at most max
 * numbers, each taken by ray_decimal_exact, with only blanks between (no
 * comments), into out (and each number's byte offset into offsets, if not
 * NULL), moves past the ')' and returns the count. Returns 0, the lexer
 * untouched, for anything else: the caller then reads the tokens one by one
 * and reports whatever is wrong exactly as before (as it does after putting
 * back a copy of the lexer when it does not want the list it got). */
size_t ray_lexer_number_list(ray_lexer *lx, double *out, size_t *offsets, size_t max);
/* The run of tuples most of a mesh's points and normals are, called just
 * after a ',': reads ( '(' NUMBER (',' NUMBER){arity-1} ')' ',' )* as
 * ray_lexer_number_list reads each tuple (blanks only, no comments), each
 * value of magnitude at most limit, at most max tuples, into out (arity
 * doubles a tuple; with whole, each value a whole number v, 0 <= v < limit,
 * as a face's vertex indices; each number's byte offset into offsets, if not
 * NULL), and returns how many it took. *ended false: the lexer
 * just after the last ',' it took (or where it started), the next tuple not
 * taken (none left in max, or anything else, which the caller reads token by
 * token). *ended true: the last tuple had no ',' after it; the lexer after
 * its ')' and the blanks that follow. One loop for the whole run instead of
 * a lexer copy and three calls a tuple. */
size_t ray_lexer_tuples(ray_lexer *lx, double *out, size_t *offsets, size_t max, int arity, double limit, bool whole,
                        bool *ended);
/* Skips blanks (not comments) and then the character c if it comes next:
 * true when it did (the lexer just after it), false otherwise (the lexer
 * after the blanks). For the fast paths over lists, which put back a copy
 * of the lexer when they stop. */
bool ray_lexer_take(ray_lexer *lx, char c);
/* "identifier 'foo'", "number 1.5", "'('", "end of file" ... into buf. */
void ray_token_describe(const ray_token *t, char *buf, size_t size);
/* Line and column of a byte offset (recomputed by scanning from the start). */
void ray_lexer_position(const ray_lexer *lx, size_t offset, int *line, int *col);
/* True when tok is the identifier (not string) equal to word. */
bool ray_token_is(const ray_token *tok, const char *word);

#endif
