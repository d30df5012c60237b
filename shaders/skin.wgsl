// Skinned (and rigid) meshes of a loaded file: linear blend skinning against a palette of
// matrices in a storage buffer, base colour factor times texture, the same lighting as the
// solids, lit from both sides.
//
// Uses shaders/common.wgsl (prepended). Keep `SkinIn` in sync with `SkinVertex` and the palette
// with `MeshModel::fill_palette` in src/render/model.rs, `Material` with `MaterialUniform` in
// src/render/renderer.rs.
struct SkinIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) slots0: vec4<u32>,
    @location(4) slots1: vec4<u32>,
    @location(5) weights0: vec4<f32>,
    @location(6) weights1: vec4<f32>,
};

struct SkinOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    // Sign of det(world_from_mesh): negative where the transform mirrors (winding flips).
    @location(3) @interpolate(flat) handedness: f32,
};

struct Material {
    base_color: vec4<f32>,
    // x: 1 when double-sided (else back faces are discarded). (Untextured materials sample a
    // white texel.)
    params: vec4<u32>,
};

// world_from_mesh per slot: World(joint) * InverseBind(joint), or a rigid mesh's transform.
@group(1) @binding(0) var<storage, read> palette: array<mat4x4<f32>>;
@group(2) @binding(0) var<uniform> material: Material;
@group(2) @binding(1) var base_texture: texture_2d<f32>;
@group(2) @binding(2) var base_sampler: sampler;

fn slot(i: u32) -> mat4x4<f32> {
    let n = arrayLength(&palette);
    return palette[min(i, n - 1u)];
}

@vertex
fn vs_skin(v: SkinIn) -> SkinOut {
    var m = slot(v.slots0.x) * v.weights0.x;
    if (v.weights0.y != 0.0) { m += slot(v.slots0.y) * v.weights0.y; }
    if (v.weights0.z != 0.0) { m += slot(v.slots0.z) * v.weights0.z; }
    if (v.weights0.w != 0.0) { m += slot(v.slots0.w) * v.weights0.w; }
    if (v.weights1.x != 0.0) { m += slot(v.slots1.x) * v.weights1.x; }
    if (v.weights1.y != 0.0) { m += slot(v.slots1.y) * v.weights1.y; }
    if (v.weights1.z != 0.0) { m += slot(v.slots1.z) * v.weights1.z; }
    if (v.weights1.w != 0.0) { m += slot(v.slots1.w) * v.weights1.w; }
    let world = (m * vec4<f32>(v.position, 1.0)).xyz;
    // (the normal's sign does not matter: the fragment shader lights both sides)
    let c0 = m[0].xyz;
    let c1 = m[1].xyz;
    let c2 = m[2].xyz;
    var out: SkinOut;
    out.normal = cofactor_normal(c0, c1, c2, v.normal);
    out.world = world;
    out.clip = layered(frame.clip_from_world * vec4<f32>(world, 1.0), 0u);
    out.uv = v.uv;
    out.handedness = select(-1.0, 1.0, dot(c0, cross(c1, c2)) >= 0.0);
    return out;
}

// Vertices skinned on the CPU (devices without storage buffers in the vertex stage): already in
// the world. Keep in sync with `PreskinnedVertex` in src/render/model.rs.
struct PreskinnedIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) handedness: f32,
};

@vertex
fn vs_preskinned(v: PreskinnedIn) -> SkinOut {
    var out: SkinOut;
    out.normal = v.normal;
    out.world = v.position;
    out.clip = layered(frame.clip_from_world * vec4<f32>(v.position, 1.0), 0u);
    out.uv = v.uv;
    out.handedness = v.handedness;
    return out;
}

@fragment
fn fs_skin(in: SkinOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    // Culling by hand: a front face under a mirroring transform rasterises clockwise.
    if (material.params.x == 0u && front != (in.handedness > 0.0)) {
        discard;
    }
    let texel = textureSample(base_texture, base_sampler, in.uv);
    return encode(vec4<f32>(lit_skin(material.base_color.rgb * texel.rgb, in), 1.0));
}

/// A skinned surface of colour `base` lit as the model is, from the side facing the eye.
fn lit_skin(base: vec3<f32>, in: SkinOut) -> vec3<f32> {
    var n = normalize(in.normal);
    if (dot(n, frame.eye.xyz - in.world) < 0.0) {
        n = -n;
    }
    let finish = Finish(
        vec3<f32>(0.10, 0.095, 0.09),
        vec3<f32>(0.30, 0.32, 0.36),
        0.8,
        32.0,
        0.12,
        0.12,
    );
    return lit(base, n, in.world, finish);
}

/// Collision geometry: lit as `fs_skin`, tinted and translucent, both sides shown.
@fragment
fn fs_skin_translucent(in: SkinOut) -> @location(0) vec4<f32> {
    let base = mix(material.base_color.rgb, vec3<f32>(0.95, 0.55, 0.15), 0.6);
    let c = encode(vec4<f32>(lit_skin(base, in), 1.0));
    return vec4<f32>(c.rgb, 0.35);
}
