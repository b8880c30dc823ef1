/* mpi_loader.c - the CLI's side of mpi_render.h when MPI is built in: the MPI
 * front end (mpi_render.c) lives in the module prism-mpi.so, opened only when
 * a launcher started this process, so a plain run does not load Open MPI and
 * its libraries (hwloc, libevent, udev: about 2.5 ms of every start-up). The
 * module is looked for beside the executable (the build tree), then at its
 * installed place relative to it (PRISM_MPI_MODULE_REL). */
#include "mpi_render.h"
#include "mpi_launcher.h"

#include <dlfcn.h>
#include <limits.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#ifndef PRISM_MPI_MODULE_NAME
#define PRISM_MPI_MODULE_NAME "prism-mpi.so"
#endif
#ifndef PRISM_MPI_MODULE_REL
#define PRISM_MPI_MODULE_REL "../lib/prism/" PRISM_MPI_MODULE_NAME
#endif

typedef int (*render_fn)(const prism_scene *, const prism_render_options *, const prism_image_write_options *,
                         const char *, int);
typedef int (*failed_fn)(const char *);

int mpi_requested(void) { return mpi_launcher_job_size() >= 1; }

/* The module's entry point name, or NULL with the reason printed. */
static void *module_symbol(const char *name)
{
    static void *lib;
    char tried[2][PATH_MAX + 64];
    int n_tried = 0;
    if (!lib) {
        char exe[PATH_MAX];
        ssize_t len = readlink("/proc/self/exe", exe, sizeof exe - 1);
        if (len > 0) {
            exe[len] = 0;
            char *slash = strrchr(exe, '/');
            const char *rel[] = {PRISM_MPI_MODULE_NAME, PRISM_MPI_MODULE_REL};
            for (int i = 0; i < 2 && !lib && slash; i++) {
                snprintf(tried[n_tried], sizeof tried[n_tried], "%.*s/%s", (int)(slash - exe), exe, rel[i]);
                if (access(tried[n_tried], F_OK) != 0) {
                    n_tried++;
                    continue;
                }
                /* RTLD_GLOBAL: Open MPI's own plug-ins look up its symbols. */
                lib = dlopen(tried[n_tried], RTLD_NOW | RTLD_GLOBAL);
                if (!lib) {
                    fprintf(stderr, "prism: cannot load the MPI front end %s: %s\n", tried[n_tried], dlerror());
                    return NULL;
                }
            }
        }
        if (!lib) {
            fprintf(stderr, "prism: started by an MPI launcher, but the MPI front end %s is not installed",
                    PRISM_MPI_MODULE_NAME);
            for (int i = 0; i < n_tried; i++)
                fprintf(stderr, "%s%s", i ? ", " : " (looked for ", tried[i]);
            fprintf(stderr, "%s\n", n_tried ? ")" : "");
            return NULL;
        }
    }
    void *sym = dlsym(lib, name);
    if (!sym)
        fprintf(stderr, "prism: the MPI front end has no %s\n", name);
    return sym;
}

int mpi_render(const prism_scene *scene, const prism_render_options *opt, const prism_image_write_options *wo,
               const char *out_path, int quiet)
{
    render_fn fn;
    void *sym = module_symbol("mpi_render");
    if (!sym)
        return 2;
    memcpy(&fn, &sym, sizeof fn); /* ISO C has no object-to-function pointer cast */
    return fn(scene, opt, wo, out_path, quiet);
}

int mpi_scene_failed(const char *msg)
{
    failed_fn fn;
    void *sym = module_symbol("mpi_scene_failed");
    if (!sym) {
        fprintf(stderr, "%s\n", msg);
        return 2;
    }
    memcpy(&fn, &sym, sizeof fn);
    return fn(msg);
}
