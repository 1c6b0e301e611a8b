// A minimal PNG reader for the screenshots Chromium writes (8-bit RGB or
// RGBA, not interlaced): { width, height, data: RGBA Uint8Array }; a
// writer of such images, and the comparisons the browser cases use.

import { crc32, deflateSync, inflateSync } from 'node:zlib';

export function readPng(buf) {
    if (buf.readUInt32BE(0) !== 0x89504e47) throw new Error('not a PNG');
    let pos = 8, width = 0, height = 0, type = 0;
    const idat = [];
    while (pos < buf.length) {
        const len = buf.readUInt32BE(pos), name = buf.toString('latin1', pos + 4, pos + 8);
        const body = buf.subarray(pos + 8, pos + 8 + len);
        if (name === 'IHDR') {
            width = body.readUInt32BE(0);
            height = body.readUInt32BE(4);
            type = body[9];
            if (body[8] !== 8 || (type !== 2 && type !== 6) || body[12] !== 0)
                throw new Error(`unsupported PNG: depth ${body[8]}, colour type ${type}, interlace ${body[12]}`);
        } else if (name === 'IDAT') {
            idat.push(body);
        }
        pos += 12 + len;
    }
    const raw = inflateSync(Buffer.concat(idat));
    const bpp = type === 6 ? 4 : 3, stride = width * bpp;
    const px = new Uint8Array(stride * height);
    for (let y = 0; y < height; y++) {
        const f = raw[y * (stride + 1)], src = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
        const row = px.subarray(y * stride, (y + 1) * stride), up = y ? px.subarray((y - 1) * stride, y * stride) : null;
        for (let x = 0; x < stride; x++) {
            const a = x >= bpp ? row[x - bpp] : 0, b = up ? up[x] : 0, c = up && x >= bpp ? up[x - bpp] : 0;
            let p;
            if (f === 0) p = 0;
            else if (f === 1) p = a;
            else if (f === 2) p = b;
            else if (f === 3) p = (a + b) >> 1;
            else if (f === 4) {
                const pa = Math.abs(b - c), pb = Math.abs(a - c), pc = Math.abs(a + b - 2 * c);
                p = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
            } else throw new Error(`bad PNG filter ${f}`);
            row[x] = (src[x] + p) & 255;
        }
    }
    const data = new Uint8Array(width * height * 4);
    for (let i = 0, j = 0; i < width * height; i++, j += bpp) {
        data[4 * i] = px[j];
        data[4 * i + 1] = px[j + 1];
        data[4 * i + 2] = px[j + 2];
        data[4 * i + 3] = bpp === 4 ? px[j + 3] : 255;
    }
    return { width, height, data };
}

// Compares two images of the same size: the fraction of pixels whose
// summed RGB difference exceeds `threshold`, and the mean absolute
// difference per channel.
export function diffImages(a, b, threshold = 48) {
    if (a.width !== b.width || a.height !== b.height) throw new Error('images differ in size');
    let differing = 0, sum = 0;
    const n = a.width * a.height;
    for (let i = 0; i < n; i++) {
        const d = Math.abs(a.data[4 * i] - b.data[4 * i]) + Math.abs(a.data[4 * i + 1] - b.data[4 * i + 1]) +
                  Math.abs(a.data[4 * i + 2] - b.data[4 * i + 2]);
        sum += d;
        if (d > threshold) differing++;
    }
    return { fraction: differing / n, mean: sum / (3 * n) };
}

// An RGBA image as an 8-bit RGBA PNG.
export function writePng({ width, height, data }) {
    const chunk = (name, body) => {
        const head = Buffer.alloc(8);
        head.writeUInt32BE(body.length, 0);
        head.write(name, 4, 'latin1');
        const crc = Buffer.alloc(4);
        crc.writeUInt32BE(crc32(Buffer.concat([head.subarray(4), body])), 0);
        return Buffer.concat([head, body, crc]);
    };
    const ihdr = Buffer.alloc(13);
    ihdr.writeUInt32BE(width, 0);
    ihdr.writeUInt32BE(height, 4);
    ihdr[8] = 8;  // bit depth
    ihdr[9] = 6;  // RGBA
    const raw = Buffer.alloc((width * 4 + 1) * height);
    for (let y = 0; y < height; y++)
        Buffer.from(data.buffer, data.byteOffset + y * width * 4, width * 4).copy(raw, y * (width * 4 + 1) + 1);
    return Buffer.concat([Buffer.from([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a]), chunk('IHDR', ihdr),
                          chunk('IDAT', deflateSync(raw)), chunk('IEND', Buffer.alloc(0))]);
}

// Composites a pixel's RGB over an opaque background (both images are
// compared as what they show on it).
const over = (d, i, c, bg) => (d[4 * i + c] * d[4 * i + 3] + bg[c] * (255 - d[4 * i + 3])) / 255;

// Compares two images of the same size on RGB after compositing over bg:
// the mean absolute difference per channel (0..255); the fraction of pixels
// whose largest channel difference exceeds `tolerance`; and the worst
// block: the largest mean difference over the block x block squares (laid
// every block / 2 pixels), which a missing or misplaced part shows even
// when it is small in the whole image.  With `sheet`, also returns a
// comparison image: a, b and their difference side by side (the difference
// amplified 4x, red where over the tolerance).
export function compareImages(a, b, tolerance, { sheet = false, bg = [0, 0, 0], block = 16 } = {}) {
    if (a.width !== b.width || a.height !== b.height) throw new Error('images differ in size');
    const { width, height } = a, n = width * height;
    const out = sheet ? new Uint8Array(n * 3 * 4) : null;
    const pixel = new Float64Array(n);  // summed channel difference
    let sum = 0, exceeding = 0;
    for (let i = 0; i < n; i++) {
        let worst = 0;
        const x = i % width, y = (i - x) / width, row = y * width * 3;
        for (let c = 0; c < 3; c++) {
            const pa = over(a.data, i, c, bg), pb = over(b.data, i, c, bg), d = Math.abs(pa - pb);
            pixel[i] += d;
            worst = Math.max(worst, d);
            if (out) {
                out[4 * (row + x) + c] = pa;
                out[4 * (row + width + x) + c] = pb;
                out[4 * (row + 2 * width + x) + c] = Math.min(255, 4 * d);
            }
        }
        sum += pixel[i];
        if (worst > tolerance) {
            exceeding++;
            if (out) out.set([255, 0, 0], 4 * (row + 2 * width + x));
        }
        if (out) for (const k of [0, 1, 2]) out[4 * (row + k * width + x) + 3] = 255;
    }
    let worstBlock = 0;
    const step = Math.max(1, block >> 1);
    for (let by = 0; by + block <= height; by += step)
        for (let bx = 0; bx + block <= width; bx += step) {
            let s = 0;
            for (let y = by; y < by + block; y++)
                for (let x = bx; x < bx + block; x++) s += pixel[y * width + x];
            worstBlock = Math.max(worstBlock, s / (3 * block * block));
        }
    return { mean: sum / (3 * n), fraction: exceeding / n, worstBlock,
             sheet: out && { width: width * 3, height, data: out } };
}
