/* droplet_phase_time.c - wall time of tabulating the rain's phase function
 * (optics/droplet_phase.h) with the defaults the renderer uses: water, orders
 * 0..6, 80 wavelengths, 8192 impact parameters, the real sun's 0.27 degree disk.
 * Prints each run's seconds. Usage: droplet_phase_time [RUNS] (bench/rainbow.sh). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "optics/droplet_phase.h"

int main(int argc, char **argv)
{
    int runs = argc > 1 ? atoi(argv[1]) : 5;
    dispersion water;
    if (!dispersion_from_glass("water", &water))
        return 1;
    droplet_phase_options o;
    droplet_phase_options_default(&o);
    o.sun_radius = 0.27 * M_PI / 180;
    for (int i = 0; i < runs; i++) {
        struct timespec a, b;
        clock_gettime(CLOCK_MONOTONIC, &a);
        droplet_phase dp;
        if (!droplet_phase_build(&dp, &water, &o))
            return 1;
        clock_gettime(CLOCK_MONOTONIC, &b);
        printf("%.4f\n", (double)(b.tv_sec - a.tv_sec) + 1e-9 * (double)(b.tv_nsec - a.tv_nsec));
        droplet_phase_free(&dp);
    }
    return 0;
}
