/* web_assets.h - the page of `prism serve` (src/cli/web/), compiled into the
 * binary by src/cli/web/embed.cmake: a fixed table, looked up by exact name. */
#ifndef PRISM_WEB_ASSETS_H
#define PRISM_WEB_ASSETS_H

#include <stddef.h>

typedef struct {
    const char *name; /* file name in src/cli/web/; NULL ends the table */
    const unsigned char *data;
    size_t size;
} web_asset;

extern const web_asset web_assets[];

#endif
