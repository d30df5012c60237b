// Background: a vertical gradient over the whole target, drawn first.
//
// Uses shaders/common.wgsl (prepended).
struct Out {
    @builtin(position) clip: vec4<f32>,
};

// One triangle covering the screen: (-1,-1), (3,-1), (-1,3).
@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> Out {
    var out: Out;
    let x = f32((i << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(i & 2u) * 2.0 - 1.0;
    out.clip = vec4<f32>(x, y, 0.5, 1.0);
    return out;
}

@fragment
fn fs_main(in: Out) -> @location(0) vec4<f32> {
    // 0 at the bottom, 1 at the top; eased so the lower half stays dark.
    let t = clamp(1.0 - in.clip.y * frame.viewport.w, 0.0, 1.0);
    let c = mix(frame.background_bottom.rgb, frame.background_top.rgb, t * t * (3.0 - 2.0 * t));
    if (frame.params.x != 0u) {
        // Encode, then dither by ±½ step so the gradient does not band.
        let p = floor(in.clip.xy);
        let noise = fract(52.9829189 * fract(0.06711056 * p.x + 0.00583715 * p.y)) - 0.5;
        return vec4<f32>(srgb_from_linear(c) + vec3<f32>(noise / 255.0), 1.0);
    }
    return vec4<f32>(c, 1.0);
}
