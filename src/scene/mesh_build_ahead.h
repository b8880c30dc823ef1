/* mesh_build_ahead.h - the triangle BVHs of a scene's meshes built on a
 * second thread while the parser reads on: a mesh handed over once it is
 * final (its positions and indices no longer change) gets its tree in the
 * background; scene_prepare (and scene_free) wait for the builder before
 * touching a mesh's bvh and build any tree still missing themselves. The
 * trees are the ones scene_prepare builds (the same call and options). */
#ifndef PRISM_MESH_BUILD_AHEAD_H
#define PRISM_MESH_BUILD_AHEAD_H

#include "mesh.h"

typedef struct mesh_build_ahead mesh_build_ahead;

/* Queues m's tree on *b's thread, starting it (and *b) at the first mesh;
 * on one core, or if the thread or the queue cannot be had, does nothing
 * (the tree is then built by scene_prepare). m must stay alive and
 * unchanged until mesh_build_ahead_finish. */
void mesh_build_ahead_add(mesh_build_ahead **b, mesh *m);
/* Waits for every queued tree and frees *b (NULL afterwards; NULL is a no-op). */
void mesh_build_ahead_finish(mesh_build_ahead **b);
/* m's tree (m->bvh), as scene_prepare builds it; the status of a failure. */
prism_status mesh_build_ahead_tree(mesh *m);

#endif
