/* mesh_bvh_layout.h - memory layout of the triangle BVH shared by its builder
 * (mesh_bvh_build*.c) and its traversal (mesh_bvh_traverse*.c); nobody else reads it.
 * 4-wide nodes with SoA child boxes and SoA leaf blocks of 4 triangles, after
 * Embree's BVH4/Triangle4 (Wald et al. 2014, "Embree: a kernel framework"). */
#ifndef PRISM_MESH_BVH_LAYOUT_H
#define PRISM_MESH_BVH_LAYOUT_H

#include <stddef.h>
#include <stdbool.h>
#include <stdint.h>

#include "mesh_bvh.h"

#define MBVH_WIDTH 4           /* lanes of a leaf block, and of the SSE2 node */
#define MBVH_WIDTH8 8          /* the AVX2 node (runtime-selected, see mesh_bvh_traverse.c) */
#define MBVH_MAX_LEAF_TRIS 16  /* 4 blocks: fits the 2-bit block count below */
#define MBVH_MAX_DEPTH 64      /* node levels; the builder forces median splits to stay below */
#define MBVH_STACK_SIZE (7 * MBVH_MAX_DEPTH + 8) /* each level pushes at most width-1 siblings; +8: the
                                                  * 8-wide sort stores all 8 slots (push_sorted8) */

/* Child references (uint32_t):
 *   inner node: index into nodes[], bit 31 clear;
 *   leaf:       bit 31 set, bits 29..30 = number of blocks - 1, bits 0..28 = first block;
 *   empty slot: MBVH_EMPTY, whose box is inverted (lo = +inf, hi = -inf) so no ray enters it. */
#define MBVH_LEAF_BIT 0x80000000u
#define MBVH_EMPTY 0xffffffffu
#define MBVH_BLOCK_SHIFT 29
#define MBVH_BLOCK_MASK 0x1fffffffu
#define MBVH_MAX_BLOCKS ((size_t)MBVH_BLOCK_MASK)

/* 128 bytes, 64-aligned: two cache lines. box[2*axis] is the low and
 * box[2*axis+1] the high bound of that axis for each of the 4 children, so a
 * ray picks near/far planes by index from its direction signs (no branches). */
typedef struct {
    float box[6][MBVH_WIDTH];      /* lo_x hi_x lo_y hi_y lo_z hi_z, object space */
    uint32_t child[MBVH_WIDTH];    /* child references, see above */
    uint32_t n_tris[MBVH_WIDTH];   /* triangles in a leaf child (stats only), 0 otherwise */
} mbvh_node;

/* The 8-wide node, 256 bytes, 64-aligned (four cache lines), same scheme. */
typedef struct {
    float box[6][MBVH_WIDTH8];
    uint32_t child[MBVH_WIDTH8];
    uint32_t n_tris[MBVH_WIDTH8];
} mbvh_node8;

/* 160 bytes: four triangles, each vertex stored as read (no precomputed
 * edges: the watertight test needs the exact shared vertices, Woop et al. 2013).
 * Unused lanes hold NaN vertices, which fail every edge test, and prim ~0. */
typedef struct {
    float v[3][3][MBVH_WIDTH]; /* [vertex][axis][lane] */
    uint32_t prim[MBVH_WIDTH]; /* triangle index in the mesh */
} mbvh_tri4;

struct mesh_bvh {
    int width;           /* 4: nodes are mbvh_node; 8: nodes8 are mbvh_node8 */
    bool avx512;         /* width 8: the queries run in their AVX-512VL compilation */
    bool heap_arrays;    /* nodes and blocks from malloc (small trees), else mappings */
    mbvh_node *nodes;    /* n_nodes when width 4, 64-aligned, root first when root is inner */
    mbvh_node8 *nodes8;  /* n_nodes when width 8 */
    mbvh_tri4 *blocks;   /* n_blocks, 64-aligned */
    size_t n_nodes, n_blocks;
    uint32_t root;       /* child reference of the root (inner, leaf or empty) */
    float lo[3], hi[3];  /* bounds of all triangles; lo > hi when empty */
    int has_split_refs;  /* some triangle is referenced by more than one leaf (SBVH) */
    float fused_slack_max; /* a ray takes the fused slab test while its error slack, times |d|,
                            * stays below this: 2^-12 of the largest side of the bounds */
    prism_accel_stats stats;
};

#endif
