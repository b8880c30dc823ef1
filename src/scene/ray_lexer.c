/* ray_lexer.c - tokenizer for the `.ray` format (shared/scenes/sbt/FORMAT.md,
 * "Lexical"). Numbers are the course's greedy [0-9.e-] run, but the whole run
 * must convert (so `1-2` is an error, not 1) and the value must be finite. */
#include "ray_lexer.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "scene.h"

void ray_lexer_init(ray_lexer *lx, const char *src, size_t len, const char *file, prism_error *err)
{
    /* A UTF-8 byte-order mark, as Windows editors write one, is no token:
     * positions are counted from after it, as editors show them. */
    if (len >= 3 && memcmp(src, "\xef\xbb\xbf", 3) == 0) {
        src += 3;
        len -= 3;
    }
    lx->src = src;
    lx->len = len;
    lx->pos = 0;
    lx->line = 1;
    lx->col = 1;
    lx->file = file;
    lx->err = err;
}

static int peekc(const ray_lexer *lx, size_t ahead)
{
    return lx->pos + ahead < lx->len ? (unsigned char)lx->src[lx->pos + ahead] : -1;
}

static void advance(ray_lexer *lx)
{
    if (lx->pos >= lx->len)
        return;
    if (lx->src[lx->pos] == '\n') {
        lx->line++;
        lx->col = 1;
    } else {
        lx->col++;
    }
    lx->pos++;
}

static bool is_alpha(int c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; }
static bool is_digit(int c) { return c >= '0' && c <= '9'; }
static bool is_number_char(int c) { return is_digit(c) || c == '.' || c == 'e' || c == '-'; }
static bool is_ident_char(int c) { return is_alpha(c) || is_digit(c) || c == '-'; }

static bool lex_error(ray_lexer *lx, prism_status code, int line, int col, const char *fmt, const char *arg)
{
    prism_set_error(lx->err, code, lx->file, line, col, fmt, arg);
    return false;
}

/* The word a bad number token begins, in the user's terms: the run of
 * number characters plus the letters and digits glued to it ("-inf",
 * "1-2", "-x3"). */
static bool number_error(ray_lexer *lx, const ray_token *tok, const char *run, size_t good)
{
    size_t n = strlen(run), k = n;
    while (k < 40 && (is_ident_char(peekc(lx, k)) || peekc(lx, k) == '.'))
        k++;
    char word[64];
    snprintf(word, sizeof word, "%.*s%s", (int)k, tok->start, k == 40 ? "..." : "");
    const char *w = word + (word[0] == '-');
    bool special = !strncasecmp(w, "inf", 3) || !strncasecmp(w, "nan", 3);
    if (special)
        prism_set_error(lx->err, PRISM_ERR_PARSE, lx->file, tok->line, tok->col,
                        "expected a finite number, found '%s' (a .ray file has no infinities or NaN)", word);
    else if (good == 0 || k > n)
        prism_set_error(lx->err, PRISM_ERR_PARSE, lx->file, tok->line, tok->col,
                        "expected a number, found '%s'", word);
    else
        prism_set_error(lx->err, PRISM_ERR_PARSE, lx->file, tok->line, tok->col,
                        "expected a number, found '%s' ('%.*s' is a number, but no separator follows it)", word,
                        (int)good, run);
    return false;
}

/* Skips whitespace and both comment kinds; false on an unterminated block comment. */
static bool skip_space(ray_lexer *lx)
{
    for (;;) {
        int c = peekc(lx, 0);
        if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v') {
            advance(lx);
        } else if (c == '/' && peekc(lx, 1) == '/') {
            while (peekc(lx, 0) != -1 && peekc(lx, 0) != '\n')
                advance(lx);
        } else if (c == '/' && peekc(lx, 1) == '*') {
            int line = lx->line, col = lx->col;
            advance(lx);
            advance(lx);
            for (;;) {
                if (peekc(lx, 0) == -1)
                    return lex_error(lx, PRISM_ERR_PARSE, line, col, "expected '*/' closing this comment, found %s",
                                     "end of file");
                if (peekc(lx, 0) == '*' && peekc(lx, 1) == '/') {
                    advance(lx);
                    advance(lx);
                    break;
                }
                advance(lx);
            }
        } else {
            return true;
        }
    }
}

bool ray_lexer_next(ray_lexer *lx, ray_token *tok)
{
    if (!skip_space(lx))
        return false;
    memset(tok, 0, sizeof *tok);
    tok->line = lx->line;
    tok->col = lx->col;
    tok->offset = lx->pos;
    tok->start = lx->src + lx->pos;
    int c = peekc(lx, 0);
    if (c == -1) {
        tok->kind = RAY_TOK_EOF;
        return true;
    }
    static const char punct[] = "(){},=;";
    static const ray_token_kind punct_kind[] = {RAY_TOK_LPAREN, RAY_TOK_RPAREN, RAY_TOK_LBRACE, RAY_TOK_RBRACE,
                                                RAY_TOK_COMMA,  RAY_TOK_EQUALS, RAY_TOK_SEMI};
    const char *p = c ? strchr(punct, c) : NULL;
    if (p) {
        tok->kind = punct_kind[p - punct];
        tok->len = 1;
        advance(lx);
        return true;
    }
    if (is_digit(c) || c == '-' || c == '.') {
        size_t n = 0;
        while (is_number_char(peekc(lx, n)))
            n++;
        if (n >= RAY_MAX_TOKEN) {
            prism_set_error(lx->err, PRISM_ERR_RANGE, lx->file, tok->line, tok->col,
                            "expected a number of at most %d characters, found one of %zu", RAY_MAX_TOKEN - 1, n);
            return false;
        }
        char buf[RAY_MAX_TOKEN];
        memcpy(buf, tok->start, n);
        buf[n] = '\0';
        char *end = NULL;
        double v = strtod(buf, &end);
        if (end != buf + n)
            return number_error(lx, tok, buf, (size_t)(end - buf));
        if (!isfinite(v))
            return lex_error(lx, PRISM_ERR_RANGE, tok->line, tok->col, "expected a finite number, found '%s'", buf);
        tok->kind = RAY_TOK_NUMBER;
        tok->number = v;
        tok->len = n;
        for (size_t i = 0; i < n; i++)
            advance(lx);
        return true;
    }
    if (is_alpha(c)) {
        size_t n = 0;
        while (is_ident_char(peekc(lx, n)))
            n++;
        if (n >= RAY_MAX_TOKEN) {
            prism_set_error(lx->err, PRISM_ERR_RANGE, lx->file, tok->line, tok->col,
                            "expected an identifier of at most %d characters, found one of %zu", RAY_MAX_TOKEN - 1,
                            n);
            return false;
        }
        tok->kind = RAY_TOK_IDENT;
        tok->len = n;
        for (size_t i = 0; i < n; i++)
            advance(lx);
        return true;
    }
    if (c == '"') {
        size_t n = 1;
        for (;;) {
            int d = peekc(lx, n);
            if (d == -1 || d == '\n' || d == '\r')
                return lex_error(lx, PRISM_ERR_PARSE, tok->line, tok->col,
                                 "expected '\"' closing this string on the same line, found %s",
                                 d == -1 ? "end of file" : "end of line");
            if (d == '"')
                break;
            if (n >= RAY_MAX_TOKEN) {
                prism_set_error(lx->err, PRISM_ERR_RANGE, lx->file, tok->line, tok->col,
                                "expected a string of at most %d characters, found a longer one", RAY_MAX_TOKEN - 1);
                return false;
            }
            n++;
        }
        tok->kind = RAY_TOK_STRING;
        tok->start = lx->src + lx->pos + 1;
        tok->len = n - 1;
        for (size_t i = 0; i <= n; i++)
            advance(lx);
        return true;
    }
    char what[32];
    if (c >= 0x21 && c < 0x7f)
        snprintf(what, sizeof what, "'%c'", c);
    else
        snprintf(what, sizeof what, "byte 0x%02x", c);
    return lex_error(lx, PRISM_ERR_PARSE, tok->line, tok->col, "expected a token, found %s", what);
}

void ray_token_describe(const ray_token *t, char *buf, size_t size)
{
    int n = t->len > 40 ? 40 : (int)t->len;
    const char *more = t->len > 40 ? "..." : "";
    switch (t->kind) {
    case RAY_TOK_EOF: snprintf(buf, size, "end of file"); break;
    case RAY_TOK_NUMBER: snprintf(buf, size, "number %.*s%s", n, t->start, more); break;
    case RAY_TOK_IDENT: snprintf(buf, size, "'%.*s%s'", n, t->start, more); break;
    case RAY_TOK_STRING: snprintf(buf, size, "string \"%.*s%s\"", n, t->start, more); break;
    default: snprintf(buf, size, "'%c'", t->start[0]); break;
    }
}

void ray_lexer_position(const ray_lexer *lx, size_t offset, int *line, int *col)
{
    int l = 1, c = 1;
    for (size_t i = 0; i < offset && i < lx->len; i++) {
        if (lx->src[i] == '\n') {
            l++;
            c = 1;
        } else {
            c++;
        }
    }
    *line = l;
    *col = c;
}

bool ray_token_is(const ray_token *tok, const char *word)
{
    return tok->kind == RAY_TOK_IDENT && strlen(word) == tok->len && memcmp(tok->start, word, tok->len) == 0;
}
