// Instanced lit solids (bones, joint markers, goal handles) and translucent triangles (limit
// fans and cones).
//
// Uses shaders/common.wgsl (prepended). Keep the instance layout in sync with `MeshInstance`
// in src/render/scene.rs.
struct SolidIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    // Rows of world_from_mesh (3x4).
    @location(2) row0: vec4<f32>,
    @location(3) row1: vec4<f32>,
    @location(4) row2: vec4<f32>,
    @location(5) colour: vec4<f32>,
    @location(6) flags: u32,
};

struct SolidOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) colour: vec3<f32>,
    @location(3) @interpolate(flat) flags: u32,
};

@vertex
fn vs_solid(v: SolidIn) -> SolidOut {
    var out: SolidOut;
    let p = vec4<f32>(v.position, 1.0);
    let world = vec3<f32>(dot(v.row0, p), dot(v.row1, p), dot(v.row2, p));
    let c0 = vec3<f32>(v.row0.x, v.row1.x, v.row2.x);
    let c1 = vec3<f32>(v.row0.y, v.row1.y, v.row2.y);
    let c2 = vec3<f32>(v.row0.z, v.row1.z, v.row2.z);
    out.normal = cofactor_normal(c0, c1, c2, v.normal);
    out.world = world;
    out.clip = layered(frame.clip_from_world * vec4<f32>(world, 1.0), v.flags);
    out.colour = linear_from_srgb(v.colour.rgb);
    out.flags = v.flags;
    return out;
}

@fragment
fn fs_solid(in: SolidOut) -> @location(0) vec4<f32> {
    let base = in.colour;
    if ((in.flags & FLAG_UNLIT) != 0u) {
        return encode(vec4<f32>(base, 1.0));
    }
    let finish = Finish(
        vec3<f32>(0.06, 0.055, 0.05),
        vec3<f32>(0.24, 0.26, 0.30),
        0.85,
        48.0,
        0.30,
        0.18,
    );
    let c = lit(base, normalize(in.normal), in.world, finish);
    return encode(vec4<f32>(c, 1.0));
}

struct TriIn {
    @location(0) position: vec3<f32>,
    @location(1) colour: vec4<f32>,
};

struct TriOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) colour: vec4<f32>,
};

@vertex
fn vs_tri(v: TriIn) -> TriOut {
    var out: TriOut;
    out.clip = layered(frame.clip_from_world * vec4<f32>(v.position, 1.0), 0u);
    out.colour = vec4<f32>(linear_from_srgb(v.colour.rgb), v.colour.a);
    return out;
}

@fragment
fn fs_tri(in: TriOut) -> @location(0) vec4<f32> {
    return encode(in.colour);
}
