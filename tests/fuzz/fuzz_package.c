/* Fuzz target of decoders/package: parse -> write -> parse -> write; a
 * package that parses must write a text that parses and writes the same
 * text again.  The input also goes through the URL rules and resolve. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "package.h"

static void check_url(const uint8_t *data, size_t size)
{
    char url[256], out[300];
    const char *why;
    int rc;
    if (size >= sizeof url)
        return;
    memcpy(url, data, size);
    url[size] = 0;
    why = w3dc_package_url_problem(url);
    rc = w3dc_package_resolve("dir", url, out, sizeof out);
    /* Resolve refuses exactly what the rules refuse, and a name it accepts
     * never climbs out of the folder. */
    if ((why != NULL) != (rc == W3DC_PACKAGE_BAD_URL))
        abort();
    if (!why && (url[0] == '/' || strchr(url, '\\') || strcmp(url, "..") == 0 ||
                 strncmp(url, "../", 3) == 0 || strstr(url, "/../") ||
                 (strlen(url) >= 3 && strcmp(url + strlen(url) - 3, "/..") == 0)))
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static struct w3dc_package_report report;
    struct w3dc_package a, b;
    char *t1 = NULL, *t2 = NULL;
    size_t n1, n2;
    check_url(data, size);
    if (w3dc_package_parse((const char *)data, size, NULL, &a, &report) != W3DC_PACKAGE_OK) {
        w3dc_package_free(&a);
        return 0;
    }
    if (w3dc_package_write(&a, &t1, &n1) != W3DC_PACKAGE_OK)
        abort();
    if (w3dc_package_parse(t1, n1, NULL, &b, &report) != W3DC_PACKAGE_OK)
        abort();
    if (w3dc_package_write(&b, &t2, &n2) != W3DC_PACKAGE_OK || n1 != n2 || memcmp(t1, t2, n1))
        abort();
    free(t1);
    free(t2);
    w3dc_package_free(&a);
    w3dc_package_free(&b);
    return 0;
}
