#include "watch.h"

#include <stdlib.h>
#include <string.h>
#include <uv.h>

#include "log.h"

struct w3dc_watch {
    uv_timer_t debounce;   /* its data is the watcher */
    unsigned debounce_ms;
    void (*changed)(void *arg);
    void *arg;
    uv_fs_event_t **events;
    size_t count;
};

static void free_handle(uv_handle_t *h)
{
    free(h);
}

static void fire(uv_timer_t *t)
{
    struct w3dc_watch *w = t->data;
    w->changed(w->arg);
}

static void on_event(uv_fs_event_t *e, const char *name, int events, int status)
{
    (void)name;
    (void)events;
    struct w3dc_watch *w = e->data;
    if (status < 0)
        w3dc_log(W3DC_LOG_WARN, "watch: %s", uv_strerror(status));
    uv_timer_start(&w->debounce, fire, w->debounce_ms, 0);
}

struct w3dc_watch *w3dc_watch_new(struct uv_loop_s *loop, unsigned debounce_ms,
                                  void (*changed)(void *arg), void *arg)
{
    struct w3dc_watch *w = calloc(1, sizeof *w);
    if (!w)
        return NULL;
    uv_timer_init(loop, &w->debounce);
    w->debounce.data = w;
    w->debounce_ms = debounce_ms;
    w->changed = changed;
    w->arg = arg;
    return w;
}

static void drop_events(struct w3dc_watch *w)
{
    for (size_t i = 0; i < w->count; i++)
        uv_close((uv_handle_t *)w->events[i], free_handle);
    free(w->events);
    w->events = NULL;
    w->count = 0;
}

/* The index in events[0, n) of the watch on folder, or n. */
static size_t find_event(uv_fs_event_t **events, size_t n, const char *folder)
{
    for (size_t i = 0; i < n; i++) {
        char path[4096];
        size_t size = sizeof path;
        if (events[i] && uv_fs_event_getpath(events[i], path, &size) == 0 &&
            strcmp(path, folder) == 0)
            return i;
    }
    return n;
}

size_t w3dc_watch_set(struct w3dc_watch *w, char *const *folders, size_t count)
{
    /* A folder watched before keeps its watch: closing it would drop the
     * events not yet read, and the rescan that calls this takes a while,
     * so a package moved in meanwhile would go unseen until the next
     * change (found by tests/faults: a package moved in during the rescan
     * of two oversized ones stayed out for good). */
    uv_fs_event_t **old = w->events;
    size_t nold = w->count, failures = 0, added = 0;
    if (!(w->events = calloc(count ? count : 1, sizeof *w->events))) {
        w->events = old;
        return count;
    }
    w->count = 0;
    for (size_t i = 0; i < count; i++) {
        size_t at = find_event(old, nold, folders[i]);
        if (at < nold) {
            w->events[w->count++] = old[at];
            old[at] = NULL;
            continue;
        }
        uv_fs_event_t *e = malloc(sizeof *e);
        int rc = e ? uv_fs_event_init(w->debounce.loop, e) : UV_ENOMEM;
        if (rc == 0) {
            e->data = w;
            w->events[w->count++] = e;
            rc = uv_fs_event_start(e, on_event, folders[i], 0);
            added += rc == 0;
        } else {
            free(e);
        }
        if (rc != 0) {
            w3dc_log(W3DC_LOG_WARN, "watch %s: %s (changes there need SIGHUP)", folders[i],
                     uv_strerror(rc));
            failures++;
        }
    }
    for (size_t i = 0; i < nold; i++)
        if (old[i])
            uv_close((uv_handle_t *)old[i], free_handle);
    free(old);
    /* A folder new since the last set may have changed between the scan
     * that found it and the start of its watch: one more look. */
    if (added && nold)
        uv_timer_start(&w->debounce, fire, w->debounce_ms, 0);
    return failures;
}

static void free_watch(uv_handle_t *h)
{
    free(h->data);
}

void w3dc_watch_close(struct w3dc_watch *w)
{
    if (!w)
        return;
    drop_events(w);
    uv_close((uv_handle_t *)&w->debounce, free_watch);
}
