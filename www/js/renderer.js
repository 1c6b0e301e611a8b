// WebGL2 (WebGL1 fallback) renderer of a prepared scene (scene.js): the
// stage (a gradient backdrop, a ground with a contact shadow), then one
// draw per sub-mesh, opaque first and transparent after, GPU-skinned with a
// bone palette in uniforms or, past what uniforms safely hold, in a float
// texture.

import * as S from './shaders.js';
import { multiply, normalMatrix } from './mat4.js';

// Vertex uniform vectors the model shader needs besides the palette
// (matrices and a few scalars), with a margin for driver overhead.
const RESERVED_UNIFORM_VECTORS = 24;
const MAX_PALETTE_UNIFORMS = 64;

// The stage comes just after the model: the first frame has the model on
// the clear colour, the colour the element showed until then (options.clear:
// its --stage, #171b25 unless the page sets another), and the backdrop and
// ground fade in over STAGE_FADE_MS from the third frame (their programs are
// compiled at the second).  A software GPU makes a program's pipeline at its
// first draw, in the GPU process that the page's first frame waits for
// (docs/HTTP.md: 2 to 106 ms sooner).
const STAGE_CLEAR = [23 / 255, 27 / 255, 37 / 255];
const STAGE_FADE_MS = 300;

// Gives the canvas the pixel size it is shown at (the device pixels, at
// most 2 per CSS pixel); true when that changed it.
function fitCanvas(canvas) {
    const dpr = Math.min(window.devicePixelRatio || 1, 2);
    const w = Math.max(1, Math.round(canvas.clientWidth * dpr));
    const h = Math.max(1, Math.round(canvas.clientHeight * dpr));
    if (canvas.width === w && canvas.height === h) return false;
    canvas.width = w;
    canvas.height = h;
    return true;
}

// The WebGL this browser offers (2, 1 or 0), at most `want`, before any
// context exists: the manifest is asked for with it.  A context may still
// fail (a GPU on a blocklist); createContext says so.
export function webglOffered(want = 2) {
    if (want >= 2 && typeof WebGL2RenderingContext === 'function') return 2;
    if (want >= 1 && typeof WebGLRenderingContext === 'function') return 1;
    return 0;
}

// Creates a context on canvas: WebGL2 unless webgl=1 is asked, then WebGL1.
// Returns null when neither exists (the caller shows the poster).  The
// canvas gets its size first: a context's drawing buffer made at the
// 300x150 default and resized at the first frame waits there for the GPU
// process to finish all the work queued so far (measured 0.1-0.7 s of a
// first frame with SwiftShader), while one made at the right size costs
// nothing more.  The drawing buffer is not preserved, so the compositor may
// take it each frame instead of copying it (a reader of the pixels draws
// and reads in one task: viewer.js state.snapshot).
export function createContext(canvas, want = 2) {
    fitCanvas(canvas);
    const attrs = { antialias: true, alpha: false, depth: true, premultipliedAlpha: false,
                    preserveDrawingBuffer: false, powerPreference: 'high-performance' };
    if (want >= 2) {
        const gl = canvas.getContext('webgl2', attrs);
        if (gl) return { gl, version: 2 };
    }
    if (want >= 1) {
        const gl = canvas.getContext('webgl', attrs) || canvas.getContext('experimental-webgl', attrs);
        if (gl) return { gl, version: 1 };
    }
    return null;
}

// Compiles and links without waiting for the result: the GPU process works
// on it while the page goes on (downloads, decoding), since only a status
// query blocks.  The first use (program.u) checks it and reads the uniforms.
function program(gl, vs, fs, attribs) {
    const p = gl.createProgram();
    const shaders = [[gl.VERTEX_SHADER, vs], [gl.FRAGMENT_SHADER, fs]].map(([type, source]) => {
        const sh = gl.createShader(type);
        gl.shaderSource(sh, source);
        gl.compileShader(sh);
        gl.attachShader(p, sh);
        return sh;
    });
    attribs.forEach((name, i) => gl.bindAttribLocation(p, i, name));
    gl.linkProgram(p);
    let uniforms = null;
    return {
        p,
        get u() {
            return uniforms ||= linked(gl, p, shaders);
        },
    };
}

// The uniforms of a linked program; throws with the compiler's log.
function linked(gl, p, shaders) {
    if (!gl.getProgramParameter(p, gl.LINK_STATUS) && !gl.isContextLost()) {
        const logs = shaders.filter(sh => !gl.getShaderParameter(sh, gl.COMPILE_STATUS)).map(sh => gl.getShaderInfoLog(sh));
        throw new Error(logs.length ? 'shader compile failed: ' + logs.join(' ') : 'shader link failed: ' + gl.getProgramInfoLog(p));
    }
    const uniforms = {};
    const n = gl.getProgramParameter(p, gl.ACTIVE_UNIFORMS);
    for (let i = 0; i < n; i++) {
        const info = gl.getActiveUniform(p, i);
        uniforms[info.name.replace(/\[0\]$/, '')] = gl.getUniformLocation(p, info.name);
    }
    return uniforms;
}

// Makes prog current; returns its uniforms.
function use(gl, prog) {
    const u = prog.u;
    gl.useProgram(prog.p);
    return u;
}

const MODEL_ATTRIBS = ['aPosition', 'aNormal', 'aUV', 'aJoints', 'aWeights'];

export class Renderer {
    constructor(gl, version, options = {}) {
        this.gl = gl;
        this.version = version;
        const ext = name => gl.getExtension(name);
        this.uint32 = version === 2 || !!ext('OES_element_index_uint');
        this.derivatives = version === 2 || !!ext('OES_standard_derivatives');
        const floatTex = version === 2 || !!ext('OES_texture_float');
        this.aniso = ext('EXT_texture_filter_anisotropic');
        this.vertexTextures = gl.getParameter(gl.MAX_VERTEX_TEXTURE_IMAGE_UNITS) > 0;
        this.canPaletteTexture = floatTex && this.vertexTextures;
        const vectors = gl.getParameter(gl.MAX_VERTEX_UNIFORM_VECTORS);
        this.paletteUniforms = Math.max(0, Math.min(MAX_PALETTE_UNIFORMS,
            Math.floor((vectors - RESERVED_UNIFORM_VECTORS) / 4)));
        this.forcePalette = options.palette || 'auto';  // 'auto' (uniforms when they fit) | 'texture' | 'cpu'
        this.programs = new Map();
        this.meshes = new Map();    // decoded mesh -> its GPU buffers
        this.textures = new Map();  // image -> texture
        this.unmipped = [];         // textures without their mipmaps yet
        this.frames = 0;
        this.stage = null;       // its programs, from the second frame
        this.stageFrom = null;   // performance.now() of its first frame
        this.stageFadeMs = options.reducedMotion ? 0 : STAGE_FADE_MS;
        this.clear = options.clear || STAGE_CLEAR;  // [r, g, b], 0 to 1
        this.fade = 0;           // of the last frame drawn
        this.triangle = this.buffer(gl.ARRAY_BUFFER, new Float32Array([-1, -1, 3, -1, -1, 3]));
        this.quad = this.buffer(gl.ARRAY_BUFFER, new Float32Array([-1, -1, 1, -1, -1, 1, 1, 1]));
        this.white = this.texture1x1([255, 255, 255, 255]);
        this.viewProj = new Float32Array(16);
        this.normal3 = new Float32Array(9);
    }

    buffer(target, data) {
        const gl = this.gl;
        const b = gl.createBuffer();
        gl.bindBuffer(target, b);
        gl.bufferData(target, data, gl.STATIC_DRAW);
        return b;
    }

    // The stage's programs (see STAGE_FADE_MS).
    makeStage() {
        const gl = this.gl, two = this.version === 2;
        const d = this.derivatives && !two ? { HAS_DERIVATIVES: true } : {};
        this.stage = {
            background: program(gl, S.prelude(two, 'vertex', {}) + S.backgroundVertex,
                                S.prelude(two, 'fragment', {}) + S.backgroundFragment, ['aCorner']),
            ground: program(gl, S.prelude(two, 'vertex', {}) + S.groundVertex,
                            S.prelude(two, 'fragment', d) + S.groundFragment, ['aCorner']),
        };
    }

    // How much of the stage this frame draws, 0 to 1.
    stageFade() {
        if (!this.stage) {
            if (this.frames > 1) this.makeStage();
            return 0;
        }
        this.stageFrom ??= performance.now();
        return this.stageFadeMs ? Math.min(1, (performance.now() - this.stageFrom) / this.stageFadeMs) : 1;
    }

    // The stage whole from the next frame on (a test hook's frame, which
    // must show the finished view).
    completeStage() {
        if (!this.stage) this.makeStage();
        this.stageFrom = -Infinity;
    }

    texture1x1(rgba) {
        const gl = this.gl;
        const t = gl.createTexture();
        gl.bindTexture(gl.TEXTURE_2D, t);
        gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA, 1, 1, 0, gl.RGBA, gl.UNSIGNED_BYTE, new Uint8Array(rgba));
        return t;
    }

    // How a skin of boneCount bones is drawn: 'uniform', 'texture', or
    // 'cpu' (no vertex texture fetch and too many bones for uniforms).
    paletteMode(boneCount) {
        if (this.forcePalette === 'cpu') return 'cpu';
        if (this.forcePalette === 'texture' && this.canPaletteTexture) return 'texture';
        if (boneCount <= this.paletteUniforms) return 'uniform';
        return this.canPaletteTexture ? 'texture' : 'cpu';
    }

    // Starts compiling the programs a scene will likely need before it is
    // decoded: the static one for static shapes, the palette one of a
    // skeleton that fits uniforms for skinned ones (each compile is tens of
    // milliseconds of a software GPU before the first frame).  Nothing
    // here waits for the GPU process: a wait before the first draw
    // (a resize, a link status) blocks the page while the files arrive,
    // which measured slower than waiting at the first draw.
    warm({ still, skinned }) {
        if (still) this.modelProgram('static');
        if (skinned) this.modelProgram(this.paletteMode(1));
    }

    // The model program for a skinning mode ('cpu' draws with the static
    // one: the buffers already hold skinned vertices).
    modelProgram(mode) {
        if (mode === 'cpu') mode = 'static';
        let p = this.programs.get(mode);
        if (p) return p;
        const defs = {};
        if (mode === 'uniform') Object.assign(defs, { SKIN: true, PALETTE_UNIFORMS: this.paletteUniforms });
        if (mode === 'texture') Object.assign(defs, { SKIN: true, PALETTE_TEXTURE: true });
        const two = this.version === 2;
        p = program(this.gl, S.prelude(two, 'vertex', defs) + S.modelVertex,
                    S.prelude(two, 'fragment', {}) + S.modelFragment, MODEL_ATTRIBS);
        this.programs.set(mode, p);
        return p;
    }

    texture(image) {
        if (!this.textures.has(image)) this.textures.set(image, this.uploadTexture(image));
        return this.textures.get(image);
    }

    // Uploads an image (ImageBitmap or canvas) with mipmaps.  WebGL1 cannot
    // mipmap or repeat a non-power-of-two texture: resample it first.
    uploadTexture(image) {
        const gl = this.gl;
        let src = image;
        const pot = n => (n & (n - 1)) === 0;
        if (this.version === 1 && !(pot(image.width) && pot(image.height))) {
            const up = n => Math.min(2048, 2 ** Math.round(Math.log2(n)));
            const c = document.createElement('canvas');
            c.width = up(image.width);
            c.height = up(image.height);
            c.getContext('2d').drawImage(image, 0, 0, c.width, c.height);
            src = c;
        }
        const t = gl.createTexture();
        gl.bindTexture(gl.TEXTURE_2D, t);
        gl.pixelStorei(gl.UNPACK_FLIP_Y_WEBGL, false);
        gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA, gl.RGBA, gl.UNSIGNED_BYTE, src);
        gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
        gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
        this.unmipped.push(t);
        gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.REPEAT);
        gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.REPEAT);
        if (this.aniso) gl.texParameterf(gl.TEXTURE_2D, this.aniso.TEXTURE_MAX_ANISOTROPY_EXT, 4);
        return t;
    }

    // The mipmaps of the textures uploaded since the last frame.  The
    // first frame is drawn without them (a software GPU spends tens of
    // milliseconds on a 2048² chain); every later frame has them.
    completeMipmaps() {
        const gl = this.gl;
        for (const t of this.unmipped) {
            gl.bindTexture(gl.TEXTURE_2D, t);
            gl.generateMipmap(gl.TEXTURE_2D);
            gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR_MIPMAP_LINEAR);
        }
        this.unmipped = [];
    }

    // GPU resources of one shape: vertex buffers, index buffer, textures,
    // and the palette texture when the skin needs one.
    addShape(shape) {
        const gl = this.gl, m = shape.mesh;
        if (m.indices instanceof Uint32Array && !this.uint32)
            throw new Error('this WebGL has no 32-bit indices (OES_element_index_uint) for a mesh of ' +
                            m.vertexCount + ' vertices');
        const mode = shape.skin ? this.paletteMode(shape.skin.boneCount) : 'static';
        // Instances share their mesh's buffers (unless skinned on the CPU,
        // which rewrites them) and materials share their images' textures.
        const shared = mode !== 'cpu' && this.meshes.get(m);
        const g = {
            position: shared ? shared.position : this.buffer(gl.ARRAY_BUFFER, m.positions),
            normal: shared ? shared.normal : this.buffer(gl.ARRAY_BUFFER, m.normals),
            uv: shared ? shared.uv : m.uvs ? this.buffer(gl.ARRAY_BUFFER, m.uvs) : null,
            joints: null, weights: null, palette: null,
            index: shared ? shared.index : this.buffer(gl.ELEMENT_ARRAY_BUFFER, m.indices),
            indexType: m.indices instanceof Uint32Array ? gl.UNSIGNED_INT : gl.UNSIGNED_SHORT,
            indexSize: m.indices.BYTES_PER_ELEMENT,
            textures: shape.materials.map(mat => mat.image ? this.texture(mat.image) : null),
            mode,
            dynamic: null,
        };
        if (mode !== 'cpu' && !shared) this.meshes.set(m, g);
        if (g.mode === 'uniform' || g.mode === 'texture') {
            g.joints = this.buffer(gl.ARRAY_BUFFER, m.joints);
            g.jointsType = m.joints instanceof Uint8Array ? gl.UNSIGNED_BYTE : gl.UNSIGNED_SHORT;
            g.weights = this.buffer(gl.ARRAY_BUFFER, m.weights);
        }
        if (g.mode === 'texture') {
            g.palette = gl.createTexture();
            gl.bindTexture(gl.TEXTURE_2D, g.palette);
            for (const [k, v] of [[gl.TEXTURE_MIN_FILTER, gl.NEAREST], [gl.TEXTURE_MAG_FILTER, gl.NEAREST],
                                  [gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE], [gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE]])
                gl.texParameteri(gl.TEXTURE_2D, k, v);
            const n = shape.skin.boneCount;
            gl.texImage2D(gl.TEXTURE_2D, 0, this.version === 2 ? gl.RGBA32F : gl.RGBA, 4, n, 0,
                          gl.RGBA, gl.FLOAT, null);
        }
        if (g.mode === 'cpu') {
            // Skinned on the CPU each frame (skin.js) into these buffers.
            g.dynamic = { positions: new Float32Array(m.positions.length), normals: new Float32Array(m.normals.length) };
            gl.bindBuffer(gl.ARRAY_BUFFER, g.position);
            gl.bufferData(gl.ARRAY_BUFFER, m.positions, gl.DYNAMIC_DRAW);
            gl.bindBuffer(gl.ARRAY_BUFFER, g.normal);
            gl.bufferData(gl.ARRAY_BUFFER, m.normals, gl.DYNAMIC_DRAW);
        }
        shape.gpu = g;
        return g;
    }

    resize(canvas) {
        fitCanvas(canvas);
        this.gl.viewport(0, 0, canvas.width, canvas.height);
        return canvas.width / canvas.height;
    }

    drawBackground(aspect, fade) {
        const gl = this.gl;
        gl.disable(gl.DEPTH_TEST);
        gl.enable(gl.BLEND);
        gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
        const u = use(gl, this.stage.background);
        gl.uniform1f(u.uAspect, aspect);
        gl.uniform1f(u.uFade, fade);
        this.bindAttrib(0, this.triangle, 2, gl.FLOAT);
        this.disableAttribs(1);
        gl.drawArrays(gl.TRIANGLES, 0, 3);
    }

    drawGround(scene, fade) {
        const gl = this.gl, b = scene.bounds;
        gl.enable(gl.BLEND);
        gl.blendFunc(gl.ONE, gl.ONE_MINUS_SRC_ALPHA);
        const u = use(gl, this.stage.ground);
        gl.uniform1f(u.uFade, fade);
        const size = [b.max[0] - b.min[0], b.max[2] - b.min[2]];
        const extent = Math.max(size[0], size[1], b.max[1] - b.min[1]) * 2.5;
        gl.uniformMatrix4fv(u.uViewProj, false, this.viewProj);
        gl.uniform3f(u.uCenter, (b.min[0] + b.max[0]) / 2, b.min[1], (b.min[2] + b.max[2]) / 2);
        gl.uniform1f(u.uExtent, extent);
        gl.uniform2f(u.uShadow, size[0] / 2, size[1] / 2);
        gl.uniform1f(u.uCell, 10 ** Math.round(Math.log10(extent / 8)));
        this.bindAttrib(0, this.quad, 2, gl.FLOAT);
        this.disableAttribs(1);
        gl.drawArrays(gl.TRIANGLE_STRIP, 0, 4);
    }

    bindAttrib(index, buffer, size, type) {
        const gl = this.gl;
        gl.bindBuffer(gl.ARRAY_BUFFER, buffer);
        gl.enableVertexAttribArray(index);
        gl.vertexAttribPointer(index, size, type, false, 0, 0);
    }

    disableAttribs(from) {
        for (let i = from; i < MODEL_ATTRIBS.length; i++) this.gl.disableVertexAttribArray(i);
    }

    // Draws one frame.  palettes: per shape, the bone matrices K (skin.js)
    // or null for a static shape; cpuSkin(shape, positions, normals) fills
    // the buffers of a shape skinned on the CPU.  Returns true when the
    // next frame will differ without anything else changing: mipmaps this
    // one lacked, the stage still fading in (draw again).
    draw(canvas, camera, scene, palettes, cpuSkin) {
        const gl = this.gl;
        if (this.frames++) this.completeMipmaps();
        const aspect = this.resize(canvas);
        camera.update(aspect);
        multiply(this.viewProj, camera.proj, camera.view);
        gl.clearColor(...this.clear, 1);
        gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
        const fade = this.fade = this.stageFade();
        if (fade > 0) {
            this.drawBackground(aspect, fade);
            this.drawGround(scene, fade);
        }
        const again = this.unmipped.length > 0 || fade < 1;
        if (scene.hidden) return again;  // the test hook's background-only frame

        // Key and fill lights follow the camera: from its upper right and
        // its left, expressed in world space from the view matrix's rows.
        const v = camera.view;
        const toWorld = (x, y, z) => {
            const w = [v[0] * x + v[1] * y + v[2] * z, v[4] * x + v[5] * y + v[6] * z, v[8] * x + v[9] * y + v[10] * z];
            const l = Math.hypot(...w);
            return w.map(c => c / l);
        };
        const key = toWorld(0.55, 0.75, 0.45), fill = toWorld(-0.7, 0.1, 0.5);

        gl.enable(gl.DEPTH_TEST);
        gl.depthFunc(gl.LEQUAL);
        if (!scene.draws) {
            // One draw per sub-mesh, the transparent ones last.
            scene.draws = scene.shapes.flatMap((shape, si) => shape.mesh.submeshes.map(sub => {
                const k = sub.material < shape.materials.length ? sub.material : 0;
                const mat = shape.materials[k];
                return { shape, si, sub, mat, k, transparent: mat.transparency > 0 };
            })).sort((a, b) => a.transparent - b.transparent);
        }
        let bound = null;
        for (const d of scene.draws) {
            if (bound !== d.shape) {
                this.bindShape(d.shape, palettes[d.si], cpuSkin, camera, key, fill);
                bound = d.shape;
            }
            this.drawSubmesh(d);
        }
        gl.depthMask(true);
        gl.disable(gl.BLEND);
        return again;
    }

    bindShape(shape, palette, cpuSkin, camera, key, fill) {
        const gl = this.gl, g = shape.gpu;
        const u = use(gl, this.modelProgram(g.mode));
        gl.uniformMatrix4fv(u.uModel, false, shape.transform);
        gl.uniformMatrix4fv(u.uViewProj, false, this.viewProj);
        gl.uniformMatrix3fv(u.uNormalMatrix, false, normalMatrix(this.normal3, shape.transform));
        gl.uniform3fv(u.uEye, camera.eye);
        gl.uniform3fv(u.uKeyDir, key);
        gl.uniform3fv(u.uFillDir, fill);
        gl.uniform1i(u.uTexture, 0);
        if (g.mode === 'cpu' && palette) {
            cpuSkin(shape, g.dynamic.positions, g.dynamic.normals);
            gl.bindBuffer(gl.ARRAY_BUFFER, g.position);
            gl.bufferSubData(gl.ARRAY_BUFFER, 0, g.dynamic.positions);
            gl.bindBuffer(gl.ARRAY_BUFFER, g.normal);
            gl.bufferSubData(gl.ARRAY_BUFFER, 0, g.dynamic.normals);
        }
        this.bindAttrib(0, g.position, 3, gl.FLOAT);
        this.bindAttrib(1, g.normal, 3, gl.FLOAT);
        if (g.uv) {
            this.bindAttrib(2, g.uv, 2, gl.FLOAT);
        } else {
            gl.disableVertexAttribArray(2);
            gl.vertexAttrib2f(2, 0, 0);
        }
        if (g.mode === 'uniform' || g.mode === 'texture') {
            this.bindAttrib(3, g.joints, 4, g.jointsType);
            this.bindAttrib(4, g.weights, 4, gl.FLOAT);
            if (g.mode === 'uniform') {
                gl.uniformMatrix4fv(u.uBones, false, palette);
            } else {
                gl.activeTexture(gl.TEXTURE1);
                gl.bindTexture(gl.TEXTURE_2D, g.palette);
                gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, 4, shape.skin.boneCount, gl.RGBA, gl.FLOAT, palette);
                gl.uniform1i(u.uPalette, 1);
                gl.uniform1f(u.uBoneCount, shape.skin.boneCount);
                gl.activeTexture(gl.TEXTURE0);
            }
        } else {
            this.disableAttribs(3);
        }
        gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, g.index);
    }

    drawSubmesh({ shape, sub, mat, k }) {
        const gl = this.gl, g = shape.gpu;
        const prog = this.modelProgram(g.mode), u = prog.u;
        gl.uniform3fv(u.uDiffuse, mat.diffuse);
        gl.uniform3fv(u.uEmissive, mat.emissive);
        gl.uniform3fv(u.uSpecular, mat.specular);
        gl.uniform1f(u.uAmbient, mat.ambient);
        gl.uniform1f(u.uShininess, mat.shininess);
        gl.uniform1f(u.uAlpha, 1 - mat.transparency);
        // A texture needs coordinates; without them the diffuse colour shows.
        const tex = g.uv ? g.textures[k] : null;
        gl.uniform1f(u.uHasTexture, tex ? 1 : 0);
        gl.bindTexture(gl.TEXTURE_2D, tex || this.white);
        if (mat.transparency > 0) {
            gl.enable(gl.BLEND);
            gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
            gl.depthMask(false);
        } else {
            gl.disable(gl.BLEND);
            gl.depthMask(true);
        }
        gl.drawElements(gl.TRIANGLES, sub.count, g.indexType, sub.first * g.indexSize);
    }
}
