// GLSL sources, written once in GLSL ES 1.00 and lifted to ES 3.00 for
// WebGL2 by a small prelude (attribute/varying/texture2D/gl_FragColor), so
// both contexts run the same lighting and skinning code.

export function prelude(isWebGL2, stage, defines) {
    const head = [];
    if (isWebGL2) {
        head.push('#version 300 es', '#define texture2D texture', '#define HAS_DERIVATIVES 1');
        if (stage === 'vertex') head.push('#define attribute in', '#define varying out');
        else head.push('#define varying in', 'out highp vec4 w3dcFragColor;', '#define gl_FragColor w3dcFragColor');
    } else if (stage === 'fragment' && defines.HAS_DERIVATIVES) {
        head.push('#extension GL_OES_standard_derivatives : enable');
    }
    for (const [k, v] of Object.entries(defines)) if (v !== false) head.push(`#define ${k} ${v === true ? 1 : v}`);
    head.push('#ifdef GL_FRAGMENT_PRECISION_HIGH', 'precision highp float;', '#else', 'precision mediump float;', '#endif');
    return head.join('\n') + '\n';
}

// Skinning mirrors skin.js skinPositions exactly: the weighted sum of the
// bone matrices divided by the weight sum (BBA.md §6.5: exporters round),
// and a vertex whose weights sum to zero is left as decoded.
export const modelVertex = `
attribute vec3 aPosition;
attribute vec3 aNormal;
attribute vec2 aUV;
uniform mat4 uModel;
uniform mat4 uViewProj;
uniform mat3 uNormalMatrix;
varying vec3 vWorld;
varying vec3 vNormal;
varying vec2 vUV;
#ifdef SKIN
attribute vec4 aJoints;
attribute vec4 aWeights;
#ifdef PALETTE_TEXTURE
// One bone per row, its four columns in four RGBA32F texels.
uniform sampler2D uPalette;
uniform float uBoneCount;
mat4 bone(float j) {
    float v = (j + 0.5) / uBoneCount;
    return mat4(texture2D(uPalette, vec2(0.125, v)), texture2D(uPalette, vec2(0.375, v)),
                texture2D(uPalette, vec2(0.625, v)), texture2D(uPalette, vec2(0.875, v)));
}
#else
uniform mat4 uBones[PALETTE_UNIFORMS];
mat4 bone(float j) { return uBones[int(min(j, float(PALETTE_UNIFORMS - 1)))]; }
#endif
#endif
void main() {
    vec4 p = vec4(aPosition, 1.0);
    vec4 n = vec4(aNormal, 0.0);
#ifdef SKIN
    float s = aWeights.x + aWeights.y + aWeights.z + aWeights.w;
    if (s > 0.0) {
        mat4 k = (bone(aJoints.x) * aWeights.x + bone(aJoints.y) * aWeights.y
                + bone(aJoints.z) * aWeights.z + bone(aJoints.w) * aWeights.w) * (1.0 / s);
        p = k * p;
        n = k * n;
    }
#endif
    vec4 w = uModel * p;
    vWorld = w.xyz;
    vNormal = uNormalMatrix * n.xyz;
    vUV = aUV;
    gl_Position = uViewProj * w;
}
`;

// VRML97 Material (ISO/IEC 14772-1 §4.14.4, the seed's material model):
// emissive + ambientIntensity·diffuse·ambient light + Σ lights
// (diffuse·N·L + specular·(N·H)^(shininess·128)); an RGB texture replaces
// the diffuse colour; alpha = 1 − transparency (times texture alpha).
// Colours are lit in linear space and shown through a filmic curve and the
// sRGB gamma.  The scene's lights: a key and a fill that follow the camera,
// a sky/ground hemisphere as the ambient light, and a faint rim.
export const modelFragment = `
uniform vec3 uDiffuse;
uniform vec3 uEmissive;
uniform vec3 uSpecular;
uniform float uAmbient;
uniform float uShininess;
uniform float uAlpha;
uniform float uHasTexture;
uniform sampler2D uTexture;
uniform vec3 uEye;
uniform vec3 uKeyDir;
uniform vec3 uFillDir;
varying vec3 vWorld;
varying vec3 vNormal;
varying vec2 vUV;

const vec3 KEY = vec3(1.00, 0.96, 0.90) * 2.4;
const vec3 FILL = vec3(0.55, 0.65, 0.85) * 0.9;
const vec3 SKY = vec3(0.70, 0.78, 0.95) * 1.6;
const vec3 GROUND = vec3(0.30, 0.26, 0.22) * 1.6;

vec3 toLinear(vec3 c) { return pow(c, vec3(2.2)); }
vec3 tonemap(vec3 c) {
    c *= 0.8;
    c = (c * (2.51 * c + 0.03)) / (c * (2.43 * c + 0.59) + 0.14);
    return pow(clamp(c, 0.0, 1.0), vec3(1.0 / 2.2));
}
vec3 light(vec3 n, vec3 v, vec3 l, vec3 color, vec3 diffuse) {
    float nl = max(dot(n, l), 0.0);
    vec3 h = normalize(l + v);
    float spec = nl > 0.0 ? pow(max(dot(n, h), 0.0), max(uShininess * 128.0, 1.0)) : 0.0;
    return color * (diffuse * nl + toLinear(uSpecular) * spec);
}
void main() {
    vec3 n = normalize(vNormal);
    vec3 v = normalize(uEye - vWorld);
    if (dot(n, v) < 0.0) n = -n;  // two-sided: packed meshes do not promise a winding
    vec3 diffuse = toLinear(uDiffuse);
    float alpha = uAlpha;
    if (uHasTexture > 0.5) {
        vec4 t = texture2D(uTexture, vUV);
        diffuse = toLinear(t.rgb);
        alpha *= t.a;
    }
    if (alpha < 0.01) discard;
    vec3 hemi = mix(GROUND, SKY, 0.5 + 0.5 * n.y);
    // A faint rim of sky light separates the silhouette from the backdrop.
    float rim = pow(1.0 - max(dot(n, v), 0.0), 3.0) * 0.35;
    vec3 c = toLinear(uEmissive) + diffuse * hemi * max(uAmbient, 0.05)
           + light(n, v, uKeyDir, KEY, diffuse) + light(n, v, uFillDir, FILL, diffuse)
           + SKY * rim * (0.25 + 0.75 * diffuse);
    gl_FragColor = vec4(tonemap(c), alpha);
}
`;

// A full-screen triangle with a vertical gradient and a soft vignette,
// blended at uFade over the clear colour (renderer.js: the stage fades in).
export const backgroundVertex = `
attribute vec2 aCorner;
varying vec2 vPos;
void main() { vPos = aCorner; gl_Position = vec4(aCorner, 0.9999, 1.0); }
`;
export const backgroundFragment = `
varying vec2 vPos;
uniform float uAspect;
uniform float uFade;
void main() {
    vec3 top = vec3(0.145, 0.170, 0.225);
    vec3 bottom = vec3(0.040, 0.047, 0.066);
    float t = clamp(vPos.y * 0.5 + 0.5, 0.0, 1.0);
    vec3 c = mix(bottom, top, smoothstep(0.0, 1.0, t));
    float r = length(vec2(vPos.x * uAspect, vPos.y + 0.25)) * 0.55;
    c += vec3(0.05, 0.06, 0.08) * (1.0 - smoothstep(0.0, 1.0, r));
    gl_FragColor = vec4(c, uFade);
}
`;

// The ground: a disc under the model with a soft contact shadow and a grid
// that fades with distance (the grid lines need derivatives; without them
// only the shadow is drawn).
export const groundVertex = `
attribute vec2 aCorner;
uniform mat4 uViewProj;
uniform vec3 uCenter;
uniform float uExtent;
varying vec2 vPlane;
void main() {
    vPlane = aCorner * uExtent;
    gl_Position = uViewProj * vec4(uCenter.x + vPlane.x, uCenter.y, uCenter.z + vPlane.y, 1.0);
}
`;
export const groundFragment = `
varying vec2 vPlane;
uniform float uExtent;
uniform vec2 uShadow;  // half sizes of the model's footprint
uniform float uCell;
uniform float uFade;   // the stage's fade-in (renderer.js)
void main() {
    float fade = 1.0 - smoothstep(0.25, 1.0, length(vPlane) / uExtent);
    vec2 q = vPlane / max(uShadow * 1.35, vec2(1e-6));
    float shadow = exp(-2.2 * dot(q, q)) * 0.55;
    float grid = 0.0;
#ifdef HAS_DERIVATIVES
    vec2 g = abs(fract(vPlane / uCell - 0.5) - 0.5) / fwidth(vPlane / uCell);
    grid = (1.0 - clamp(min(g.x, g.y), 0.0, 1.0)) * 0.10;
#endif
    vec3 line = vec3(0.62, 0.70, 0.85);
    float a = max(grid * fade, 0.0);
    // Shadow darkens, grid lines lighten: premultiplied-style mix.
    gl_FragColor = vec4(line * a, clamp(a + shadow * fade, 0.0, 1.0)) * uFade;
}
`;
