// The three.js page of bench/three/index.html: load, frame, light, play
// the first clip, draw.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { DRACOLoader } from 'three/addons/loaders/DRACOLoader.js';

const hook = window.__three = { ttffMs: null, error: null, frames: 0 };
try {
    const model = new URLSearchParams(location.search).get('model');
    const canvas = document.getElementById('canvas');
    const renderer = new THREE.WebGLRenderer({ canvas, antialias: true });
    renderer.setPixelRatio(Math.min(devicePixelRatio, 2));
    renderer.setSize(innerWidth, innerHeight, false);
    const scene = new THREE.Scene();
    scene.background = new THREE.Color(0x0d1017);
    scene.add(new THREE.HemisphereLight(0xffffff, 0x333333, 2), new THREE.DirectionalLight(0xffffff, 2));
    const draco = new DRACOLoader().setDecoderPath('/three/examples/jsm/libs/draco/');
    const gltf = await new GLTFLoader().setDRACOLoader(draco).loadAsync(`/glb/${model}.glb`);
    scene.add(gltf.scene);
    const box = new THREE.Box3().setFromObject(gltf.scene);
    const size = box.getSize(new THREE.Vector3()).length(), center = box.getCenter(new THREE.Vector3());
    const camera = new THREE.PerspectiveCamera(45, innerWidth / innerHeight, size / 100, size * 10);
    camera.position.copy(center).add(new THREE.Vector3(0.6, 0.3, 1).multiplyScalar(size));
    camera.lookAt(center);
    const mixer = new THREE.AnimationMixer(gltf.scene);
    if (gltf.animations.length) mixer.clipAction(gltf.animations[0]).play();
    renderer.render(scene, camera);
    hook.ttffMs = performance.now();
    const clock = new THREE.Clock();
    renderer.setAnimationLoop(() => {
        mixer.update(clock.getDelta());
        renderer.render(scene, camera);
        hook.frames++;
    });
} catch (e) {
    hook.error = String(e && e.message || e);
}
