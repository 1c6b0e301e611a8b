// node longclip.mjs SRC_DIR DST_DIR REPEAT: a copy of the package folder
// SRC_DIR (one clip) as DST_DIR whose only clip, "long", is the first clip
// of SRC_DIR played REPEAT times over.  Valid BBA: the copied stream starts
// with an I-frame, which resets the decoder (BBA.md §5.4), so its frames can
// follow themselves; numOutputFrames is multiplied accordingly (§5.2).
import { copyFileSync, mkdirSync, readdirSync, readFileSync, writeFileSync } from 'node:fs';
import { basename, join } from 'node:path';
import { probe } from '../../www/js/decoders/bba.js';

const [src, dst, repeat] = [process.argv[2], process.argv[3], Number(process.argv[4])];
const id = basename(dst), pkg = JSON.parse(readFileSync(join(src, `${basename(src)}.json`), 'utf8'));
const shape = pkg.object.shapes.find(s => s.animation && s.animation.bba_streams && s.animation.bba_streams.length);
if (!shape || !(repeat >= 1)) throw new Error(`usage: longclip.mjs SRC_DIR DST_DIR REPEAT (SRC_DIR with a clip)`);
const bytes = new Uint8Array(readFileSync(join(src, shape.animation.bba_streams[0].fileName)));
const h = probe(bytes);
const frames = bytes.subarray(h.size), out = new Uint8Array(h.size + repeat * frames.length);
out.set(bytes.subarray(0, h.size));
new DataView(out.buffer).setUint32(16, h.numOutputFrames * repeat);
for (let i = 0; i < repeat; i++) out.set(frames, h.size + i * frames.length);

mkdirSync(dst, { recursive: true });
for (const f of readdirSync(src)) if (!/\.(json|bba)$/.test(f)) copyFileSync(join(src, f), join(dst, f));
writeFileSync(join(dst, 'long.bba'), out);
shape.animation.bba_streams = [{ name: 'long', fileName: 'long.bba' }];
pkg.object.name = id;
writeFileSync(join(dst, `${id}.json`), JSON.stringify(pkg, null, 2));
