//! A file's animations as starting poses: sample a clip at a time (glTF's STEP, LINEAR — slerp
//! for rotations — and CUBICSPLINE interpolation), take the sampled local transforms of the
//! rig's joints, and read the joint values back from them (see
//! [`super::skeleton::pose_from_trs`]). Translation and scale channels only count where the
//! joint can express them (a prism's travel, a free joint's translation); morph weights are
//! not part of a pose.

use glam::{DQuat, DVec3};
use gltf::animation::{Interpolation, Property};

use super::guard::{contain, Panicked};
use super::skeleton::pose_from_trs;
use super::GltfAsset;
use crate::kinematics::Trs;

/// One animation of a file.
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    /// The animation's name, or `animation<index>`.
    pub name: String,
    /// Index in the file's `animations`.
    pub index: usize,
    /// Last keyframe time (s).
    pub duration: f64,
    /// Channels that move a joint of the rig.
    pub channels: usize,
}

/// Whether channel `ch` of animation `anim` names a node, sampler and accessors that exist and a
/// known path and interpolation (the `gltf` crate's accessors unwrap them; its validation lets
/// some of them through).
fn channel_resolves(asset: &GltfAsset, anim: usize, ch: usize) -> bool {
    let root = asset.document.as_json();
    let Some(a) = root.animations.get(anim) else {
        return false;
    };
    let Some(c) = a.channels.get(ch) else {
        return false;
    };
    use gltf::json::validation::Checked;
    let node_ok = c.target.node.value() < root.nodes.len();
    // (the crate's validation lets an unknown `path` or `interpolation` through, and its
    // accessors unwrap them)
    let path_ok = matches!(c.target.path, Checked::Valid(_));
    let sampler_ok = a.samplers.get(c.sampler.value()).is_some_and(|s| {
        s.input.value() < root.accessors.len()
            && s.output.value() < root.accessors.len()
            && matches!(s.interpolation, Checked::Valid(_))
    });
    if !(node_ok && path_ok && sampler_ok) {
        return false;
    }
    // the accessors have the types the readers assume (times: float scalars; values by path)
    use gltf::accessor::{DataType as T, Dimensions as D};
    let Some(s) = a.samplers.get(c.sampler.value()) else {
        return false;
    };
    let acc = |i: usize| asset.document.accessors().nth(i);
    let (Some(input), Some(output)) = (acc(s.input.value()), acc(s.output.value())) else {
        return false;
    };
    let times_ok = input.dimensions() == D::Scalar && input.data_type() == T::F32;
    let values_ok = match c.target.path {
        Checked::Valid(gltf::json::animation::Property::Translation)
        | Checked::Valid(gltf::json::animation::Property::Scale) => {
            output.dimensions() == D::Vec3 && output.data_type() == T::F32
        }
        Checked::Valid(gltf::json::animation::Property::Rotation) => {
            output.dimensions() == D::Vec4
                && matches!(output.data_type(), T::F32 | T::I8 | T::U8 | T::I16 | T::U16)
        }
        Checked::Valid(gltf::json::animation::Property::MorphTargetWeights) => {
            output.dimensions() == D::Scalar
                && matches!(output.data_type(), T::F32 | T::I8 | T::U8 | T::I16 | T::U16)
        }
        Checked::Invalid => false,
    };
    times_ok && values_ok
}

/// The file's animations that move at least one joint of its rig (read through the module's
/// panic guard: malformed data is an error, never a panic).
pub fn clips(asset: &GltfAsset) -> Result<Vec<Clip>, Panicked> {
    contain(|| read_clips(asset))
}

fn read_clips(asset: &GltfAsset) -> Vec<Clip> {
    let joint_of = &asset.rig_file.joint_of_node;
    let mut out = Vec::new();
    for a in asset.document.animations() {
        let mut duration = 0.0f64;
        let mut channels = 0;
        for (k, c) in a.channels().enumerate() {
            if !channel_resolves(asset, a.index(), k) {
                continue;
            }
            let node = c.target().node().index();
            if !joint_of.get(node).is_some_and(Option::is_some) {
                continue;
            }
            if matches!(c.target().property(), Property::MorphTargetWeights) {
                continue;
            }
            channels += 1;
            let reader = c.reader(|b| asset.buffers.get(b.index()).map(Vec::as_slice));
            if let Some(times) = reader.read_inputs() {
                for t in times {
                    duration = duration.max(f64::from(t));
                }
            }
        }
        if channels > 0 {
            out.push(Clip {
                name: a
                    .name()
                    .map_or_else(|| format!("animation{}", a.index()), str::to_string),
                index: a.index(),
                duration,
                channels,
            });
        }
    }
    out
}

/// Where `t` falls among `times`: the keyframes before and after and the fraction between.
fn bracket(times: &[f32], t: f64) -> Option<(usize, usize, f64, f64)> {
    let n = times.len();
    if n == 0 {
        return None;
    }
    let first = f64::from(times[0]);
    if t <= first || n == 1 {
        return Some((0, 0, 0.0, 0.0));
    }
    let last = f64::from(times[n - 1]);
    if t >= last {
        return Some((n - 1, n - 1, 0.0, 0.0));
    }
    let k = times.partition_point(|&x| f64::from(x) <= t).max(1) - 1;
    let (t0, t1) = (f64::from(times[k]), f64::from(times[k + 1]));
    let dt = t1 - t0;
    let u = if dt > 0.0 { (t - t0) / dt } else { 0.0 };
    Some((k, k + 1, u, dt))
}

/// Cubic Hermite of glTF's CUBICSPLINE: values `p0, p1`, out-tangent of k `m0`, in-tangent of
/// k+1 `m1`, at fraction `u` of an interval `dt` long.
fn hermite(p0: f64, m0: f64, p1: f64, m1: f64, u: f64, dt: f64) -> f64 {
    let (u2, u3) = (u * u, u * u * u);
    (2.0 * u3 - 3.0 * u2 + 1.0) * p0
        + (u3 - 2.0 * u2 + u) * dt * m0
        + (-2.0 * u3 + 3.0 * u2) * p1
        + (u3 - u2) * dt * m1
}

/// Samples `outputs` (each `width` wide; for CUBICSPLINE three per key: in-tangent, value,
/// out-tangent) at `t`.
fn sample(
    times: &[f32],
    outputs: &[f64],
    width: usize,
    mode: Interpolation,
    t: f64,
    rotation: bool,
) -> Option<Vec<f64>> {
    let (k0, k1, u, dt) = bracket(times, t)?;
    let cubic = mode == Interpolation::CubicSpline;
    let stride = if cubic { 3 * width } else { width };
    let value = |k: usize, part: usize| -> Option<&[f64]> {
        let start = k * stride + part * width;
        outputs.get(start..start + width)
    };
    let vpart = usize::from(cubic);
    let a = value(k0, vpart)?;
    if k0 == k1 || mode == Interpolation::Step {
        return Some(a.to_vec());
    }
    let b = value(k1, vpart)?;
    match mode {
        Interpolation::Linear if rotation => {
            let qa = DQuat::from_xyzw(a[0], a[1], a[2], a[3]).normalize();
            let qb = DQuat::from_xyzw(b[0], b[1], b[2], b[3]).normalize();
            Some(qa.slerp(qb, u).to_array().to_vec())
        }
        Interpolation::Linear => Some(a.iter().zip(b).map(|(x, y)| x + (y - x) * u).collect()),
        Interpolation::CubicSpline => {
            let m0 = value(k0, 2)?;
            let m1 = value(k1, 0)?;
            let mut v: Vec<f64> = (0..width)
                .map(|i| hermite(a[i], m0[i], b[i], m1[i], u, dt))
                .collect();
            if rotation {
                let q = DQuat::from_xyzw(v[0], v[1], v[2], v[3]).normalize();
                v = q.to_array().to_vec();
            }
            Some(v)
        }
        Interpolation::Step => Some(a.to_vec()),
    }
}

/// The rig's pose in animation `clip` at time `t` (s): the sampled local transforms of the
/// joints the clip moves, the rest transforms of the others, read back as joint values and
/// projected onto the limits. `None` when the file has no such animation, or its data cannot be
/// read (a panic of the `gltf` crate's readers, contained by the module's guard).
#[must_use]
pub fn pose_at(asset: &GltfAsset, clip: usize, t: f64) -> Option<Vec<f64>> {
    contain(|| sample_pose(asset, clip, t)).ok().flatten()
}

fn sample_pose(asset: &GltfAsset, clip: usize, t: f64) -> Option<Vec<f64>> {
    let anim = asset.document.animations().nth(clip)?;
    let rig = &asset.rig_file.rig;
    let mut posed: Vec<Option<Trs>> = vec![None; rig.len()];
    for (k, c) in anim.channels().enumerate() {
        if !channel_resolves(asset, clip, k) {
            continue;
        }
        let node = c.target().node().index();
        let Some(Some(j)) = asset.rig_file.joint_of_node.get(node).copied() else {
            continue;
        };
        if matches!(c.target().property(), Property::MorphTargetWeights) {
            continue;
        }
        let reader = c.reader(|b| asset.buffers.get(b.index()).map(Vec::as_slice));
        let Some(times) = reader.read_inputs().map(Iterator::collect::<Vec<f32>>) else {
            continue;
        };
        let mode = c.sampler().interpolation();
        let trs = posed[j].get_or_insert(rig.joint(j).rest);
        use gltf::animation::util::ReadOutputs;
        match reader.read_outputs() {
            Some(ReadOutputs::Translations(it)) => {
                let flat: Vec<f64> = it.flat_map(|v| v.map(f64::from)).collect();
                if let Some(v) = sample(&times, &flat, 3, mode, t, false) {
                    trs.translation = DVec3::new(v[0], v[1], v[2]);
                }
            }
            Some(ReadOutputs::Rotations(r)) => {
                let flat: Vec<f64> = r.into_f32().flat_map(|v| v.map(f64::from)).collect();
                if let Some(v) = sample(&times, &flat, 4, mode, t, true) {
                    let q = DQuat::from_xyzw(v[0], v[1], v[2], v[3]);
                    if q.is_finite() && q.length() > 1e-9 {
                        trs.rotation = q.normalize();
                    }
                }
            }
            Some(ReadOutputs::Scales(it)) => {
                let flat: Vec<f64> = it.flat_map(|v| v.map(f64::from)).collect();
                if let Some(v) = sample(&times, &flat, 3, mode, t, false) {
                    trs.scale = DVec3::new(v[0], v[1], v[2]);
                }
            }
            _ => {}
        }
    }
    Some(pose_from_trs(rig, &posed))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brackets_and_interpolates() {
        let times = [0.0f32, 1.0, 3.0];
        assert_eq!(bracket(&times, -1.0), Some((0, 0, 0.0, 0.0)));
        assert_eq!(bracket(&times, 5.0), Some((2, 2, 0.0, 0.0)));
        let (k0, k1, u, dt) = bracket(&times, 2.0).expect("inside");
        assert_eq!((k0, k1), (1, 2));
        assert!((u - 0.5).abs() < 1e-12 && (dt - 2.0).abs() < 1e-12);
        let out = [0.0, 10.0, 30.0];
        let v = sample(&times, &out, 1, Interpolation::Linear, 2.0, false).expect("samples");
        assert!((v[0] - 20.0).abs() < 1e-12);
        let v = sample(&times, &out, 1, Interpolation::Step, 2.0, false).expect("samples");
        assert_eq!(v[0], 10.0);
        // cubic with zero tangents: smoothstep between the values
        let cubic = [0.0, 0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 30.0, 0.0];
        let v = sample(&times, &cubic, 1, Interpolation::CubicSpline, 2.0, false).expect("samples");
        assert!((v[0] - 20.0).abs() < 1e-12, "{v:?}");
        // rotations slerp
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let rot = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, h, h];
        let v = sample(&[0.0, 1.0], &rot, 4, Interpolation::Linear, 0.5, true).expect("samples");
        let q = DQuat::from_xyzw(v[0], v[1], v[2], v[3]);
        assert!((q.angle_between(DQuat::IDENTITY) - std::f64::consts::FRAC_PI_4).abs() < 1e-9);
    }
}
