// Plays a live clip (docs/HTTP.md "Streaming") on an object's skeleton:
// each frame from liveFrames goes through a decoders/pose.js Clip, and the
// latest key pose becomes local matrices in the layout the viewer's Skin
// takes (skin.js), so the palette is made as for a packaged clip.
//
// BBA frames address bones by boneID and start from the ANM fields, so
// the raw ANM skeleton is fetched here even when the viewer got it decoded
// (W3DS); its bone order is the W3DS one (both are the ANM file order).
import { liveFrames } from './live.js';
import { parse } from './decoders/anm.js';
import { FRAME_I } from './decoders/bba.js';
import { skeleton, Clip, localMatrix, POSE_STRIDE } from './decoders/pose.js';
import { fetchBytes } from './fetch.js';

const RETRY_MIN_MS = 250, RETRY_MAX_MS = 4000;

export class LivePlayer {
    /**
     * url: the live stream; skeletonUrl: the object's ANM (a ?repr=decoded
     * suffix is dropped); onFrame() is called after each frame is applied
     * and whenever status changes.  run() plays for the page's lifetime; it
     * throws only when the skeleton does not load or parse (AnmError).
     */
    constructor(url, skeletonUrl, onFrame) {
        this.url = url;
        this.skeletonUrl = skeletonUrl.replace(/[?&]repr=decoded$/, '');
        this.onFrame = onFrame;
        this.frames = 0;        // frames received over every connection
        this.connects = 0;
        this.locals = null;     // Float32Array, 16 per bone: the latest pose
        // 'connecting', 'live' (frames come), 'ended' (the stream ended or is
        // not live) or 'unreachable' (an HTTP error, a dropped connection,
        // error says which); retryMs: the pause before the next attempt.
        this.status = 'connecting';
        this.error = null;
        this.retryMs = 0;
    }

    setStatus(status, error = null) {
        this.status = status;
        this.error = error;
        this.onFrame();
    }

    async run() {
        const got = await fetchBytes(this.skeletonUrl, 0, () => {}, 'live skeleton');
        this.skel = skeleton(parse(new Uint8Array(got.buffer)));
        this.boneCount = this.skel.boneCount;
        const pose = new Float64Array(this.boneCount * POSE_STRIDE);
        const locals = new Float32Array(16 * this.boneCount);
        let retry = RETRY_MIN_MS;
        for (;;) {
            // A connection (re)starts at the server's latest I-frame, which
            // resets the pose (BBA.md §5.4): a fresh Clip per I-frame keeps
            // only the keys since it, not the whole broadcast.
            let clip = null;
            try {
                this.connects++;
                for await (const { header, frame } of liveFrames(this.url)) {
                    if (frame.skipped) continue;
                    if (!clip || frame.type === FRAME_I) clip = new Clip(this.skel, header);
                    clip.addFrame(frame);
                    clip.sample(clip.numFrames - 1, pose);
                    for (let b = 0; b < this.boneCount; b++) localMatrix(pose, b, locals.subarray(16 * b, 16 * b + 16));
                    this.locals = locals;
                    this.frames++;
                    retry = RETRY_MIN_MS;
                    if (this.status !== 'live') this.setStatus('live');
                    else this.onFrame();
                }
                this.retryMs = retry;
                this.setStatus('ended');
            } catch (e) {
                console.warn('w3dc: live stream', this.url, 'dropped:', e.message);
                this.retryMs = retry;
                this.setStatus(e.status === 404 ? 'ended' : 'unreachable', e.message);
            }
            // Ended or dropped: the stream may come back (a publisher
            // restarting, an instance or Redis back), so keep asking, less
            // and less often; the page says so meanwhile.
            await new Promise(r => setTimeout(r, retry));
            retry = Math.min(RETRY_MAX_MS, 2 * retry);
            this.setStatus('connecting');
        }
    }
}
