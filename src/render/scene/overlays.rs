//! Solver-lab overlays: ellipsoids, arrows, ghost skeletons and point clouds.

use glam::{Affine3A, DAffine3, Mat3, Vec3};

use super::{basis_y, palette, v3, MeshKind, SceneView, Srgba};
use crate::kinematics::Rig;
use crate::render::mesh::{bone_corners, BONE_FACES};

/// Latitude rings (pole to pole, poles included) of [`SceneView::push_ellipsoid`]'s surface.
const ELLIPSOID_RINGS: usize = 10;
/// Longitude segments of [`SceneView::push_ellipsoid`]'s surface.
const ELLIPSOID_SEGMENTS: usize = 24;
/// Line segments of each principal outline of [`SceneView::push_ellipsoid`].
const ELLIPSE_SEGMENTS: usize = 48;

/// Solver-lab overlays: ellipsoids, arrows, ghost skeletons and point clouds. Call these after
/// [`SceneView::fill_from_rig`] (which clears the scene and sets [`SceneView::marker_radius`]);
/// none of them adds pick targets.
impl SceneView {
    /// Translucent triangles one [`SceneView::push_ellipsoid`] adds (to [`SceneView::tris`],
    /// three vertices each).
    pub const ELLIPSOID_TRIANGLES: usize = 2 * ELLIPSOID_SEGMENTS * (ELLIPSOID_RINGS - 1);
    /// Lines one [`SceneView::push_ellipsoid`] adds: three principal ellipses.
    pub const ELLIPSOID_LINES: usize = 3 * ELLIPSE_SEGMENTS;

    /// Adds the ellipsoid `{centre + Σ sᵢ axesᵢ : |s| ≤ 1}` — semi-axes `axes` (need not be
    /// orthogonal; a zero axis gives a flat ellipsoid) — as a translucent `fill` surface
    /// ([`Self::ELLIPSOID_TRIANGLES`] triangles) and its three principal ellipses as `outline`
    /// lines ([`Self::ELLIPSOID_LINES`]). Non-finite input adds nothing.
    pub fn push_ellipsoid(&mut self, centre: Vec3, axes: [Vec3; 3], fill: Srgba, outline: Srgba) {
        if !(centre.is_finite() && axes.iter().all(|a| a.is_finite())) {
            return;
        }
        let [a, b, c] = axes;
        let at = |ring: usize, seg: usize| {
            let theta = std::f32::consts::PI * ring as f32 / (ELLIPSOID_RINGS - 1) as f32;
            let phi = std::f32::consts::TAU * seg as f32 / ELLIPSOID_SEGMENTS as f32;
            centre + (a * phi.cos() + b * phi.sin()) * theta.sin() + c * theta.cos()
        };
        for ring in 0..ELLIPSOID_RINGS - 1 {
            for seg in 0..ELLIPSOID_SEGMENTS {
                let (p00, p01) = (at(ring, seg), at(ring, seg + 1));
                let (p10, p11) = (at(ring + 1, seg), at(ring + 1, seg + 1));
                self.push_tri([p00, p10, p11], fill);
                self.push_tri([p00, p11, p01], fill);
            }
        }
        for (u, v) in [(a, b), (b, c), (c, a)] {
            self.push_arc(
                centre,
                u,
                v,
                0.0,
                std::f32::consts::TAU,
                outline,
                1.5,
                0,
                ELLIPSE_SEGMENTS,
            );
        }
    }

    /// Adds an arrow from `from` along `vector`: a `width`-pixel shaft line and a lit cone head
    /// ([`MeshKind::Cone`]) `head` long (shorter arrows are all head, scaled down). Returns
    /// whether anything was added (nothing for a zero or non-finite vector).
    pub fn push_arrow(
        &mut self,
        from: Vec3,
        vector: Vec3,
        colour: Srgba,
        width: f32,
        head: f32,
    ) -> bool {
        let len = vector.length();
        if !(len > 1e-9 && len.is_finite() && from.is_finite() && head > 0.0) {
            return false;
        }
        let dir = vector / len;
        let h = head.min(len);
        let tip = from + vector;
        if len > h {
            self.push_line(from, tip - dir * h, colour, width, 0);
        }
        let rot = basis_y(dir, dir.any_orthogonal_vector());
        self.push_mesh(
            MeshKind::Cone,
            Affine3A::from_mat3_translation(
                rot * Mat3::from_diagonal(Vec3::new(0.38 * h, h, 0.38 * h)),
                tip - dir * h,
            ),
            colour,
            0,
        );
        true
    }

    /// Adds a "ghost" of `rig` at another pose (`world`, from forward kinematics): every bone a
    /// translucent octahedron in `colour` (its alpha sets the translucency) with a thin centre
    /// line, every joint a small dot. Nothing is pickable; sizes follow
    /// [`SceneView::marker_radius`] as set by the last [`SceneView::fill_from_rig`], and
    /// [`SceneView::bounds`] grows to include the ghost (framing shows it).
    pub fn push_ghost_rig(&mut self, rig: &Rig, world: &[DAffine3], colour: Srgba) {
        let n = rig.len().min(world.len());
        let r = self.marker_radius.max(1e-6);
        let line = palette::with_alpha(colour, colour[3].saturating_add(0x40));
        let corners = bone_corners();
        for c in 0..n {
            let pc = v3(world[c].translation);
            if !pc.is_finite() {
                continue;
            }
            self.push_line(pc, pc, line, 6.0, 0);
            self.grow_bounds(pc, r);
            let Some(p) = rig.joint(c).parent.filter(|&p| p < n) else {
                continue;
            };
            let pp = v3(world[p].translation);
            let d = pc - pp;
            let len = d.length();
            if !(len > 1e-6 && len.is_finite()) {
                continue;
            }
            let dir = d / len;
            let half_width = (0.1 * len).min(2.0 * r);
            let rot = basis_y(dir, world[p].matrix3.x_axis.as_vec3());
            let m = Affine3A::from_mat3_translation(
                rot * Mat3::from_diagonal(Vec3::new(half_width, len, half_width)),
                pp,
            );
            let k = corners.map(|v| m.transform_point3(v));
            for f in BONE_FACES {
                self.push_tri([k[f[0]], k[f[1]], k[f[2]]], colour);
            }
            self.push_line(pp, pc, line, 1.5, 0);
        }
    }

    /// Adds each point as a square dot `size` pixels across (a zero-length line). Non-finite
    /// points are skipped.
    pub fn push_points(&mut self, points: &[Vec3], colour: Srgba, size: f32) {
        self.lines.reserve(points.len());
        for p in points.iter().filter(|p| p.is_finite()) {
            self.push_line(*p, *p, colour, size, 0);
        }
    }
}
