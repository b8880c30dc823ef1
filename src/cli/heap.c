/* heap.c - see heap.h. On the virtual machines this runs on a page fault
 * costs 10-20 us, and a render of a small scene took a thousand or more of
 * them: the parser's lists growing, the meshes' arrays, the BVH builder's
 * scratch, zlib's state, each fresh memory from the system on 4 KiB pages.
 * glibc's malloc is told to grow its heap 64 MiB at a time, to serve blocks
 * below 32 MiB from it (not from mmap, which hands back fresh pages each
 * time) and never to shrink it; the heap is then asked for transparent huge
 * pages, so one fault brings in 2 MiB. The library never does this: it is
 * the command's choice for its own process. */
#ifndef _DEFAULT_SOURCE
#define _DEFAULT_SOURCE /* sbrk, madvise */
#endif
#include "heap.h"

#include <stdint.h>
#include <stdlib.h>
#include <unistd.h>
#if defined(__GLIBC__)
#include <malloc.h>
#include <sys/mman.h>
#endif

#define HUGE_PAGE ((uintptr_t)2 << 20)

void cli_heap_setup(void)
{
#if defined(__GLIBC__) && defined(M_TOP_PAD) && defined(MADV_HUGEPAGE)
    if (!mallopt(M_MMAP_THRESHOLD, 32 << 20) || !mallopt(M_TRIM_THRESHOLD, INT32_MAX) ||
        !mallopt(M_TOP_PAD, 64 << 20) || !mallopt(M_ARENA_MAX, 1))
        return;
    /* The heap starts at the program break, anywhere in a 2 MiB page. The
     * break is moved to one small page before a boundary, so that the
     * first block below (whose headers are the heap's first writes) lands
     * in that small page and all that follows the boundary can be huge: a
     * range whose first small page has been touched is no longer filled by
     * a huge page. glibc takes the break as it finds it; the gap is never
     * touched. */
    char *start = sbrk(0);
    long page = sysconf(_SC_PAGESIZE);
    if (start == (void *)-1 || page <= 0 || (uintptr_t)page >= HUGE_PAGE)
        return;
    uintptr_t want = (((uintptr_t)start + (uintptr_t)page + HUGE_PAGE - 1) & ~(HUGE_PAGE - 1)) - (uintptr_t)page;
    if (want > (uintptr_t)start && sbrk((intptr_t)(want - (uintptr_t)start)) != (void *)-1)
        start = (char *)want;
    /* The first block grows the heap by the pad: the whole huge pages from
     * there to the new break are the heap's future. */
    void *first = malloc(1);
    void *end = sbrk(0);
    if (first && end != (void *)-1) {
        uintptr_t from = (uintptr_t)first < (uintptr_t)start ? (uintptr_t)first : (uintptr_t)start;
        uintptr_t lo = (from + HUGE_PAGE - 1) & ~(HUGE_PAGE - 1), hi = (uintptr_t)end & ~(HUGE_PAGE - 1);
        if (hi > lo)
            madvise((void *)lo, hi - lo, MADV_HUGEPAGE);
    }
    free(first);
#endif
}
