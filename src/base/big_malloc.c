/* big_malloc.c - see big_malloc.h. Measured on the dragon (16.6 MB binary
 * PLY, 871k triangles), first load in a process: 113 ms with malloc, most
 * of it page faults in read() and in the parser's output arrays. */
#ifndef _DEFAULT_SOURCE
#define _DEFAULT_SOURCE /* madvise */
#endif
#include "big_malloc.h"

#include <stdlib.h>
#include <sys/mman.h>

#define HUGE_PAGE ((size_t)2 << 20)
#define BIG_MIN ((size_t)4 << 20) /* below this, plain malloc: at most a few pages are wasted */

void *big_malloc(size_t bytes)
{
    if (bytes < BIG_MIN)
        return malloc(bytes);
    void *p = NULL;
    if (posix_memalign(&p, HUGE_PAGE, bytes) != 0)
        return NULL;
#ifdef MADV_HUGEPAGE
    madvise(p, bytes, MADV_HUGEPAGE); /* advice only: no huge pages is no error */
#endif
    return p;
}
