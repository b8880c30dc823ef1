/* big_malloc.h - malloc for arrays of megabytes (file contents, mesh arrays). */
#ifndef PRISM_BIG_MALLOC_H
#define PRISM_BIG_MALLOC_H

#include <stddef.h>

/* As malloc (the result goes to free or realloc), but a block of several
 * megabytes starts on a 2 MiB boundary and asks for transparent huge pages:
 * filling fresh memory is otherwise dominated by one page fault per 4 KiB.
 * (The BVH builder maps its arrays itself: it reserves a worst case and
 * gives the unused tail back, which memory from malloc cannot do.) */
void *big_malloc(size_t bytes);

#endif
