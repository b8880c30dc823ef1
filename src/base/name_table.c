/* name_table.c - open addressing with linear probing, kept at most half
 * full; FNV-1a 64 hashes, compared before the strings. */
#include "name_table.h"

#include <stdlib.h>
#include <string.h>

void name_table_init(name_table *t) { memset(t, 0, sizeof *t); }

void name_table_free(name_table *t)
{
    free(t->slots);
    free(t->hashes);
    memset(t, 0, sizeof *t);
}

uint64_t name_table_hash(const char *name)
{
    uint64_t h = 0xcbf29ce484222325u;
    for (const unsigned char *c = (const unsigned char *)name; *c; c++)
        h = (h ^ *c) * 0x100000001b3u;
    return h;
}

long name_table_find(const name_table *t, const char *name, name_of_fn name_of, const void *user)
{
    if (!t->cap)
        return -1;
    uint64_t h = name_table_hash(name);
    for (size_t i = (size_t)h & (t->cap - 1);; i = (i + 1) & (t->cap - 1)) {
        if (!t->slots[i])
            return -1;
        uint32_t index = t->slots[i] - 1;
        if (t->hashes[i] == h && strcmp(name_of(user, index), name) == 0)
            return (long)index;
    }
}

static void put(uint32_t *slots, uint64_t *hashes, size_t cap, uint64_t h, uint32_t slot)
{
    size_t i = (size_t)h & (cap - 1);
    while (slots[i])
        i = (i + 1) & (cap - 1);
    slots[i] = slot;
    hashes[i] = h;
}

bool name_table_insert(name_table *t, const char *name, uint32_t index)
{
    if (index == UINT32_MAX)
        return false;
    if (2 * (t->n + 1) > t->cap) {
        size_t cap = t->cap ? 2 * t->cap : 64;
        uint32_t *slots = calloc(cap, sizeof *slots);
        uint64_t *hashes = malloc(cap * sizeof *hashes);
        if (!slots || !hashes) {
            free(slots);
            free(hashes);
            return false;
        }
        for (size_t i = 0; i < t->cap; i++)
            if (t->slots[i])
                put(slots, hashes, cap, t->hashes[i], t->slots[i]);
        free(t->slots);
        free(t->hashes);
        t->slots = slots;
        t->hashes = hashes;
        t->cap = cap;
    }
    put(t->slots, t->hashes, t->cap, name_table_hash(name), index + 1);
    t->n++;
    return true;
}
