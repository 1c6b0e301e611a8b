// A live viewer in Node with the viewer's own module (www/js/live.js):
// prints "frames=N first=TYPE" once the stream ends, or the error.
import { liveFrames } from '../../www/js/live.js';
import { FRAME_I } from '../../www/js/decoders/bba.js';

let n = 0, first = -1;
try {
  for await (const { frame } of liveFrames(process.argv[2])) {
    if (n++ === 0) first = frame.type;
  }
  console.log(`frames=${n} first=${first === FRAME_I ? 'I' : first}`);
} catch (e) {
  console.log(`error after ${n} frames: ${e.message}`);
  process.exit(1);
}
