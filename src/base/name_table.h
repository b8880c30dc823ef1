/* name_table.h - a string -> index map by open addressing (name_table.c),
 * for the names a scene file defines (materials, texture paths): lookups stay
 * O(1) however many names a file holds. The table stores indices into the
 * caller's own array and a hash of each name; the caller keeps the strings. */
#ifndef PRISM_NAME_TABLE_H
#define PRISM_NAME_TABLE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef struct {
    uint32_t *slots;  /* index + 1, 0 = empty */
    uint64_t *hashes; /* hash of the name in each slot */
    size_t cap;       /* a power of two, or 0 */
    size_t n;
} name_table;

/* Called by name_table_find to compare a stored index's name with a key. */
typedef const char *(*name_of_fn)(const void *user, uint32_t index);

void name_table_init(name_table *t);
void name_table_free(name_table *t);
uint64_t name_table_hash(const char *name);
/* The index stored for name, or -1. */
long name_table_find(const name_table *t, const char *name, name_of_fn name_of, const void *user);
/* Stores index for name (which must not be in the table yet); false when out of memory. */
bool name_table_insert(name_table *t, const char *name, uint32_t index);

#endif
