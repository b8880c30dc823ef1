/* mhd_runtime.h - libmicrohttpd opened when `prism serve` starts instead of
 * when any prism starts. Linked in, it and the GnuTLS stack it pulls in
 * (about ten libraries) cost every `prism render` some 4 ms of start-up, a
 * tenth of a small course scene's whole run (docs/performance.md, "Course
 * scenes"). Include it after <microhttpd.h>: the MHD_ calls below then go
 * through a table that mhd_runtime_load() fills, with the header's own types. */
#ifndef PRISM_CLI_MHD_RUNTIME_H
#define PRISM_CLI_MHD_RUNTIME_H

#include <stddef.h>

typedef struct {
    __typeof__(&MHD_start_daemon) start_daemon;
    __typeof__(&MHD_stop_daemon) stop_daemon;
    __typeof__(&MHD_create_response_from_buffer) create_response_from_buffer;
    __typeof__(&MHD_add_response_header) add_response_header;
    __typeof__(&MHD_queue_response) queue_response;
    __typeof__(&MHD_destroy_response) destroy_response;
    __typeof__(&MHD_lookup_connection_value) lookup_connection_value;
    __typeof__(&MHD_get_connection_values) get_connection_values;
} mhd_runtime_api;

extern mhd_runtime_api mhd_runtime;

/* Opens the library once; 0, or -1 with why (for one line to the user). */
int mhd_runtime_load(char *why, size_t size);

#define MHD_start_daemon mhd_runtime.start_daemon
#define MHD_stop_daemon mhd_runtime.stop_daemon
#define MHD_create_response_from_buffer mhd_runtime.create_response_from_buffer
#define MHD_add_response_header mhd_runtime.add_response_header
#define MHD_queue_response mhd_runtime.queue_response
#define MHD_destroy_response mhd_runtime.destroy_response
#define MHD_lookup_connection_value mhd_runtime.lookup_connection_value
#define MHD_get_connection_values mhd_runtime.get_connection_values

#endif
