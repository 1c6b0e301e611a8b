// The C decoders compiled to WebAssembly (decoders/wasm/wasm.h, built by
// make into ../../wasm/), behind the API of the JS decoders:
//
//   const { sc3dmc, anm, bba } = await loadDecoders();
//   sc3dmc.decode(bytes, limits)   as sc3dmc.js decode, decoded by the C
//   sc3dmc.decodeForWebGL(bytes, nbones, nmaterials, limits)
//                                  the mesh laid out for WebGL in C, as
//                                  vbuf.js readMesh reads a W3DV
//   anm.parse(bytes, options)      as anm.js parse, parsed by the C
//   new bba.Decoder(limits)        as bba.js Decoder (push, next, finish,
//                                  header, pending), decoded by the C; and
//                                  close(), which frees its C state now
//                                  (else it goes when the object is GC'd)
//   bba.decodeAll / bba.validate   as bba.js's, through that Decoder
//
// with each codec's strerror, error class and limits (results.js, which the
// JS decoders export too): the JS decoders themselves are not loaded, so a
// cold start fetches and compiles two small modules and the .wasm (their
// metadata and helpers, sc3dmc.layoutFind, anm.bind, bba.eulerToQuat...,
// stay in sc3dmc.js, anm.js, bba.js).  Results are the JS decoders' to the
// bit: the same object shapes, the same typed arrays, the same Sc3dmcError /
// AnmError with the C message and result name as `code`.  The module is
// fetched and compiled once, streaming (instantiateStreaming) in a page or
// Worker, from disk in node; a page whose CSP forbids WebAssembly gets a
// rejected promise.

// Field indices of the records of decoders/wasm/wasm.h (field k = word k).
const M = {
  ncoord: 0, nnormal: 1, ntriangles: 2, nfloat: 3, nint: 4, coords: 5, normals: 6, triangles: 7,
  floats: 8, ints: 9, streamType: 10, streamSize: 11, encodeMode: 12, creaseAngle: 13, flags: 14,
  triangleOrderCoded: 15, coordMin: 16, coordMax: 19, coordQbits: 22, coordPred: 23, normalMin: 24,
  normalMax: 27, normalQbits: 30, normalPred: 31, connectivityBytes: 32, coordBytes: 33, normalBytes: 34,
};
// struct w3dc_vbuf_mesh (decoders/vbuf.h), and its sub-mesh records of 4 words.
const V = { vertexCount: 0, indexCount: 1, positions: 2, normals: 3, texcoords: 4, weights: 5, jointsType: 6,
  joints8: 7, joints16: 8, indexSize: 9, indices16: 10, indices32: 11, submeshCount: 12, submeshes: 13,
  bboxMin: 14, bboxMax: 17 };
const GL_UNSIGNED_BYTE = 0x1401;
const FA = { dim: 0, type: 1, qbits: 2, pred: 3, sectionBytes: 4, data: 5, min: 6, max: 37, words: 68 };
const IA = { dim: 0, type: 1, pred: 2, sectionBytes: 3, data: 4, words: 5 };
const A = { boneCount: 0, skeletonCount: 1, localCoordinates: 2, tolerated: 3, bones: 4 };
const B = { id: 0, parent: 1, skeleton: 2, xform: 3, words: 20 };
// struct w3dc_wasm_bba: its frame record, then its header record.
const BF = { type: 0, skipped: 1, keyFrameIndex: 2, size: 3, numUpdates: 4, updates: 5 };
const BH = { codingMode: 6, flags: 7, fpsNum: 8, fpsDen: 9, numOutputFrames: 10, numBones: 11, size: 12,
  bones: 13, nbits: 14, min: 20, max: 38 };
const UPDATE_BYTES = 136;   // struct w3dc_bba_update, read in place (wasm.h)
const BBA_NEED_MORE = 1;
// The error record: words, then its two strings at byte offsets.
const ERR = { code: 0, offset: 1, item: 2, nameAt: 12, messageAt: 44 };
const U32_MAX = 0xffffffff;

// wasi_snapshot_preview1: the reactor imports stdio's calls, never made
// (the decoders do no I/O); each answers ENOSYS.
const ENOSYS = 52;
const wasiStub = new Proxy({}, { get: () => () => ENOSYS });

async function instantiate() {
  const { wasmFile } = await import('../../wasm/decoders.js');
  const url = new URL(`../../wasm/${wasmFile}`, import.meta.url);
  const imports = { wasi_snapshot_preview1: wasiStub };
  let instance;
  if (url.protocol === 'file:') {
    const { readFile } = await import('node:fs/promises');
    ({ instance } = await WebAssembly.instantiate(await readFile(url), imports));
  } else {
    ({ instance } = await WebAssembly.instantiateStreaming(fetch(url), imports));
  }
  instance.exports._initialize();
  return instance.exports;
}

// Typed views of the module's memory, remade after it grows (growing
// detaches the old buffer).
function memoryViews(memory) {
  let buffer = null, u32, i32, f32, f64, u16, u8;
  return () => {
    if (buffer !== memory.buffer) {
      buffer = memory.buffer;
      u32 = new Uint32Array(buffer);
      i32 = new Int32Array(buffer);
      f32 = new Float32Array(buffer);
      f64 = new Float64Array(buffer);
      u16 = new Uint16Array(buffer);
      u8 = new Uint8Array(buffer);
    }
    return { buffer, u32, i32, f32, f64, u16, u8 };
  };
}

// The decoders of the module's exports x, with the results, errors and
// limits of results.js.
function build(x, { sc3dmc: sc3dmcResults, anm: anmResults, bba: bbaResults }) {
  const views = memoryViews(x.memory);
  const word = (v) => Math.min(Math.max(Math.floor(v), 0), U32_MAX);  // a number as a u32 argument
  const limitsAt = x.w3dc_wasm_alloc(4 * 5);
  const text = new TextDecoder();
  const cString = (u8, at, room) => {
    const end = u8.subarray(at, at + room).indexOf(0);
    return text.decode(u8.subarray(at, end < 0 ? at + room : at + end));
  };

  // Copies bytes into the module, runs call(at, size), frees them.
  function withInput(bytes, call) {
    const at = x.w3dc_wasm_alloc(bytes.length || 1);
    if (!at) return 0;
    views().u8.set(bytes, at);
    try {
      return call(at, bytes.length);
    } finally {
      x.w3dc_wasm_free(at);
    }
  }

  // The error record as the JS module's error: C message and result name.
  function failure(ErrorClass, strerror) {
    const { u8, i32 } = views(), at = x.w3dc_wasm_error();
    const code = cString(u8, at + ERR.nameAt, 32), message = cString(u8, at + ERR.messageAt, 160);
    // SC3DMC's C messages start with the code's message, ANM's do not,
    // BBA's are the code's message alone.
    const prefix = `${strerror(code)}: `;
    const detail = message.startsWith(prefix) ? message.slice(prefix.length) : message === strerror(code) ? undefined : message;
    return new ErrorClass(code, detail, i32[(at >> 2) + ERR.offset], i32[(at >> 2) + ERR.item]);
  }

  // Runs an SC3DMC export, call(at, size, limitsAt), on bytes under limits;
  // returns read(views, its record's word) and releases the kept result.
  function sc3dmcCall(bytes, limits, call, read) {
    if (!(bytes instanceof Uint8Array)) throw new TypeError('sc3dmc: bytes must be a Uint8Array');
    const l = { ...sc3dmcResults.LIMITS_DEFAULT, ...limits };
    const words = [l.maxVertices, l.maxTriangles, l.maxAttributes, l.maxBytes, l.maxValence];
    views().u32.set(words.map(word), limitsAt >> 2);
    const at = withInput(bytes, (p, n) => call(p, n, limitsAt));
    if (!at) throw failure(sc3dmcResults.Sc3dmcError, sc3dmcResults.strerror);
    try {
      return read(views(), at >> 2);
    } finally {
      x.w3dc_wasm_sc3dmc_release();
    }
  }

  const decode = (bytes, limits) => sc3dmcCall(bytes, limits, x.w3dc_wasm_sc3dmc_decode, meshOf);

  // The stream's mesh laid out for WebGL by the server's own C (decoders/
  // vbuf_sc3dmc.c: Table 1, triangles by sub-mesh, the narrowest types),
  // nbones and nmaterials bounding the indices (0: unchecked), as vbuf.js
  // readMesh reads the W3DV of it.  Only here: the JS decoders lay a mesh
  // out with sc3dmc.js vertexLayout.
  const decodeForWebGL = (bytes, nbones = 0, nmaterials = 0, limits) => sc3dmcCall(bytes, limits,
    (p, n, l) => x.w3dc_wasm_sc3dmc_webgl(p, n, l, word(nbones), word(nmaterials)), webglMeshOf);

  function parse(bytes, options = {}) {
    const maxBones = options.maxBones && options.maxBones < anmResults.MAX_BONES ? options.maxBones : 0;
    const at = withInput(bytes, (p, n) => x.w3dc_wasm_anm_parse(p, n, maxBones, options.lenient ? 1 : 0));
    if (!at) throw failure(anmResults.AnmError, anmResults.strerror);
    return anmOf(views(), at >> 2);
  }

  const bbaLimitsAt = x.w3dc_wasm_alloc(4 * 3);
  const bbaFailure = () => failure(bbaResults.BbaError, bbaResults.strerror);
  const closing = new FinalizationRegistry((s) => x.w3dc_wasm_bba_close(s));

  class Decoder {
    constructor(limits = bbaResults.LIMITS_DEFAULT) {
      const l = { ...bbaResults.LIMITS_DEFAULT, ...limits };
      const words = [l.maxBones, l.maxOutputFrames, l.maxFrameBytes];
      views().u32.set(words.map(word), bbaLimitsAt >> 2);
      this.s = x.w3dc_wasm_bba_open(bbaLimitsAt);
      if (!this.s) throw bbaFailure();
      closing.register(this, this.s, this);
      this.limits = limits;
      this.header = null;
      this.frames = 0;
      this.outputFrames = 0;
      this.failed = null;
    }

    push(chunk) {
      if (!(chunk instanceof Uint8Array)) throw new TypeError('bba: chunk must be a Uint8Array');
      if (!this.s) throw this.failed;  // closed
      if (!chunk.length) return;  // (no room asked: NULL would mean no memory)
      const at = x.w3dc_wasm_bba_push(this.s, chunk.length);
      if (!at) throw (this.failed = bbaFailure());
      views().u8.set(chunk, at);
    }

    get pending() {
      return this.s ? x.w3dc_wasm_bba_pending(this.s) : 0;
    }

    next() {
      if (this.failed) throw this.failed;
      const r = x.w3dc_wasm_bba_next(this.s);
      if (r !== 0 && r !== BBA_NEED_MORE) throw (this.failed = bbaFailure());
      const v = views(), w = this.s >> 2;
      if (!this.header && v.u32[w + BH.numBones]) this.header = bbaHeaderOf(v, w);
      if (r === BBA_NEED_MORE) return null;
      const frame = bbaFrameOf(v, w);
      if (!frame.skipped) {
        this.frames++;
        this.outputFrames += frame.keyFrameIndex + 1;
      }
      return frame;
    }

    finish() {
      if (this.failed) throw this.failed;
      if (x.w3dc_wasm_bba_finish(this.s) !== 0) throw (this.failed = bbaFailure());
    }

    close() {
      closing.unregister(this);
      x.w3dc_wasm_bba_close(this.s);
      this.s = 0;
      this.failed ??= new bbaResults.BbaError('BAD_ARGUMENT', 'the decoder is closed');
    }
  }

  function decodeAll(bytes, limits = bbaResults.LIMITS_DEFAULT) {
    if (!(bytes instanceof Uint8Array)) throw new TypeError('bba: bytes must be a Uint8Array');
    const dec = new Decoder(limits);
    try {
      dec.push(bytes);
      const frames = [];
      for (let f; (f = dec.next());) frames.push(f);
      dec.finish();
      return { header: dec.header, frames };
    } finally {
      dec.close();
    }
  }

  return {
    sc3dmc: { ...sc3dmcResults, decode, decodeForWebGL }, anm: { ...anmResults, parse },
    bba: { ...bbaResults, Decoder, decodeAll, validate: (bytes, limits) => decodeAll(bytes, limits).frames.length },
  };
}

// count elements of type T at byte at of the module's memory, in an
// ArrayBuffer of their own (transferable).  ArrayBuffer slice is the fastest
// copy measured: 2.2x TypedArray slice in Chromium, 2.3x in node, for the
// dragon's 10 MB of indices.
const copyOut = (T, buffer, at, count) => new T(buffer.slice(at, at + count * T.BYTES_PER_ELEMENT));

// struct w3dc_vbuf_mesh (decoders/vbuf.h) at word w, its arrays copied out,
// as vbuf.js readMesh returns a W3DV's.
function webglMeshOf({ buffer, u32, f32 }, w) {
  const n = u32[w + V.vertexCount], count = u32[w + V.indexCount], jointsType = u32[w + V.jointsType];
  const array = (T, field, per) => (u32[w + field] ? copyOut(T, buffer, u32[w + field], n * per) : null);
  const submeshes = [];
  for (let k = 0, r = u32[w + V.submeshes] >> 2; k < u32[w + V.submeshCount]; k++, r += 4)
    submeshes.push({ material: u32[r], firstIndex: u32[r + 1], indexCount: u32[r + 2] });
  const wide = u32[w + V.indexSize] === 4;
  return {
    vertexCount: n, indexCount: count, indexSize: u32[w + V.indexSize],
    positions: array(Float32Array, V.positions, 3), normals: array(Float32Array, V.normals, 3),
    texcoords: array(Float32Array, V.texcoords, 2), weights: array(Float32Array, V.weights, 4),
    jointsType, joints: jointsType === GL_UNSIGNED_BYTE ? array(Uint8Array, V.joints8, 4)
      : jointsType ? array(Uint16Array, V.joints16, 4) : null,
    indices: copyOut(wide ? Uint32Array : Uint16Array, buffer, u32[w + (wide ? V.indices32 : V.indices16)], count),
    submeshes, bboxMin: f32.slice(w + V.bboxMin, w + V.bboxMin + 3), bboxMax: f32.slice(w + V.bboxMax, w + V.bboxMax + 3),
  };
}

// The mesh record at word w, copied out of the module's memory.
function meshOf({ buffer, u32, f32 }, w) {
  const n = u32[w + M.ncoord], nnormal = u32[w + M.nnormal], ntri = u32[w + M.ntriangles];
  const floats32 = (at, count) => copyOut(Float32Array, buffer, at, count);
  const minMax = (at, count) => f32.slice(at, at + count);
  const floats = [], ints = [];
  for (let a = 0, r = u32[w + M.floats] >> 2; a < u32[w + M.nfloat]; a++, r += FA.words) {
    const dim = u32[r + FA.dim];
    floats.push({
      dim, type: u32[r + FA.type], qbits: u32[r + FA.qbits], pred: u32[r + FA.pred],
      min: minMax(r + FA.min, dim), max: minMax(r + FA.max, dim), sectionBytes: u32[r + FA.sectionBytes],
      data: floats32(u32[r + FA.data], n * dim),
    });
  }
  for (let a = 0, r = u32[w + M.ints] >> 2; a < u32[w + M.nint]; a++, r += IA.words) {
    const dim = u32[r + IA.dim];
    ints.push({
      dim, type: u32[r + IA.type], pred: u32[r + IA.pred], sectionBytes: u32[r + IA.sectionBytes],
      data: copyOut(Int32Array, buffer, u32[r + IA.data], n * dim),
    });
  }
  return {
    ncoord: n, nnormal, ntriangles: ntri, nfloat: u32[w + M.nfloat], nint: u32[w + M.nint],
    coords: floats32(u32[w + M.coords], 3 * n),
    normals: nnormal ? floats32(u32[w + M.normals], 3 * nnormal) : null,
    triangles: copyOut(Uint32Array, buffer, u32[w + M.triangles], 3 * ntri),
    floats, ints,
    streamType: u32[w + M.streamType], streamSize: u32[w + M.streamSize], encodeMode: u32[w + M.encodeMode],
    creaseAngle: f32[w + M.creaseAngle], flags: u32[w + M.flags], triangleOrderCoded: u32[w + M.triangleOrderCoded] !== 0,
    coordMin: minMax(w + M.coordMin, 3), coordMax: minMax(w + M.coordMax, 3),
    coordQbits: u32[w + M.coordQbits], coordPred: u32[w + M.coordPred],
    normalMin: nnormal ? minMax(w + M.normalMin, 3) : null, normalMax: nnormal ? minMax(w + M.normalMax, 3) : null,
    normalQbits: u32[w + M.normalQbits], normalPred: u32[w + M.normalPred],
    connectivityBytes: u32[w + M.connectivityBytes], coordBytes: u32[w + M.coordBytes], normalBytes: u32[w + M.normalBytes],
  };
}

// The skeleton record at word w, as anm.js parse returns it.
function anmOf({ u32, i32, f32 }, w) {
  const bones = [];
  for (let i = 0, r = u32[w + A.bones] >> 2; i < u32[w + A.boneCount]; i++, r += B.words) {
    const f = (k) => f32[r + B.xform + k];
    bones.push({
      id: i32[r + B.id], parent: i32[r + B.parent], skeleton: u32[r + B.skeleton],
      xform: {
        rotation: [f(0), f(1), f(2), f(3)], scaleOrientation: [f(4), f(5), f(6), f(7)],
        center: [f(8), f(9), f(10)], translation: [f(11), f(12), f(13)], scale: [f(14), f(15), f(16)],
      },
    });
  }
  return { bones, skeletonCount: u32[w + A.skeletonCount], localCoordinates: u32[w + A.localCoordinates], tolerated: u32[w + A.tolerated] };
}

// The header record of the BBA stream at word w, as bba.js probe returns it.
function bbaHeaderOf({ u32, u16, u8, f32 }, w) {
  const h = {
    codingMode: u32[w + BH.codingMode], flags: u32[w + BH.flags], fpsNum: u32[w + BH.fpsNum],
    fpsDen: u32[w + BH.fpsDen], numOutputFrames: u32[w + BH.numOutputFrames], numBones: u32[w + BH.numBones],
    bones: [], quant: null, size: u32[w + BH.size],
  };
  for (let i = 0, at = u32[w + BH.bones]; i < h.numBones; i++, at += 4)
    h.bones.push({ id: u16[at >> 1], rotationOrder: u8[at + 2] });
  if (h.codingMode === 1) {
    // Ranges of the T, S and C classes only; the others read 0 (§5.2).
    const axes = (at, c) => (c === 0 || c === 2 || c === 5 ? Array.from(f32.subarray(w + at + 3 * c, w + at + 3 * c + 3)) : [0, 0, 0]);
    h.quant = { nbits: Uint8Array.from(u32.subarray(w + BH.nbits, w + BH.nbits + 6)), min: [], max: [] };
    for (let c = 0; c < 6; c++) {
      h.quant.min.push(axes(BH.min, c));
      h.quant.max.push(axes(BH.max, c));
    }
  }
  return h;
}

// The frame record of the BBA stream at word w, as bba.js Decoder next
// returns it (values copied out of the decoder's updates).
function bbaFrameOf({ u32, u16, f64 }, w) {
  const frame = { type: u32[w + BF.type], skipped: u32[w + BF.skipped] !== 0, keyFrameIndex: u32[w + BF.keyFrameIndex],
    updates: [], size: u32[w + BF.size] };
  for (let k = 0, at = u32[w + BF.updates]; k < u32[w + BF.numUpdates]; k++, at += UPDATE_BYTES)
    frame.updates.push({ bone: u16[at >> 1], mask: u16[(at >> 1) + 1], value: f64.slice((at + 8) >> 3, (at + 8 >> 3) + 16) });
  return frame;
}

let loading = null;

/** Instantiates the WebAssembly decoders once; resolves to { sc3dmc, anm,
 * bba } (see the top of this file), rejects where WebAssembly is missing,
 * forbidden or the module cannot be fetched. */
export function loadDecoders() {
  // results.js loads while the module compiles.
  loading ??= Promise.all([instantiate(), import('./results.js')]).then(([x, results]) => build(x, results));
  return loading;
}
