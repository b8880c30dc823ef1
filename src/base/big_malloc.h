/* big_malloc.h - memory for arrays of megabytes: malloc-compatible blocks
 * (file contents, mesh arrays) and reserved mappings (the BVH's arrays). */
#ifndef PRISM_BIG_MALLOC_H
#define PRISM_BIG_MALLOC_H

#include <stddef.h>

/* As malloc (the result goes to free or realloc), but a block of several
 * megabytes starts on a 2 MiB boundary and asks for transparent huge pages:
 * filling fresh memory is otherwise dominated by one page fault per 4 KiB. */
void *big_malloc(size_t bytes);

/* A private anonymous mapping of bytes on a 2 MiB boundary with huge pages
 * asked for; NULL on failure. Untouched pages cost no memory, so a caller may
 * reserve a worst case (the BVH builder: one node per reference) and give
 * the tail back: big_map_trim keeps the first used of its cap bytes.
 * big_map_free releases a mapping of which used bytes were kept. */
void *big_map(size_t bytes);
void big_map_trim(void *p, size_t cap, size_t used);
void big_map_free(void *p, size_t used);

#endif
