/* ray_lexer.c - tokenizer for the `.ray` format (shared/scenes/sbt/FORMAT.md,
 * "Lexical"). Numbers are the course's greedy [0-9.e-] run, but the whole run
 * must convert (so `1-2` is an error, not 1) and the value must be finite. */
#include "ray_lexer.h"

#include <float.h>
#include <math.h>
#include <stdint.h>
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
    lx->line_start = 0;
    lx->file = file;
    lx->err = err;
}

static int peekc(const ray_lexer *lx, size_t ahead)
{
    return lx->pos + ahead < lx->len ? (unsigned char)lx->src[lx->pos + ahead] : -1;
}

/* Character classes of the lexical rules, one table lookup per byte. */
enum { C_SPACE = 1, C_DIGIT = 2, C_NUMBER = 4, C_ALPHA = 8, C_IDENT = 16 };
static const unsigned char char_class[256] = {
    [' '] = C_SPACE, ['\t'] = C_SPACE, ['\n'] = C_SPACE, ['\r'] = C_SPACE, ['\f'] = C_SPACE, ['\v'] = C_SPACE,
    ['0'] = C_DIGIT | C_NUMBER | C_IDENT, ['1'] = C_DIGIT | C_NUMBER | C_IDENT, ['2'] = C_DIGIT | C_NUMBER | C_IDENT,
    ['3'] = C_DIGIT | C_NUMBER | C_IDENT, ['4'] = C_DIGIT | C_NUMBER | C_IDENT, ['5'] = C_DIGIT | C_NUMBER | C_IDENT,
    ['6'] = C_DIGIT | C_NUMBER | C_IDENT, ['7'] = C_DIGIT | C_NUMBER | C_IDENT, ['8'] = C_DIGIT | C_NUMBER | C_IDENT,
    ['9'] = C_DIGIT | C_NUMBER | C_IDENT, ['.'] = C_NUMBER, ['-'] = C_NUMBER | C_IDENT,
    ['e'] = C_NUMBER | C_ALPHA | C_IDENT, ['_'] = C_ALPHA | C_IDENT,
#define LETTER(c) [c] = C_ALPHA | C_IDENT
    LETTER('a'), LETTER('b'), LETTER('c'), LETTER('d'), LETTER('f'), LETTER('g'), LETTER('h'), LETTER('i'),
    LETTER('j'), LETTER('k'), LETTER('l'), LETTER('m'), LETTER('n'), LETTER('o'), LETTER('p'), LETTER('q'),
    LETTER('r'), LETTER('s'), LETTER('t'), LETTER('u'), LETTER('v'), LETTER('w'), LETTER('x'), LETTER('y'),
    LETTER('z'), LETTER('A'), LETTER('B'), LETTER('C'), LETTER('D'), LETTER('E'), LETTER('F'), LETTER('G'),
    LETTER('H'), LETTER('I'), LETTER('J'), LETTER('K'), LETTER('L'), LETTER('M'), LETTER('N'), LETTER('O'),
    LETTER('P'), LETTER('Q'), LETTER('R'), LETTER('S'), LETTER('T'), LETTER('U'), LETTER('V'), LETTER('W'),
    LETTER('X'), LETTER('Y'), LETTER('Z'),
#undef LETTER
};

/* The token each punctuation byte is; RAY_TOK_EOF (0) for any other byte. */
static const ray_token_kind punct_kind[256] = {
    ['('] = RAY_TOK_LPAREN, [')'] = RAY_TOK_RPAREN, ['{'] = RAY_TOK_LBRACE, ['}'] = RAY_TOK_RBRACE,
    [','] = RAY_TOK_COMMA,  ['='] = RAY_TOK_EQUALS, [';'] = RAY_TOK_SEMI,
};

static bool is_class(int c, int cls) { return c >= 0 && (char_class[c] & cls) != 0; }
static bool is_ident_char(int c) { return is_class(c, C_IDENT); }

/* Moves pos forward by n bytes of the current line (no newline among them). */
static void advance_on_line(ray_lexer *lx, size_t n) { lx->pos += n; }

static int column(const ray_lexer *lx, size_t pos) { return (int)(pos - lx->line_start) + 1; }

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

/* The first non-blank at or after pos, counting the lines passed. */
static size_t skip_blanks(const char *src, size_t pos, size_t len, int *line, size_t *line_start)
{
    while (pos < len && (char_class[(unsigned char)src[pos]] & C_SPACE)) {
        if (src[pos] == '\n') {
            (*line)++;
            *line_start = pos + 1;
        }
        pos++;
    }
    return pos;
}

/* Skips whitespace and both comment kinds; false on an unterminated block comment. */
static bool skip_space(ray_lexer *lx)
{
    const char *src = lx->src;
    size_t pos = lx->pos, len = lx->len;
    for (;;) {
        pos = skip_blanks(src, pos, len, &lx->line, &lx->line_start);
        if (pos + 1 >= len || src[pos] != '/' || (src[pos + 1] != '/' && src[pos + 1] != '*'))
            break;
        if (src[pos + 1] == '/') {
            const char *nl = memchr(src + pos, '\n', len - pos);
            pos = nl ? (size_t)(nl - src) : len;
            continue;
        }
        int line = lx->line, col = column(lx, pos);
        pos += 2;
        for (;;) {
            if (pos >= len) {
                lx->pos = pos;
                return lex_error(lx, PRISM_ERR_PARSE, line, col, "expected '*/' closing this comment, found %s",
                                 "end of file");
            }
            if (src[pos] == '*' && pos + 1 < len && src[pos + 1] == '/') {
                pos += 2;
                break;
            }
            if (src[pos] == '\n') {
                lx->line++;
                lx->line_start = pos + 1;
            }
            pos++;
        }
    }
    lx->pos = pos;
    return true;
}

/* The powers of ten a double holds exactly: 10^k = 5^k 2^k with 5^22 < 2^53. */
static const double exact_pow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                     1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

/* The number run s[0..n) as a double, when it has the form
 * -?(D+(.D*)?|.D+)(e-?D+)? with at most 19 significant digits, the digits
 * as an integer w <= 2^53 and the decimal exponent q in [-22, 22]: then w and
 * 10^|q| are exact doubles and one multiplication or division rounds once,
 * so the result is the correctly rounded value, as strtod's (Clinger 1990,
 * "How to read floating point numbers accurately"). False for anything
 * else (other forms, errors, more digits, far exponents): strtod decides. */
bool ray_decimal_exact(const char *s, size_t n, double *out)
{
#if !defined(FLT_EVAL_METHOD) || FLT_EVAL_METHOD != 0
    return false; /* wider intermediates (x87) would round twice */
#endif
    const char *c = s, *end = s + n;
    bool neg = c < end && *c == '-';
    c += neg;
    const char *int_start = c;
    while (c < end && *c == '0') /* leading zeros are no significant digits */
        c++;
    const char *sig = c;
    uint64_t w = 0; /* wraps past 19 digits, which are refused below */
    while (c < end && (unsigned)(*c - '0') < 10)
        w = 10 * w + (uint64_t)(*c++ - '0');
    size_t int_len = (size_t)(c - int_start), n_sig = (size_t)(c - sig), frac_len = 0;
    if (c < end && *c == '.') {
        const char *frac = ++c;
        if (n_sig == 0)
            while (c < end && *c == '0')
                c++;
        const char *fsig = c;
        while (c < end && (unsigned)(*c - '0') < 10)
            w = 10 * w + (uint64_t)(*c++ - '0');
        n_sig += (size_t)(c - fsig);
        frac_len = (size_t)(c - frac);
    }
    if (int_len + frac_len == 0 || n_sig > 19 || frac_len > 1000)
        return false;
    int exp10 = -(int)frac_len;
    if (c < end && *c == 'e') {
        c++;
        bool eneg = c < end && *c == '-';
        c += eneg;
        const char *e0 = c;
        int e = 0;
        for (; c < end && (unsigned)(*c - '0') < 10; c++) {
            if (e > 10000)
                return false;
            e = 10 * e + (*c - '0');
        }
        if (c == e0)
            return false;
        exp10 += eneg ? -e : e;
    }
    size_t i = (size_t)(c - s);
    if (i != n || w > ((uint64_t)1 << 53))
        return false;
    double v = (double)w;
    if (w == 0)
        v = 0;
    else if (exp10 >= 0 && exp10 <= 22)
        v *= exact_pow10[exp10];
    else if (exp10 < 0 && exp10 >= -22)
        v /= exact_pow10[-exp10];
    else
        return false;
    *out = neg ? -v : v;
    return true;
}

/* 10^k as an integer, k <= 8. */
static const uint64_t pow10_u64[9] = {1, 10, 100, 1000, 10000, 100000, 1000000, 10000000, 100000000};

/* The run of digits starting at s (at most 8, read as one 8-byte word: s[0..8)
 * must be readable): returns how many there are and adds their value to *w
 * (*w = *w * 10^k + digits). A byte is a digit when its high nibble is 3
 * both as read and with 6 added (0x30-0x39); a carry of that addition, or a
 * borrow of the subtraction below, starts only at a non-digit byte and
 * moves only into the bytes after it, which are not used. The digits'
 * value: the k digit bytes shifted to the word's top (the bytes below them
 * zero, leading zeros), then pairs, quads and the eight combined by three
 * multiplications (Lemire, "Number parsing at a gigabyte per second", 2021). */
static inline unsigned digits8(const char *s, uint64_t *w)
{
    uint64_t x;
    memcpy(&x, s, 8);
    const uint64_t hi = 0xf0f0f0f0f0f0f0f0u, three = 0x3030303030303030u;
    uint64_t odd = ((x & hi) ^ three) | (((x + 0x0606060606060606u) & hi) ^ three);
    unsigned k = odd ? (unsigned)__builtin_ctzll(odd) / 8 : 8;
    if (k == 0)
        return 0;
    uint64_t d = (x - three) << (8 * (8 - k));
    d = d * 10 + (d >> 8);
    d = ((d & 0x000000ff000000ffu) * 0x000f424000000064u + ((d >> 16) & 0x000000ff000000ffu) * 0x0000271000000001u) >>
        32;
    *w = *w * pow10_u64[k] + (uint32_t)d;
    return k;
}

/* The digits from src[p] on, added to *w as digits8 does (which takes them
 * 8 at a time while 8 bytes are left); returns the position after them. */
static inline size_t digit_run(const char *src, size_t len, size_t p, uint64_t *w)
{
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__ && defined(__GNUC__)
    while (p + 8 <= len) {
        unsigned k = digits8(src + p, w);
        p += k;
        if (k < 8)
            return p;
    }
#endif
    unsigned d;
    while (p < len && (d = (unsigned)(src[p] - '0')) < 10)
        *w = 10 * *w + d, p++;
    return p;
}

/* The number a mesh is made of, -?D*(.D*)? and nothing more in its run,
 * read in one pass from src[*pos]: the value ray_decimal_exact gives for
 * that run (the digits as one integer w, divided once by 10^decimals), and
 * *pos moved past it; false with nothing moved for any other run (an
 * exponent, a second '.' or '-', more than 19 digits counting leading
 * zeros, w above 2^53, a run as long as RAY_MAX_TOKEN), which the caller
 * gives the general path. At most 19 digits: w does not wrap, and the
 * decimals are at most 19 (10^19 is exact, <= 10^22). */
static inline __attribute__((always_inline)) bool plain_decimal(const char *src, size_t len, size_t *pos, double *out)
{
#if !defined(FLT_EVAL_METHOD) || FLT_EVAL_METHOD != 0
    return false; /* as ray_decimal_exact */
#endif
    size_t p = *pos;
    bool neg = p < len && src[p] == '-';
    p += neg;
    const size_t int_start = p;
    uint64_t w = 0;
    unsigned d;
    bool point;
    if (p + 1 < len && (d = (unsigned)(src[p] - '0')) < 10 && src[p + 1] == '.') {
        w = d, p++, point = true; /* "D.", a mesh's usual integer part: one test, no loop */
    } else {
        while (p < len && (d = (unsigned)(src[p] - '0')) < 10) /* mostly one digit: no word for it */
            w = 10 * w + d, p++;
        point = p < len && src[p] == '.';
    }
    size_t int_len = p - int_start, frac_len = 0;
    if (point) {
        const size_t frac = ++p;
        p = digit_run(src, len, p, &w);
        frac_len = p - frac;
    }
    /* 1 to 19 digits: the run (with its - and .) is shorter than RAY_MAX_TOKEN */
    _Static_assert(RAY_MAX_TOKEN > 21, "a run of 19 digits, - and . is a token");
    if (int_len + frac_len - 1 >= 19 || w > ((uint64_t)1 << 53) ||
        (p < len && (char_class[(unsigned char)src[p]] & C_NUMBER)))
        return false;
    double v = w == 0 ? 0 : (double)w / exact_pow10[frac_len]; /* 10^0 = 1: exact, as the other path's product */
    *out = neg ? -v : v;
    *pos = p;
    return true;
}

/* One number of a list at src[*pos]: plain_decimal, else the run of number
 * bytes as ray_decimal_exact takes it (ray_lexer_number_list's rule). */
static inline __attribute__((always_inline)) bool list_number(const char *src, size_t len, size_t *pos, double *out)
{
    if (plain_decimal(src, len, pos, out))
        return true;
    size_t run = 0;
    while (*pos + run < len && (char_class[(unsigned char)src[*pos + run]] & C_NUMBER))
        run++;
    if (run == 0 || run >= RAY_MAX_TOKEN || !ray_decimal_exact(src + *pos, run, out))
        return false;
    *pos += run;
    return true;
}

size_t ray_lexer_number_list(ray_lexer *lx, double *out, size_t *offsets, size_t max)
{
    const char *src = lx->src;
    size_t pos = lx->pos, len = lx->len, line_start = lx->line_start, n = 0;
    int line = lx->line;
    for (;;) {
        /* Blanks (a comment sends the list to the general path). */
        pos = skip_blanks(src, pos, len, &line, &line_start);
        if (pos >= len)
            return 0;
        if (n > 0) {
            if (src[pos] == ')')
                break;
            if (src[pos] != ',')
                return 0;
            pos++;
            pos = skip_blanks(src, pos, len, &line, &line_start);
        }
        if (n == max)
            return 0;
        size_t start = pos;
        if (!list_number(src, len, &pos, &out[n]))
            return 0;
        if (offsets)
            offsets[n] = start;
        n++;
    }
    lx->pos = pos + 1;
    lx->line = line;
    lx->line_start = line_start;
    return n;
}

/* ray_lexer_tuples' loop, inlined into copies whose checks are constants. */
static inline __attribute__((always_inline)) size_t tuples(ray_lexer *lx, double *out, size_t *offsets, size_t max,
                                                           int arity, double limit, bool whole, bool *ended)
{
    const char *src = lx->src;
    const size_t len = lx->len;
    size_t k = 0;
    *ended = false;
    while (k < max) {
        int line = lx->line;
        size_t line_start = lx->line_start;
        size_t pos = skip_blanks(src, lx->pos, len, &line, &line_start);
        if (pos >= len || src[pos] != '(')
            return k;
        pos++;
        double *v = out + (size_t)arity * k;
        for (int j = 0; j < arity; j++) {
            pos = skip_blanks(src, pos, len, &line, &line_start);
            if (j > 0) {
                if (pos >= len || src[pos] != ',')
                    return k;
                pos = skip_blanks(src, pos + 1, len, &line, &line_start);
            }
            if (offsets)
                offsets[(size_t)arity * k + (size_t)j] = pos;
            if (!list_number(src, len, &pos, &v[j]))
                return k;
            /* whole: 0 <= v < limit <= 2^64, so the conversion truncates v, as floor does */
            if (whole ? !(v[j] >= 0 && v[j] < limit && (double)(uint64_t)v[j] == v[j]) : fabs(v[j]) > limit)
                return k;
        }
        pos = skip_blanks(src, pos, len, &line, &line_start);
        if (pos >= len || src[pos] != ')')
            return k;
        pos = skip_blanks(src, pos + 1, len, &line, &line_start);
        k++;
        bool comma = pos < len && src[pos] == ',';
        lx->pos = pos + comma;
        lx->line = line;
        lx->line_start = line_start;
        if (!comma) {
            *ended = true;
            return k;
        }
    }
    return k;
}

size_t ray_lexer_tuples(ray_lexer *lx, double *out, size_t *offsets, size_t max, int arity, double limit, bool whole,
                        bool *ended)
{
    if (whole)
        return tuples(lx, out, offsets, max, arity, limit, true, ended);
    if (offsets)
        return tuples(lx, out, offsets, max, arity, limit, false, ended);
    return tuples(lx, out, NULL, max, arity, limit, false, ended);
}

bool ray_lexer_take(ray_lexer *lx, char c)
{
    lx->pos = skip_blanks(lx->src, lx->pos, lx->len, &lx->line, &lx->line_start);
    if (lx->pos >= lx->len || lx->src[lx->pos] != c)
        return false;
    lx->pos++;
    return true;
}

bool ray_lexer_next(ray_lexer *lx, ray_token *tok)
{
    if (!skip_space(lx))
        return false;
    tok->kind = RAY_TOK_EOF;
    tok->start = lx->src + lx->pos;
    tok->len = 0;
    tok->offset = lx->pos;
    tok->number = 0;
    tok->line = lx->line;
    tok->col = column(lx, lx->pos);
    int c = peekc(lx, 0);
    if (c == -1)
        return true;
    ray_token_kind punct = punct_kind[c];
    if (punct != RAY_TOK_EOF) {
        tok->kind = punct;
        tok->len = 1;
        advance_on_line(lx, 1);
        return true;
    }
    size_t avail = lx->len - lx->pos;
    if (is_class(c, C_DIGIT) || c == '-' || c == '.') {
        size_t n = 0;
        while (n < avail && (char_class[(unsigned char)tok->start[n]] & C_NUMBER))
            n++;
        if (n >= RAY_MAX_TOKEN) {
            prism_set_error(lx->err, PRISM_ERR_RANGE, lx->file, tok->line, tok->col,
                            "expected a number of at most %d characters, found one of %zu", RAY_MAX_TOKEN - 1, n);
            return false;
        }
        double v;
        if (!ray_decimal_exact(tok->start, n, &v)) {
            char buf[RAY_MAX_TOKEN];
            memcpy(buf, tok->start, n);
            buf[n] = '\0';
            char *end = NULL;
            v = strtod(buf, &end);
            if (end != buf + n)
                return number_error(lx, tok, buf, (size_t)(end - buf));
            if (!isfinite(v))
                return lex_error(lx, PRISM_ERR_RANGE, tok->line, tok->col, "expected a finite number, found '%s'",
                                 buf);
        }
        tok->kind = RAY_TOK_NUMBER;
        tok->number = v;
        tok->len = n;
        advance_on_line(lx, n);
        return true;
    }
    if (is_class(c, C_ALPHA)) {
        size_t n = 0;
        while (n < avail && (char_class[(unsigned char)tok->start[n]] & C_IDENT))
            n++;
        if (n >= RAY_MAX_TOKEN) {
            prism_set_error(lx->err, PRISM_ERR_RANGE, lx->file, tok->line, tok->col,
                            "expected an identifier of at most %d characters, found one of %zu", RAY_MAX_TOKEN - 1,
                            n);
            return false;
        }
        tok->kind = RAY_TOK_IDENT;
        tok->len = n;
        advance_on_line(lx, n);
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
        advance_on_line(lx, n + 1);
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
    /* The first byte rejects most keywords a parser tries in turn; strncmp
     * then stops at word's end, which must be the token's. */
    return tok->kind == RAY_TOK_IDENT && tok->start[0] == word[0] && strncmp(tok->start, word, tok->len) == 0 &&
           word[tok->len] == '\0';
}
