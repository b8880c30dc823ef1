/* mhd_runtime.c - see mhd_runtime.h. */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <sys/socket.h>

#include <microhttpd.h>

#include "mhd_runtime.h"

#ifndef PRISM_MHD_SONAME
#define PRISM_MHD_SONAME "libmicrohttpd.so.12"
#endif

mhd_runtime_api mhd_runtime;

int mhd_runtime_load(char *why, size_t size)
{
    static void *lib;
    if (lib)
        return 0;
    void *h = dlopen(PRISM_MHD_SONAME, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        snprintf(why, size, "cannot load %s (%s): install libmicrohttpd", PRISM_MHD_SONAME, dlerror());
        return -1;
    }
    struct {
        const char *name;
        void **slot;
    } syms[] = {
        {"MHD_start_daemon", (void **)&mhd_runtime.start_daemon},
        {"MHD_stop_daemon", (void **)&mhd_runtime.stop_daemon},
        {"MHD_create_response_from_buffer", (void **)&mhd_runtime.create_response_from_buffer},
        {"MHD_add_response_header", (void **)&mhd_runtime.add_response_header},
        {"MHD_queue_response", (void **)&mhd_runtime.queue_response},
        {"MHD_destroy_response", (void **)&mhd_runtime.destroy_response},
        {"MHD_lookup_connection_value", (void **)&mhd_runtime.lookup_connection_value},
        {"MHD_get_connection_values", (void **)&mhd_runtime.get_connection_values},
    };
    for (size_t i = 0; i < sizeof syms / sizeof syms[0]; i++) {
        *syms[i].slot = dlsym(h, syms[i].name);
        if (!*syms[i].slot) {
            snprintf(why, size, "%s has no %s", PRISM_MHD_SONAME, syms[i].name);
            dlclose(h);
            return -1;
        }
    }
    lib = h;
    return 0;
}
