/* ray_parser_tokens.c - the .ray parser's primitives: one token of
 * lookahead, sticky errors at a line and column, numbers, tuples, colours,
 * names and paths. The rules that use them are in ray_parser.c (grammar),
 * ray_parser_material.c and ray_parser_mesh.c. */
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "ray_parser_private.h"

bool rp_failed(const parser *p) { return p->e.code != PRISM_OK; }

bool rp_next(parser *p)
{
    if (rp_failed(p)) {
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

bool rp_error_at(parser *p, prism_status code, int line, int col, const char *fmt, ...)
{
    if (rp_failed(p))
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
bool rp_expected(parser *p, const char *what)
{
    if (rp_failed(p))
        return false;
    char found[96];
    ray_token_describe(&p->tok, found, sizeof found);
    return rp_error_at(p, PRISM_ERR_PARSE, p->tok.line, p->tok.col, "expected %s, found %s", what, found);
}

bool rp_expect(parser *p, ray_token_kind kind, const char *what)
{
    if (p->tok.kind != kind)
        return rp_expected(p, what);
    return rp_next(p);
}

/* Consumes the token if it has the kind; true when it did. */
bool rp_accept(parser *p, ray_token_kind kind)
{
    if (p->tok.kind != kind || rp_failed(p))
        return false;
    rp_next(p);
    return true;
}

bool rp_is_word(const parser *p, const char *w) { return ray_token_is(&p->tok, w); }

bool rp_number(parser *p, double *out, const char *what)
{
    *out = 0;
    if (p->tok.kind != RAY_TOK_NUMBER)
        return rp_expected(p, what);
    *out = p->tok.number;
    return rp_next(p);
}

/* ( n, n, ... ) with exactly n numbers; arity errors point at the '('. */
bool rp_tuple(parser *p, double *v, int n, const char *what)
{
    ray_token open = p->tok;
    if (p->tok.kind != RAY_TOK_LPAREN) {
        char buf[128]; /* made only when needed: tuples are most of a mesh's tokens */
        snprintf(buf, sizeof buf, "'(' starting %s", what);
        return rp_expected(p, buf);
    }
    /* Most tuples are plain numbers: straight from the source (the general
     * path below would read the same values). */
    if (!rp_failed(p) && n > 0) {
        ray_lexer saved = p->lx;
        if (ray_lexer_number_list(&p->lx, v, NULL, (size_t)n) == (size_t)n)
            return rp_next(p);
        p->lx = saved;
    }
    if (!rp_next(p))
        return false;
    int count = 0;
    if (p->tok.kind != RAY_TOK_RPAREN) {
        for (;;) {
            double x;
            if (!rp_number(p, &x, "a number"))
                return false;
            if (count < n)
                v[count] = x;
            if (count < INT32_MAX)
                count++;
            if (rp_accept(p, RAY_TOK_COMMA))
                continue;
            if (p->tok.kind == RAY_TOK_RPAREN)
                break;
            return rp_expected(p, "',' or ')'");
        }
    }
    if (!rp_next(p))
        return false;
    if (count != n)
        return rp_error_at(p, PRISM_ERR_PARSE, open.line, open.col, "expected %d numbers in %s, found %d", n, what,
                        count);
    return true;
}

bool rp_vec3_tuple(parser *p, vec3 *out, const char *what)
{
    double v[3];
    if (!rp_tuple(p, v, 3, what))
        return false;
    *out = v3(v[0], v[1], v[2]);
    return true;
}

/* Largest colour component: the course's scenes stay below 10; this bound
 * keeps radiance far from overflow through a few bounces (pixels are float). */
#define RAY_MAX_COLOR 1e6

bool rp_rgb_tuple(parser *p, rgb *out, const char *what)
{
    ray_token at = p->tok;
    double v[3];
    if (!rp_tuple(p, v, 3, what))
        return false;
    for (int i = 0; i < 3; i++)
        if (!(v[i] >= 0 && v[i] <= RAY_MAX_COLOR))
            return rp_error_at(p, PRISM_ERR_RANGE, at.line, at.col,
                            "expected colour components in [0, %g], found (%g,%g,%g)", RAY_MAX_COLOR, v[0], v[1],
                            v[2]);
    *out = rgb_make(v[0], v[1], v[2]);
    return true;
}

/* `=` after a field name. */
bool rp_equals(parser *p, const ray_token *key)
{
    if (p->tok.kind == RAY_TOK_EQUALS)
        return rp_next(p);
    char buf[96];
    snprintf(buf, sizeof buf, "'=' after '%.*s'", (int)(key->len > 40 ? 40 : key->len), key->start);
    return rp_expected(p, buf);
}

bool rp_boolean(parser *p, bool *out)
{
    if (rp_is_word(p, "true"))
        *out = true;
    else if (rp_is_word(p, "false"))
        *out = false;
    else
        return rp_expected(p, "true or false");
    return rp_next(p);
}

/* An identifier or a quoted string, copied into buf. */
bool rp_name_token(parser *p, char *buf, size_t size, const char *what)
{
    if (p->tok.kind != RAY_TOK_IDENT && p->tok.kind != RAY_TOK_STRING)
        return rp_expected(p, what);
    snprintf(buf, size, "%.*s", (int)p->tok.len, p->tok.start);
    return rp_next(p);
}

/* dir + rel unless rel is absolute. */
bool rp_resolve_path(parser *p, const ray_token *at, const char *rel, char *out)
{
    int n = rel[0] == '/' ? snprintf(out, PATH_CAP, "%s", rel) : snprintf(out, PATH_CAP, "%s%s", p->dir, rel);
    if (n < 0 || n >= PATH_CAP)
        return rp_error_at(p, PRISM_ERR_RANGE, at->line, at->col, "expected a path of at most %d bytes, found a longer one",
                        PATH_CAP - 1);
    return true;
}

bool rp_nomem(parser *p)
{
    return rp_error_at(p, PRISM_ERR_NOMEM, p->tok.line, p->tok.col, "out of memory");
}
