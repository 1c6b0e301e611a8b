// A minimal PNG reader for the screenshots Chromium writes (8-bit RGB or
// RGBA, not interlaced): { width, height, data: RGBA Uint8Array }.

import { inflateSync } from 'node:zlib';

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
