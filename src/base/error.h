/* error.h - prism_set_error, used by every layer that can fail on input. */
#ifndef PRISM_ERROR_H
#define PRISM_ERROR_H

#include "prism.h"

/* Records the error in err (the first error wins: an err already holding one
 * keeps it) and returns its code. file may be NULL; line/col 0 = unknown. */
prism_status prism_set_error(prism_error *err, prism_status code, const char *file, int line, int col,
                             const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 6, 7)))
#endif
    ;

#endif
