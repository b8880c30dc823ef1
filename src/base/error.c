/* error.c - filling and formatting prism_error, the one error channel of the
 * library (the library never prints; the CLI formats and prints). */
#include "error.h"

#include <stdarg.h>
#include <stdio.h>

prism_status prism_set_error(prism_error *err, prism_status code, const char *file, int line, int col,
                             const char *fmt, ...)
{
    if (!err)
        return code;
    /* The first error wins: a caller that already recorded one keeps it. */
    if (err->code != PRISM_OK)
        return err->code;
    err->code = code;
    snprintf(err->file, sizeof err->file, "%s", file ? file : "");
    err->line = line;
    err->col = col;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err->msg, sizeof err->msg, fmt, ap);
    va_end(ap);
    return code;
}

void prism_error_format(const prism_error *err, char *buf, size_t size)
{
    if (err->file[0] && err->line > 0)
        snprintf(buf, size, "%s:%d:%d: %s", err->file, err->line, err->col > 0 ? err->col : 1, err->msg);
    else if (err->file[0])
        snprintf(buf, size, "%s: %s", err->file, err->msg);
    else
        snprintf(buf, size, "%s", err->msg);
}

const char *prism_status_string(prism_status s)
{
    switch (s) {
    case PRISM_OK: return "ok";
    case PRISM_ERR_IO: return "i/o error";
    case PRISM_ERR_PARSE: return "parse error";
    case PRISM_ERR_RANGE: return "value out of range";
    case PRISM_ERR_NOMEM: return "out of memory";
    case PRISM_ERR_INVALID_ARG: return "invalid argument";
    case PRISM_ERR_INTERRUPTED: return "interrupted";
    case PRISM_ERR_LIMIT: return "over the memory limit";
    }
    return "unknown error";
}

const char *prism_version(void) { return PRISM_VERSION_STRING; }

