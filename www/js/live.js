// Live bone animation (docs/HTTP.md "Streaming"): a GET of /live/{id}/{clip}
// is one long response, the BBA header then frames as they are published.
// liveFrames reads the fetch body's ReadableStream as it arrives and feeds
// the incremental decoder (decoders/bba.js), so each frame is decoded as
// soon as its last byte is in, not when the response ends.
import { Decoder } from './decoders/bba.js';

/**
 * Yields { header, frame } for every frame of the live stream at url, in
 * order: the server starts a viewer at an I-frame (a random access point,
 * BBA.md §5.4), so the first frame resets the pose.  Ends when the
 * publisher ends the stream; throws on an HTTP error (the Error's status
 * is the HTTP status: 404 = not live, 503 = unavailable), a corrupt stream
 * (BbaError) or a response cut inside a frame.  signal aborts the fetch.
 */
export async function* liveFrames(url, { signal, fetch: fetchImpl = fetch } = {}) {
  const resp = await fetchImpl(url, { signal, cache: 'no-store' });
  if (!resp.ok) throw Object.assign(new Error(`${url}: HTTP ${resp.status}`), { status: resp.status });
  const dec = new Decoder();
  const reader = resp.body.getReader();
  for (;;) {
    const { value, done } = await reader.read();
    if (done) break;
    dec.push(value);
    for (let frame; (frame = dec.next());) yield { header: dec.header, frame };
  }
  dec.finish();
}
