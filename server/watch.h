/* Watching the content folders with uv_fs_event (DESIGN.md §4): one watch
 * per folder (Linux has no recursive watch), events debounced so that a
 * package copied file by file is rescanned once, shortly after the last
 * write.  Loop thread only. */
#ifndef W3DC_WATCH_H
#define W3DC_WATCH_H

#include <stddef.h>

struct uv_loop_s;
struct w3dc_watch;

/* A watcher that calls changed(arg) debounce_ms after the last event. */
struct w3dc_watch *w3dc_watch_new(struct uv_loop_s *loop, unsigned debounce_ms,
                                  void (*changed)(void *arg), void *arg);
/* Watches exactly these folders from now on.  Returns the number of
 * folders that could not be watched (logged). */
size_t w3dc_watch_set(struct w3dc_watch *w, char *const *folders, size_t count);
/* Stops watching and frees the watcher once libuv has closed its handles. */
void w3dc_watch_close(struct w3dc_watch *w);

#endif
