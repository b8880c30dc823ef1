/* mpi_render.h - one frame rendered across the ranks of an MPI job
 * (mpi_render.c): rank 0 hands out tiles and writes the image, every rank
 * renders with its own threads. Built with MPI when PRISM_HAVE_MPI is defined,
 * as the module prism-mpi.so that the CLI opens only under a launcher
 * (mpi_loader.c); otherwise a stub that explains how to get it. Running it:
 * docs/mpi.md. */
#ifndef PRISM_CLI_MPI_RENDER_H
#define PRISM_CLI_MPI_RENDER_H

#include "prism.h"
#include "merge.h" /* cmd_merge, region_write: main.c reaches them through this header */

/* 1 when this process was started by an MPI launcher (mpirun/mpiexec/srun
 * set OMPI_COMM_WORLD_SIZE or PMI_SIZE): with MPI built in, for any job size;
 * in the stub, only for a job of more than one process. */
int mpi_requested(void);

/* Renders opt's frame (or opt->region of it) across the job and, on rank 0,
 * writes it to out_path with wo (a region as a mergeable part, see merge.h). Every
 * rank must call it with the same scene file and options. Returns the exit
 * status: 0, 1 runtime failure (a rank died or went silent, I/O), 2 bad input
 * or no MPI, 130 interrupted. Nothing is written unless the whole frame is done. */
int mpi_render(const prism_scene *scene, const prism_render_options *opt, const prism_image_write_options *wo,
               const char *out_path, int quiet);

/* For a rank whose scene failed to load (msg says why): joins the job just to
 * let rank 0 report every such rank (host, message) once, then returns 2.
 * Without it the rank would exit before MPI_Init and mpirun would abort the job
 * with its own, vaguer message. Stub: prints msg, returns 2. */
int mpi_scene_failed(const char *msg);

#endif
