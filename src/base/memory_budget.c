/* memory_budget.c - the process-wide limit for decoded textures and meshes
 * and the per-scene budgets taken from it (memory_budget.h). The default is
 * 4 GiB, or half the physical memory when that is less: the 1-bit 8192 x 8192
 * PNG of 6 KiB that decodes to 768 MiB of float texels shows that file sizes
 * say nothing, and half the machine leaves room for the BVH, the image and
 * everything else running there. */
#include "memory_budget.h"

#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <unistd.h>

#include "error.h"

static atomic_size_t g_limit; /* 0: the default */

static size_t default_limit(void)
{
    size_t four_gib = (size_t)4 << 30;
    long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
    if (pages <= 0 || page <= 0)
        return four_gib;
    double half = 0.5 * (double)pages * (double)page;
    return half < (double)four_gib ? (size_t)half : four_gib;
}

void prism_set_memory_limit(size_t bytes) { atomic_store(&g_limit, bytes); }

size_t prism_memory_limit(void)
{
    size_t l = atomic_load(&g_limit);
    return l ? l : default_limit();
}

memory_budget memory_budget_make(void)
{
    memory_budget b = {prism_memory_limit(), 0};
    return b;
}

const char *memory_size_words(size_t bytes, char *buf, size_t size)
{
    static const char *const units[] = {"KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
    if (bytes < 1024) {
        snprintf(buf, size, "%zu byte%s", bytes, bytes == 1 ? "" : "s");
        return buf;
    }
    double v = (double)bytes;
    int u = -1;
    while (v >= 1024 && u < 5)
        v /= 1024, u++;
    /* Whole numbers stay whole ("4 GiB"); others get one decimal, or three significant digits. */
    if (v == (double)(long long)v)
        snprintf(buf, size, "%lld %s", (long long)v, units[u]);
    else
        snprintf(buf, size, v < 100 ? "%.1f %s" : "%.0f %s", v, units[u]);
    return buf;
}

prism_status memory_budget_take(memory_budget *b, size_t bytes, const char *path, const char *what,
                                prism_error *err)
{
    if (!b)
        return PRISM_OK;
    if (bytes <= b->limit && b->used <= b->limit - bytes) {
        b->used += bytes;
        return PRISM_OK;
    }
    char need[32], held[32], limit[32];
    memory_size_words(bytes, need, sizeof need);
    memory_size_words(b->used, held, sizeof held);
    memory_size_words(b->limit, limit, sizeof limit);
    if (b->used == 0)
        return prism_set_error(err, PRISM_ERR_LIMIT, path, 0, 0,
                               "%s takes %s decoded, more than the memory limit of %s", what, need, limit);
    return prism_set_error(err, PRISM_ERR_LIMIT, path, 0, 0,
                           "%s takes %s decoded; with the %s of textures and meshes already loaded that passes the "
                           "memory limit of %s", what, need, held, limit);
}

void memory_budget_give(memory_budget *b, size_t bytes)
{
    if (b)
        b->used = bytes < b->used ? b->used - bytes : 0;
}
