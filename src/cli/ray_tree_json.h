/* ray_tree_json.h - the inspector's JSON (docs/inspector.md): a pixel
 * sample's ray tree and the scene as a viewer draws it, built with cJSON
 * from the public API. Shared by `prism trace-pixel --json` and `prism serve`. */
#ifndef PRISM_RAY_TREE_JSON_H
#define PRISM_RAY_TREE_JSON_H

#include <cjson/cJSON.h>

#include "prism.h"

#define PRISM_RAY_TREE_SCHEMA "prism-ray-tree/2"
#define PRISM_SCENE_SCHEMA "prism-scene/1"

/* {"schema": ..., "pixel": ..., "options": ..., "radiance": ..., "rays": [...]};
 * NULL when out of memory. */
cJSON *ray_tree_json(const prism_ray_tree *tree, const prism_render_options *opt, int x, int y, int k);

/* {"schema": ..., "camera": ..., "lights": [...], "objects": [...]}, with at
 * most max_triangles mesh triangles in all (the rest counted, not listed). */
cJSON *scene_json(const prism_scene *scene, size_t max_triangles);

#endif
