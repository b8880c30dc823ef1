/* merge.h - region renders as mergeable parts (merge.c): a part is a plain
 * PFM of the region's size plus a sidecar "<part>.region" recording where the
 * region sits in which frame; `prism merge` checks the parts tile the frame
 * exactly and writes the whole image. The format is documented in docs/mpi.md. */
#ifndef PRISM_CLI_MERGE_H
#define PRISM_CLI_MERGE_H

#include "prism.h"

/* 1 when opt->region selects a sub-rectangle (not all zero). */
int region_is_set(const prism_render_options *opt);

/* Writes a render's result: without a region exactly prism_image_write_with(img,
 * path, wo) (wo NULL: the defaults with opt->compat); with a region, img is the
 * region-sized image and, for a .pfm path, the sidecar path + ".region" is
 * written after it (both appear whole or not at all: if the sidecar fails the
 * PFM is removed again). */
prism_status region_write(const prism_image *img, const prism_render_options *opt,
                          const prism_image_write_options *wo, const char *path, prism_error *err);

/* prism merge PART.pfm... -o FILE: argv[0] is "merge"; returns the exit
 * status (0 success, 1 I/O failure, 2 usage or parts that do not fit). */
int cmd_merge(int argc, char **argv);

#endif
