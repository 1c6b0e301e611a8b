// A three.js loader of Web3DCoding packages, used as GLTFLoader is:
//
//   import { W3DCLoader } from 'http://HOST:PORT/www/js/three/W3DCLoader.js';
//   const { scene, animations } = await new W3DCLoader().loadAsync('/objects/ID/ID.json');
//
// `three` is a peer: this module imports the bare specifier 'three', which
// the page's import map resolves to the page's own copy of three.js (r170
// is the version the tests hold it to); nothing of three.js is bundled.
//
// The result: scene, a THREE.Group with one Mesh per shape of the package
// (seed §3), a SkinnedMesh with its Skeleton for the animated one, placed by
// the shape's transform; the seed's material model as MeshPhongMaterials;
// animations, one THREE.AnimationClip per BBA stream, for an
// AnimationMixer on scene; package, the parsed package (decoders/package.js).
//
// Decoding goes through a decoder set: an object with decodeShape(job) and
// the contract of ../decode.js's (the viewer's own: SC3DMC, ANM and BBA, or
// the server's W3DV/W3DS/W3DA containers).  The default is the JS decoders
// of ../decode.js; setDecoders(set) swaps in another one, such as a
// WebAssembly-backed set, or a Promise of one.

import {
    AnimationClip, Bone, BufferAttribute, BufferGeometry, Color, Group, Loader, LoaderUtils, Matrix4, Mesh,
    MeshPhongMaterial, Quaternion, QuaternionKeyframeTrack, SRGBColorSpace, Skeleton, SkinnedMesh, TextureLoader,
    Vector3, VectorKeyframeTrack,
} from 'three';
import { parse as parsePackage, resolve } from '../decoders/package.js';

// The representation fetched per decode path: the raw streams as the
// package names them, or the server's decodings of them (docs/HTTP.md,
// "?repr=decoded"; only a w3dc-server serves those).
const FORMATS = {
    client: { mesh: 'sc3dmc', skeleton: 'anm', clip: 'bba', query: '' },
    server: { mesh: 'w3dv', skeleton: 'w3ds', clip: 'w3da', query: '?repr=decoded' },
};

export class W3DCLoader extends Loader {
    constructor(manager) {
        super(manager);
        this.decoders = null;         // null: ../decode.js
        this.decodePath = 'client';
    }

    // set: { decodeShape(job) } as ../decode.js exports it, or a Promise of one.
    setDecoders(set) {
        this.decoders = set;
        return this;
    }

    // 'client': fetch the streams and decode them here (any static host);
    // 'server': fetch the w3dc-server's decoded containers.
    setDecodePath(path) {
        if (!FORMATS[path]) throw new Error(`W3DCLoader: decode path "${path}" is neither "client" nor "server"`);
        this.decodePath = path;
        return this;
    }

    // three.js's Loader contract (loadAsync wraps it): onLoad({ scene,
    // animations, package }); onProgress({ loaded, total }) in files;
    // onError(Error), else the error is logged.
    load(url, onLoad, onProgress, onError) {
        const full = this.manager.resolveURL(this.path + url);
        this.manager.itemStart(full);
        this.#load(full, onProgress).then(onLoad, e => {
            if (onError) onError(e);
            else console.error(e);
            this.manager.itemError(full);
        }).finally(() => this.manager.itemEnd(full));
    }

    async #load(url, onProgress) {
        const text = await (await this.#fetch(url, 'the package')).text();
        return this.parseAsync(text, this.resourcePath || LoaderUtils.extractUrlBase(url), onProgress);
    }

    async #fetch(url, what) {
        let res;
        try {
            res = await fetch(url, { headers: this.requestHeader,
                                     credentials: this.withCredentials ? 'include' : 'same-origin' });
        } catch (e) {
            throw new Error(`W3DCLoader: ${what} (${url}): ${e.message}`);
        }
        if (!res.ok) throw new Error(`W3DCLoader: ${what} (${url}): HTTP ${res.status}`);
        return res;
    }

    // A package's JSON text and the URL its file names are relative to ->
    // { scene, animations, package }.
    async parseAsync(text, base, onProgress = () => {}) {
        const pkg = parsePackage(text);
        const decoders = await (this.decoders || import('../decode.js'));
        const f = FORMATS[this.decodePath];
        // Files to fetch, for onProgress: each named once (shared meshes too).
        const files = new Set(pkg.shapes.flatMap(s => [s.filename, ...(s.animation
            ? [s.animation.anmFilename, ...s.animation.streams.map(st => st.fileName)] : [])])).size;
        let loaded = 0;
        const get = async (name, format, query) => {
            const url = resolve(base, name) + query;
            const buffer = await (await this.#fetch(url, name)).arrayBuffer();
            onProgress({ loaded: ++loaded, total: files });
            return { format, name, buffer, what: name };
        };
        const textures = new Map();
        const scene = new Group();
        scene.name = pkg.name;
        const animations = [];
        // Shapes naming the same stream share one geometry (pack writes
        // one stream for nodes with the same meshes).
        const geometries = new Map();
        for (const s of pkg.shapes) {
            const materials = s.materials.map(m => this.#material(m, base, textures));
            const a = s.animation;
            let obj;
            if (!a && geometries.has(s.filename)) {
                obj = new Mesh(geometries.get(s.filename), materials);
            } else {
                const [mesh, skeleton, ...clips] = await Promise.all([
                    get(s.filename, f.mesh, f.query),
                    a ? get(a.anmFilename, f.skeleton, f.query) : null,
                    ...(a ? a.streams.map(st => get(st.fileName, f.clip, f.query).then(r => ({ ...r, name: st.name }))) : []),
                ]);
                const d = await decoders.decodeShape({ mesh, skeleton, clips, materials: s.materials.length });
                const geometry = geometryOf(d.mesh);
                if (d.skeleton && d.mesh.joints) {
                    obj = skinned(geometry, materials, d.skeleton);
                    for (const c of d.clips) animations.push(clipOf(c, obj.skeleton.bones));
                } else {
                    obj = new Mesh(geometry, materials);
                    geometries.set(s.filename, geometry);
                }
            }
            obj.name = s.filename.replace(/\.[^.]*$/, '');
            new Matrix4().fromArray(s.transform).decompose(obj.position, obj.quaternion, obj.scale);
            scene.add(obj);
        }
        await Promise.all(textures.values());
        return { scene, animations, package: pkg };
    }

    // VRML97 §6.27, as the viewer draws it (www/js/shaders.js): colours are
    // sRGB; an RGB texture replaces the diffuse colour; shininess is the
    // Phong exponent / 128; alpha is 1 - transparency.  three.js has no
    // per-material ambient intensity: it is kept in userData.ambientIntensity.
    #material(m, base, textures) {
        const srgb = c => new Color().setRGB(c[0], c[1], c[2], SRGBColorSpace);
        const mat = new MeshPhongMaterial({
            color: m.texture ? new Color(1, 1, 1) : srgb(m.diffuse), emissive: srgb(m.emissive),
            specular: srgb(m.specular), shininess: 128 * m.shininess,
            opacity: 1 - m.transparency, transparent: m.transparency > 0,
        });
        mat.userData.ambientIntensity = m.ambient;
        if (m.texture) {
            const url = resolve(base, m.texture);
            if (!textures.has(url)) {
                const loader = new TextureLoader(this.manager).setCrossOrigin(this.crossOrigin)
                    .setRequestHeader(this.requestHeader);
                textures.set(url, loader.loadAsync(url).then(t => {
                    t.flipY = false;  // v = 0 is the first image row (pack.h)
                    t.colorSpace = SRGBColorSpace;
                    return t;
                }, () => {
                    throw new Error(`W3DCLoader: the texture ${m.texture} (${url}) did not load`);
                }));
            }
            // A failure rejects the load (parseAsync awaits every texture).
            textures.get(url).then(t => {
                mat.map = t;
                mat.needsUpdate = true;
            }, () => {});
        }
        return mat;
    }
}

// decodeShape's mesh -> BufferGeometry, one group per sub-mesh.
function geometryOf(m) {
    const g = new BufferGeometry();
    g.setAttribute('position', new BufferAttribute(m.positions, 3));
    if (m.normals) g.setAttribute('normal', new BufferAttribute(m.normals, 3));
    if (m.uvs) g.setAttribute('uv', new BufferAttribute(m.uvs, 2));
    if (m.joints) {
        g.setAttribute('skinIndex', new BufferAttribute(m.joints, 4));
        g.setAttribute('skinWeight', new BufferAttribute(m.weights, 4));
    }
    g.setIndex(new BufferAttribute(m.indices, 1));
    for (const s of m.submeshes) g.addGroup(s.first, s.count, s.material);
    if (!m.normals) g.computeVertexNormals();
    return g;
}

// The animated shape: bones in the bind pose (K = G * inverse bind = I,
// BBA.md §6.4) under the mesh, so that the shape's transform applies to
// the skinned vertices as `w3dc pose` applies it.  ANM bones have no names:
// bone b is "bone<b>", the name its tracks address.
function skinned(geometry, materials, s) {
    const mesh = new SkinnedMesh(geometry, materials);
    const bones = [], m = new Matrix4();
    for (let b = 0; b < s.boneCount; b++) {
        const bone = new Bone();
        bone.name = `bone${b}`;
        m.fromArray(s.bindLocal, 16 * b).decompose(bone.position, bone.quaternion, bone.scale);
        bones.push(bone);
    }
    bones.forEach((bone, b) => (s.parents[b] < 0 ? mesh : bones[s.parents[b]]).add(bone));
    const inverses = bones.map((_, b) => new Matrix4().fromArray(s.inverseBind, 16 * b));
    // The vertices are in the mesh's own space: an identity bind matrix.
    mesh.bind(new Skeleton(bones, inverses), new Matrix4());
    // The bounds three.js takes for culling are the bind pose's; a clip may
    // move the mesh out of them.
    mesh.frustumCulled = false;
    return mesh;
}

// A decoded clip (local matrices per output frame and bone) -> position,
// quaternion and scale tracks keyed at every output frame, blended as the
// viewer blends them (BBA.md §5.6: linear, slerp on the shortest arc).
// The clip lasts frameCount frames: the last one holds until the loop
// wraps to frame 0, as in decoders/pose.h.
function clipOf(c, bones) {
    const n = c.frameCount, B = c.boneCount, times = new Float32Array(n);
    for (let j = 0; j < n; j++) times[j] = j * c.fpsDen / c.fpsNum;
    const m = new Matrix4(), p = new Vector3(), q = new Quaternion(), s = new Vector3(), tracks = [];
    for (let b = 0; b < B; b++) {
        const P = new Float32Array(3 * n), Q = new Float32Array(4 * n), S = new Float32Array(3 * n);
        for (let j = 0; j < n; j++) {
            m.fromArray(c.locals, 16 * (j * B + b)).decompose(p, q, s);
            p.toArray(P, 3 * j);
            q.toArray(Q, 4 * j);
            s.toArray(S, 3 * j);
        }
        const name = bones[b].name;
        tracks.push(new VectorKeyframeTrack(`${name}.position`, times, P),
                    new QuaternionKeyframeTrack(`${name}.quaternion`, times, Q),
                    new VectorKeyframeTrack(`${name}.scale`, times, S));
    }
    return new AnimationClip(c.name, n * c.fpsDen / c.fpsNum, tracks);
}
