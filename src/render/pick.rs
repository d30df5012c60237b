//! Picking on the CPU: a ray against the [`SceneView`]'s pick shapes.

use glam::Vec3;

use super::camera::Ray;
use super::mesh::{bone_corners, BONE_FACES};
use super::scene::{PickShape, PickTarget, SceneView};

/// What a ray hit, and where.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// The thing hit.
    pub target: PickTarget,
    /// Distance along the ray (0 when the ray starts inside the shape).
    pub distance: f32,
    /// The hit point (world).
    pub point: Vec3,
}

/// A hit and the rank of what it hit ([`super::scene::Pickable::rank`]).
type Ranked = Option<(u8, Hit)>;

/// The thing `ray` hits first. Goal handles take priority (they are drawn on top): a goal
/// sphere wins over everything — also over its own arrows, which start inside it, so grabbing
/// the middle of a handle drags it freely — then the nearest goal arrow or ring, then the rig's
/// parts: moving joints and their bones before fixed helper nodes, the nearest first.
#[must_use]
pub fn pick(scene: &SceneView, ray: Ray) -> Option<Hit> {
    let dir = ray.dir.normalize_or_zero();
    if dir == Vec3::ZERO || !ray.origin.is_finite() {
        return None;
    }
    let ray = Ray {
        origin: ray.origin,
        dir,
    };
    // the nearest best-ranked hit of each kind: goal spheres, then arrows and rings, then the rest
    let (mut sphere, mut arrow, mut other): (Ranked, Ranked, Ranked) = (None, None, None);
    for p in &scene.pickables {
        let Some(t) = intersect(&p.shape, &ray) else {
            continue;
        };
        let slot = match p.target {
            PickTarget::Goal(_) => &mut sphere,
            PickTarget::GoalAxis { .. } | PickTarget::GoalRing { .. } => &mut arrow,
            _ => &mut other,
        };
        let better = slot.is_none_or(|(rank, h)| (p.rank, t) < (rank, h.distance));
        if better {
            *slot = Some((
                p.rank,
                Hit {
                    target: p.target,
                    distance: t,
                    point: ray.at(t),
                },
            ));
        }
    }
    sphere.or(arrow).or(other).map(|(_, h)| h)
}

/// Distance along `ray` (unit direction) to `shape`, `None` on a miss or when the shape is
/// behind the origin.
#[must_use]
pub(crate) fn intersect(shape: &PickShape, ray: &Ray) -> Option<f32> {
    match *shape {
        PickShape::Sphere { centre, radius } => ray_sphere(ray.origin, ray.dir, centre, radius),
        PickShape::Capsule { a, b, radius } => ray_capsule(ray.origin, ray.dir, a, b, radius),
        PickShape::Ring {
            centre,
            normal,
            radius,
            width,
        } => ray_ring(ray.origin, ray.dir, centre, normal, radius, width),
        PickShape::Bone {
            bone_from_world, ..
        } => {
            // An affine map keeps the ray parameter: o + t d maps to o' + t d'.
            let o = bone_from_world.transform_point3(ray.origin);
            let d = bone_from_world.transform_vector3(ray.dir);
            let c = bone_corners();
            BONE_FACES
                .iter()
                .filter_map(|f| ray_triangle(o, d, c[f[0]], c[f[1]], c[f[2]]))
                .min_by(f32::total_cmp)
        }
    }
}

fn ray_sphere(o: Vec3, d: Vec3, c: Vec3, r: f32) -> Option<f32> {
    let oc = o - c;
    let b = oc.dot(d);
    let cc = oc.length_squared() - r * r;
    if cc <= 0.0 {
        return Some(0.0);
    }
    let disc = b * b - cc;
    if disc < 0.0 || b > 0.0 {
        return None;
    }
    Some(-b - disc.sqrt())
}

fn ray_capsule(o: Vec3, d: Vec3, a: Vec3, b: Vec3, r: f32) -> Option<f32> {
    let ba = b - a;
    let len2 = ba.length_squared();
    if len2 < 1e-20 {
        return ray_sphere(o, d, a, r);
    }
    // Inside: the closest point of the segment to the origin is within r.
    let s = ((o - a).dot(ba) / len2).clamp(0.0, 1.0);
    if (o - (a + ba * s)).length_squared() <= r * r {
        return Some(0.0);
    }
    let mut best = [ray_sphere(o, d, a, r), ray_sphere(o, d, b, r)]
        .into_iter()
        .flatten()
        .min_by(f32::total_cmp);
    // The side: points at distance r from the axis line, between the ends.
    let axis = ba / len2.sqrt();
    let oa = o - a;
    let dp = d - axis * d.dot(axis);
    let op = oa - axis * oa.dot(axis);
    let qa = dp.length_squared();
    if qa > 1e-12 {
        let qb = op.dot(dp);
        let qc = op.length_squared() - r * r;
        let disc = qb * qb - qa * qc;
        if disc >= 0.0 {
            let t = (-qb - disc.sqrt()) / qa;
            let y = (oa + d * t).dot(axis);
            if t >= 0.0 && y >= 0.0 && y * y <= len2 && best.is_none_or(|bt| t < bt) {
                best = Some(t);
            }
        }
    }
    best
}

/// Möller–Trumbore, both sides; `d` need not be unit length.
fn ray_triangle(o: Vec3, d: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Option<f32> {
    let e1 = b - a;
    let e2 = c - a;
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - a;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t >= 0.0).then_some(t)
}

/// Distance to where the ray crosses the ring's plane, when that point lies within `width` of
/// the ring's line (a ring seen nearly edge-on is picked near its line too).
fn ray_ring(o: Vec3, d: Vec3, c: Vec3, n: Vec3, radius: f32, width: f32) -> Option<f32> {
    let n = n.normalize_or_zero();
    let denom = d.dot(n);
    if denom.abs() > 0.15 {
        let t = (c - o).dot(n) / denom;
        if t > 0.0 && ((o + d * t - c).length() - radius).abs() <= width {
            return Some(t);
        }
        return None;
    }
    // edge-on: the ring is a segment across the view; pick near its two ends and its line
    let t = (c - o).dot(d);
    if t <= 0.0 {
        return None;
    }
    let p = o + d * t;
    let off = p - c;
    let in_plane = off - n * off.dot(n);
    (off.dot(n).abs() <= width && in_plane.length() <= radius + width).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::camera::{Camera, Up};
    use crate::render::scene::{Axis, GoalMarker, Highlights, Pickable, RANK_HELPER, RANK_MOVING};
    use glam::{Affine3A, DVec3, Vec2};

    fn ray(o: Vec3, d: Vec3) -> Ray {
        Ray {
            origin: o,
            dir: d.normalize(),
        }
    }

    fn scene(pickables: &[Pickable]) -> SceneView {
        let mut s = SceneView::new();
        s.pickables.extend_from_slice(pickables);
        s
    }

    fn sphere(target: PickTarget, centre: Vec3, radius: f32) -> Pickable {
        Pickable {
            target,
            rank: RANK_MOVING,
            shape: PickShape::Sphere { centre, radius },
        }
    }

    #[test]
    fn sphere_hits_misses_and_behind() {
        let s = scene(&[sphere(PickTarget::Joint(0), Vec3::new(0.0, 0.0, -5.0), 1.0)]);
        let h = pick(&s, ray(Vec3::ZERO, -Vec3::Z)).expect("hit");
        assert_eq!(h.target, PickTarget::Joint(0));
        assert!((h.distance - 4.0).abs() < 1e-5);
        assert!((h.point - Vec3::new(0.0, 0.0, -4.0)).length() < 1e-5);
        assert!(pick(&s, ray(Vec3::ZERO, Vec3::Z)).is_none(), "behind");
        assert!(
            pick(&s, ray(Vec3::new(1.01, 0.0, 0.0), -Vec3::Z)).is_none(),
            "beside"
        );
        assert!(
            pick(&s, ray(Vec3::ZERO, Vec3::ZERO)).is_none(),
            "no direction"
        );
    }

    #[test]
    fn nearest_wins_among_rig_parts() {
        let s = scene(&[
            sphere(PickTarget::Joint(1), Vec3::new(0.0, 0.0, -8.0), 1.0),
            sphere(PickTarget::Joint(2), Vec3::new(0.0, 0.0, -4.0), 1.0),
            sphere(PickTarget::Joint(3), Vec3::new(0.0, 0.0, -6.0), 1.0),
        ]);
        let h = pick(&s, ray(Vec3::ZERO, -Vec3::Z)).expect("hit");
        assert_eq!(h.target, PickTarget::Joint(2));
    }

    #[test]
    fn goals_win_when_overlapping() {
        let s = scene(&[
            sphere(PickTarget::Joint(0), Vec3::new(0.0, 0.0, -3.0), 1.0),
            sphere(PickTarget::Goal(0), Vec3::new(0.0, 0.0, -6.0), 0.5),
        ]);
        assert_eq!(
            pick(&s, ray(Vec3::ZERO, -Vec3::Z)).map(|h| h.target),
            Some(PickTarget::Goal(0))
        );
        // Where only the joint is under the ray, the joint is picked.
        assert_eq!(
            pick(&s, ray(Vec3::new(0.8, 0.0, 0.0), -Vec3::Z)).map(|h| h.target),
            Some(PickTarget::Joint(0))
        );
    }

    #[test]
    fn capsule_side_caps_and_inside() {
        let a = Vec3::new(-1.0, 0.0, -5.0);
        let b = Vec3::new(1.0, 0.0, -5.0);
        let shape = PickShape::Capsule { a, b, radius: 0.25 };
        let side = intersect(&shape, &ray(Vec3::ZERO, -Vec3::Z)).expect("side");
        assert!((side - 4.75).abs() < 1e-4, "{side}");
        let cap = intersect(&shape, &ray(Vec3::new(-3.0, 0.0, -5.0), Vec3::X)).expect("cap");
        assert!((cap - 1.75).abs() < 1e-4, "{cap}");
        assert_eq!(
            intersect(&shape, &ray(Vec3::new(0.5, 0.1, -5.0), Vec3::Y)),
            Some(0.0)
        );
        assert!(intersect(&shape, &ray(Vec3::new(0.0, 0.3, 0.0), -Vec3::Z)).is_none());
    }

    #[test]
    fn bone_octahedron_is_hit_on_its_body_only() {
        // A bone of length 2 along +X, half width 0.2, head at the origin.
        let m = Affine3A::from_cols(
            Vec3::new(0.0, -0.2, 0.0).into(),
            Vec3::new(2.0, 0.0, 0.0).into(),
            Vec3::new(0.0, 0.0, 0.2).into(),
            Vec3::ZERO.into(),
        );
        assert!(m.matrix3.determinant() > 0.0);
        let s = scene(&[Pickable {
            rank: RANK_MOVING,
            target: PickTarget::Bone {
                parent: 0,
                child: 1,
            },
            shape: PickShape::Bone {
                world_from_bone: m,
                bone_from_world: m.inverse(),
            },
        }]);
        // Through the waist (x = 0.24), from above: the surface sits at z = 0.2 there.
        let h = pick(&s, ray(Vec3::new(0.24, 0.0, 5.0), -Vec3::Z)).expect("waist");
        assert!((h.distance - 4.8).abs() < 1e-4, "{}", h.distance);
        // Near the tail the bone is thin; beside it there is nothing.
        assert!(pick(&s, ray(Vec3::new(1.9, 0.0, 5.0), -Vec3::Z)).is_some());
        assert!(pick(&s, ray(Vec3::new(1.9, 0.1, 5.0), -Vec3::Z)).is_none());
        assert!(pick(&s, ray(Vec3::new(2.1, 0.0, 5.0), -Vec3::Z)).is_none());
    }

    #[test]
    fn scene_goal_arrows_and_joints_through_the_camera() {
        let rig = crate::render::scene::tests_support::arm();
        let (mut w, mut f) = (Vec::new(), Vec::new());
        crate::kinematics::forward_kinematics_frames(&rig, &rig.rest_pose(), &mut w, &mut f);
        let goal_pos = DVec3::new(0.8, 0.9, 0.2);
        let s = SceneView::from_rig(
            &rig,
            &w,
            &f,
            &Highlights::default(),
            &[GoalMarker::new(4, goal_pos)],
        );
        let viewport = Vec2::new(800.0, 600.0);
        let mut cam = Camera::new(Up::Y);
        let (lo, hi) = s.bounds.expect("bounds");
        cam.frame_aspect(lo, hi, viewport.x / viewport.y);

        // A moving joint, clicked at its projection, picks itself (no goal is in the way).
        let p = w[2].translation.as_vec3();
        let px = cam.project(p, viewport).expect("in front");
        let h = pick(&s, cam.ray(px, viewport)).expect("hit");
        assert_eq!(h.target, PickTarget::Joint(2));
        // The fixed base, clicked there, gives way to the moving part beside it.
        let p = w[0].translation.as_vec3();
        let px = cam.project(p, viewport).expect("in front");
        let h = pick(&s, cam.ray(px, viewport)).expect("hit");
        assert_ne!(h.target, PickTarget::Joint(0), "{:?}", h.target);
        // The middle of a bone picks the bone.
        let mid = (w[1].translation + w[2].translation).as_vec3() * 0.5;
        let px = cam.project(mid, viewport).expect("in front");
        assert_eq!(
            pick(&s, cam.ray(px, viewport)).map(|h| h.target),
            Some(PickTarget::Bone {
                parent: 1,
                child: 2
            })
        );
        // Goal sphere and each arrow.
        let g = goal_pos.as_vec3();
        let px = cam.project(g, viewport).expect("in front");
        assert_eq!(
            pick(&s, cam.ray(px, viewport)).map(|h| h.target),
            Some(PickTarget::Goal(0))
        );
        let radius = 1.5 * s.marker_radius;
        for axis in Axis::ALL {
            let along = g + axis.unit() * (3.0 * radius);
            let px = cam.project(along, viewport).expect("in front");
            assert_eq!(
                pick(&s, cam.ray(px, viewport)).map(|h| h.target),
                Some(PickTarget::GoalAxis { goal: 0, axis }),
                "{axis:?}"
            );
        }
        // Empty sky picks nothing.
        assert!(pick(&s, cam.ray(Vec2::new(2.0, 2.0), viewport)).is_none());
    }

    #[test]
    fn moving_joints_win_over_helper_nodes_on_one_ray() {
        // a fixed helper in front, a moving joint behind it on the same ray
        let helper = Pickable {
            rank: RANK_HELPER,
            ..sphere(PickTarget::Joint(0), Vec3::new(0.0, 0.0, 1.0), 0.3)
        };
        let moving = sphere(PickTarget::Joint(1), Vec3::new(0.0, 0.0, -1.0), 0.3);
        let s = scene(&[helper, moving]);
        let hit = pick(&s, ray(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z)).expect("a hit");
        assert_eq!(hit.target, PickTarget::Joint(1));
        // and a goal before both
        let goal = Pickable {
            rank: 0,
            ..sphere(PickTarget::Goal(0), Vec3::new(0.0, 0.0, -3.0), 0.3)
        };
        let s = scene(&[helper, moving, goal]);
        let hit = pick(&s, ray(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z)).expect("a hit");
        assert_eq!(hit.target, PickTarget::Goal(0));
    }
}
