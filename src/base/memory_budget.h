/* memory_budget.h - the limit on decoded input held at once (memory_budget.c):
 * one process-wide limit (prism_set_memory_limit in prism.h) and a budget
 * per scene that every decoded texture and mesh is taken from, so that many
 * small compressed files cannot add up to more memory than the machine has. */
#ifndef PRISM_MEMORY_BUDGET_H
#define PRISM_MEMORY_BUDGET_H

#include <stddef.h>

#include "prism.h"

typedef struct {
    size_t limit; /* bytes */
    size_t used;
} memory_budget;

/* A budget of the current process-wide limit, nothing used. */
memory_budget memory_budget_make(void);

/* Takes bytes for the file path (what: "a 8192 x 8192 texture") from b, or
 * leaves b as it was and returns PRISM_ERR_LIMIT with err saying what the
 * file needs, what is held and the limit. b NULL: no limit. */
prism_status memory_budget_take(memory_budget *b, size_t bytes, const char *path, const char *what,
                                prism_error *err);

/* Gives bytes taken earlier back (a texture or mesh freed before the scene). */
void memory_budget_give(memory_budget *b, size_t bytes);

/* "768 MiB", "4 GiB", "1.5 KiB", "12 bytes" into buf; returns buf. */
const char *memory_size_words(size_t bytes, char *buf, size_t size);

#endif
