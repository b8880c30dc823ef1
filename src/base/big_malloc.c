/* big_malloc.c - see big_malloc.h. big_malloc: Measured on the dragon (16.6 MB binary
 * PLY, 871k triangles), first load in a process: 113 ms with malloc, most
 * of it page faults in read() and in the parser's output arrays. */
#ifndef _DEFAULT_SOURCE
#define _DEFAULT_SOURCE /* madvise */
#endif
#include "big_malloc.h"

#include <stdint.h>
#include <stdlib.h>
#include <sys/mman.h>
#include <unistd.h>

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

static size_t page_round(size_t bytes)
{
    size_t pg = (size_t)sysconf(_SC_PAGESIZE);
    return (bytes + pg - 1) / pg * pg;
}

/* Big arrays come straight from mmap, asking for transparent huge pages:
 * page faults, not arithmetic, dominated the build on 4 KiB pages. They
 * start on a 2 MiB boundary, so that huge pages cover them from their first
 * byte and the arrays keep the same alignment from run to run: with the
 * base wherever mmap put it, Sponza's shadow rays took 79-87 ms in some runs
 * and 115-125 ms in others (the same tree); aligned, 81-84 ms in every run. */
void *big_map(size_t bytes)
{
    if (bytes == 0)
        bytes = 1;
    size_t span = bytes + HUGE_PAGE;
    char *q = mmap(NULL, span, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (q == MAP_FAILED)
        return NULL;
    /* Give back the part before the boundary and the part after the array. */
    char *p = (char *)(((uintptr_t)q + HUGE_PAGE - 1) & ~(uintptr_t)(HUGE_PAGE - 1));
    if (p > q)
        munmap(q, (size_t)(p - q));
    size_t keep = page_round(bytes), after = (size_t)(q + span - p);
    if (after > keep)
        munmap(p + keep, after - keep);
#ifdef MADV_HUGEPAGE
    madvise(p, bytes, MADV_HUGEPAGE);
#endif
    return p;
}

void big_map_trim(void *p, size_t cap, size_t used)
{
    size_t keep = page_round(used ? used : 1), all = page_round(cap ? cap : 1);
    if (p && keep < all)
        munmap((char *)p + keep, all - keep);
}

void big_map_free(void *p, size_t used)
{
    if (p)
        munmap(p, page_round(used ? used : 1));
}
