// Shared by every shader of the renderer (prepended to each one when it is embedded, see
// src/render/mod.rs): the per-frame uniforms, depth layering, normals, lighting and colour
// encoding.
//
// Keep `Frame` in sync with `FrameUniforms` in src/render/renderer.rs (tests/shader_validation.rs
// checks that the sizes agree).
struct Frame {
    clip_from_world: mat4x4<f32>,
    eye: vec4<f32>,
    light_dir: vec4<f32>,
    up: vec4<f32>,
    viewport: vec4<f32>,
    grid: vec4<f32>,
    background_top: vec4<f32>,
    background_bottom: vec4<f32>,
    params: vec4<u32>,
};

@group(0) @binding(0) var<uniform> frame: Frame;

// Instance flags (FLAG_* in src/render/scene.rs).
const FLAG_OVERLAY: u32 = 1u;
const FLAG_GRID_FADE: u32 = 2u;
const FLAG_UNLIT: u32 = 4u;
// Scene geometry uses depths [SCENE_DEPTH_MIN, 1]; the overlay layer [0, SCENE_DEPTH_MIN], so
// goal handles stay in front of the rig yet depth-test among themselves.
const SCENE_DEPTH_MIN: f32 = 0.05;

fn layered(clip: vec4<f32>, flags: u32) -> vec4<f32> {
    var lo = SCENE_DEPTH_MIN;
    var hi = 1.0;
    if ((flags & FLAG_OVERLAY) != 0u) {
        lo = 0.0;
        hi = SCENE_DEPTH_MIN;
    }
    return vec4<f32>(clip.xy, lo * clip.w + (hi - lo) * clip.z, clip.w);
}

fn linear_from_srgb(c: vec3<f32>) -> vec3<f32> {
    let lo = c / 12.92;
    let hi = pow((c + 0.055) / 1.055, vec3<f32>(2.4));
    return select(hi, lo, c <= vec3<f32>(0.04045));
}

fn srgb_from_linear(c: vec3<f32>) -> vec3<f32> {
    let lo = c * 12.92;
    let hi = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

// A normal through the linear part with columns c0, c1, c2: the inverse transpose is the
// cofactor matrix up to a factor (positive unless the map mirrors), columns c1 x c2, c2 x c0,
// c0 x c1.
fn cofactor_normal(c0: vec3<f32>, c1: vec3<f32>, c2: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    return cross(c1, c2) * n.x + cross(c2, c0) * n.y + cross(c0, c1) * n.z;
}

// How a surface takes the light (the solids and the meshes differ only in these numbers).
struct Finish {
    // Ambient from below (warm bounce) and above (sky).
    ground: vec3<f32>,
    sky: vec3<f32>,
    diffuse: f32,
    shininess: f32,
    specular: f32,
    rim: f32,
};

// Key light, sky/ground ambient, Blinn specular and a cool rim, in linear light. `n` unit,
// facing the viewer side it is lit from; `world` the surface point.
fn lit(base: vec3<f32>, n: vec3<f32>, world: vec3<f32>, f: Finish) -> vec3<f32> {
    let v = normalize(frame.eye.xyz - world);
    let l = frame.light_dir.xyz;
    let diffuse = max(dot(n, l), 0.0);
    let hemi = 0.5 + 0.5 * dot(n, frame.up.xyz);
    let ambient = mix(f.ground, f.sky, hemi);
    let h = normalize(l + v);
    let spec = pow(max(dot(n, h), 0.0), f.shininess) * f.specular * select(0.0, 1.0, diffuse > 0.0);
    let rim = pow(1.0 - max(dot(n, v), 0.0), 3.0) * f.rim;
    return base * (ambient + f.diffuse * diffuse) + vec3<f32>(spec) + rim * vec3<f32>(0.55, 0.62, 0.75);
}

// Straight-alpha linear colour to what the target stores.
fn encode(c: vec4<f32>) -> vec4<f32> {
    if (frame.params.x != 0u) {
        return vec4<f32>(srgb_from_linear(clamp(c.rgb, vec3<f32>(0.0), vec3<f32>(1.0))), c.a);
    }
    return c;
}
