/* The API's JSON documents (docs/HTTP.md): the catalog listing of
 * /api/objects and an object's manifest.  It owns their shape and nothing
 * else: the catalog, the representations (for decoded sizes) and the live
 * streams (for "live") are read from their modules, and the site's
 * handlers serve, cache and revalidate the documents.  Loop thread only. */
#ifndef W3DC_API_H
#define W3DC_API_H

#include <cjson/cJSON.h>

#include "buf.h"
#include "catalog.h"
#include "forms.h"
#include "live.h"
#include "policy.h"

/* What the documents are made of. */
struct w3dc_api_sources {
    const struct w3dc_catalog *catalog;
    const struct w3dc_forms *forms;
    const struct w3dc_live *live;
};

/* The text of /api/objects (with the invalid packages too when all);
 * NULL when memory is out. */
struct w3dc_buf *w3dc_api_catalog(const struct w3dc_api_sources *s, int all);
/* The manifest of object o for decision d (reason says why), or NULL with
 * *missing set to the first file whose decoded size is not known yet (a
 * decode tells it; then the manifest is built again). */
cJSON *w3dc_api_manifest(const struct w3dc_api_sources *s, const struct w3dc_object *o,
                         enum w3dc_decision d, const char *reason, int *missing);

#endif
