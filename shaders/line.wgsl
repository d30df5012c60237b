// Thick anti-aliased lines: each instance is a segment, expanded to a screen-space quad (six
// vertices) with a one-pixel feathered edge. Clipped against the near plane in clip space.
//
// Uses shaders/common.wgsl (prepended). Keep the instance layout in sync with `LineInstance`
// in src/render/scene.rs.
struct LineIn {
    @builtin(vertex_index) vertex: u32,
    @location(0) a: vec3<f32>,
    @location(1) width: f32,
    @location(2) b: vec3<f32>,
    @location(3) flags: u32,
    @location(4) colour: vec4<f32>,
    @location(5) dash: f32,
};

struct LineOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) colour: vec4<f32>,
    @location(1) world: vec3<f32>,
    // The line in framebuffer pixels (y down): a point on it and its unit normal. Flat, so
    // the distance to it is exact in the fragment shader (interpolating a distance instead
    // would be skewed by perspective once an end is clipped at the near plane).
    @location(2) @interpolate(flat) line_point: vec2<f32>,
    @location(7) @interpolate(flat) line_normal: vec2<f32>,
    @location(3) @interpolate(flat) half_width: f32,
    // Distance from `a` along the segment (world units), for dashes.
    @location(4) along: f32,
    @location(5) @interpolate(flat) dash: f32,
    @location(6) @interpolate(flat) flags: u32,
};

@vertex
fn vs_line(v: LineIn) -> LineOut {
    var out: LineOut;
    // Corners of the two triangles: end (0 = a, 1 = b) and side (0 = -1, 1 = +1).
    let corner = v.vertex % 6u;
    let end = (0x16u >> corner) & 1u;
    let side = select(-1.0, 1.0, ((0x34u >> corner) & 1u) == 1u);

    var ca = frame.clip_from_world * vec4<f32>(v.a, 1.0);
    var cb = frame.clip_from_world * vec4<f32>(v.b, 1.0);
    if (ca.z < 0.0 && cb.z < 0.0) {
        // Entirely in front of the near plane: put the vertex outside the clip volume.
        out.clip = vec4<f32>(0.0, 0.0, -1.0, 1.0);
        return out;
    }
    var ta = 0.0;
    var tb = 1.0;
    if (ca.z < 0.0) {
        let s = min(ca.z / (ca.z - cb.z) + 1e-5, 1.0);
        ca = mix(ca, cb, s);
        ta = s;
    } else if (cb.z < 0.0) {
        let s = min(cb.z / (cb.z - ca.z) + 1e-5, 1.0);
        cb = mix(cb, ca, s);
        tb = 1.0 - s;
    }

    let half_vp = 0.5 * frame.viewport.xy;
    let sa = ca.xy / ca.w * half_vp;
    let sb = cb.xy / cb.w * half_vp;
    let d = sb - sa;
    let len = length(d);
    var dir = vec2<f32>(1.0, 0.0);
    if (len > 1e-5) {
        dir = d / len;
    }
    let normal = vec2<f32>(-dir.y, dir.x);
    let hw = 0.5 * v.width + 1.0;
    let at_b = end == 1u;
    let c = select(ca, cb, at_b);
    let e = select(-1.0, 1.0, at_b);
    // Square caps of half the width close the gaps between the segments of a polyline.
    let offset = normal * (side * hw) + dir * (e * 0.5 * v.width);
    out.clip = layered(vec4<f32>(c.xy + offset / half_vp * c.w, c.z, c.w), v.flags);
    let t = select(ta, tb, at_b);
    out.world = mix(v.a, v.b, t);
    out.along = t * distance(v.a, v.b);
    out.line_point = vec2<f32>(sa.x + half_vp.x, half_vp.y - sa.y);
    out.line_normal = vec2<f32>(normal.x, -normal.y);
    out.half_width = 0.5 * v.width;
    out.colour = vec4<f32>(linear_from_srgb(v.colour.rgb), v.colour.a);
    out.dash = v.dash;
    out.flags = v.flags;
    return out;
}

@fragment
fn fs_line(in: LineOut) -> @location(0) vec4<f32> {
    let edge = dot(in.clip.xy - in.line_point, in.line_normal);
    var alpha = in.colour.a * clamp(in.half_width + 0.5 - abs(edge), 0.0, 1.0);
    if ((in.flags & FLAG_GRID_FADE) != 0u) {
        let r = distance(in.world, frame.grid.xyz) / frame.grid.w;
        alpha = alpha * (1.0 - smoothstep(0.4, 1.0, r));
    }
    if (in.dash > 0.0 && fract(in.along / in.dash) > 0.5) {
        discard;
    }
    if (alpha <= 0.002) {
        discard;
    }
    return encode(vec4<f32>(in.colour.rgb, alpha));
}
