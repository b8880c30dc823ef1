/* mpi_launcher.h - whether an MPI launcher started this process, read from
 * the environment alone (so the check needs no MPI library loaded). */
#ifndef PRISM_CLI_MPI_LAUNCHER_H
#define PRISM_CLI_MPI_LAUNCHER_H

#include <stdlib.h>

/* The job size launchers announce: Open MPI's mpirun, and PMI (MPICH/Hydra,
 * Intel MPI, Slurm's srun); 0 when none did. */
static inline int mpi_launcher_job_size(void)
{
    const char *vars[] = {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"};
    for (size_t i = 0; i < sizeof vars / sizeof vars[0]; i++) {
        const char *v = getenv(vars[i]);
        if (v && *v)
            return atoi(v);
    }
    return 0;
}

#endif
