//! The orbit camera: a target point, a distance and two angles, with the matrices, picking rays
//! and projections the viewport needs.

use glam::camera::rh::{proj::directx, view::look_at_mat4};
use glam::{Mat3, Mat4, Vec2, Vec3, Vec4Swizzles};

/// Which world axis points up (the orbit's pole and the normal of the ground grid).
///
/// glTF is y-up; robot descriptions converted from URDF usually put +z up.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
pub enum Up {
    /// +Y up (glTF's convention, the bench humanoid).
    #[default]
    Y,
    /// +Z up (robot arms).
    Z,
}

impl Up {
    /// The unit up vector.
    #[must_use]
    pub fn vector(self) -> Vec3 {
        match self {
            Up::Y => Vec3::Y,
            Up::Z => Vec3::Z,
        }
    }

    /// Rotation from the canonical y-up orbit frame to world: identity for [`Up::Y`]; for
    /// [`Up::Z`] it maps +Y to +Z and +Z to −Y (so the default view looks along +Y).
    #[must_use]
    pub fn world_from_orbit(self) -> Mat3 {
        match self {
            Up::Y => Mat3::IDENTITY,
            Up::Z => Mat3::from_cols(Vec3::X, Vec3::Z, -Vec3::Y),
        }
    }

    /// The two unit vectors spanning the ground plane, `(u, v)` with `u × v = up`.
    #[must_use]
    pub fn ground_axes(self) -> (Vec3, Vec3) {
        match self {
            Up::Y => (Vec3::Z, Vec3::X),
            Up::Z => (Vec3::X, Vec3::Y),
        }
    }
}

/// A ray in world space; `dir` has unit length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Start point (the camera's eye for [`Camera::ray`]).
    pub origin: Vec3,
    /// Unit direction.
    pub dir: Vec3,
}

impl Ray {
    /// The point at parameter `t` (a distance, since `dir` is a unit vector).
    #[must_use]
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.dir * t
    }
}

impl Ray {
    /// Where the ray meets the plane through `point` with normal `normal`; `None` when it runs
    /// parallel to the plane or the plane is behind the origin. (Free dragging of a goal: the
    /// plane through the goal facing the camera.)
    #[must_use]
    pub fn hit_plane(&self, point: Vec3, normal: Vec3) -> Option<Vec3> {
        let denom = self.dir.dot(normal);
        if denom.abs() < 1e-9 {
            return None;
        }
        let t = (point - self.origin).dot(normal) / denom;
        (t >= 0.0 && t.is_finite()).then(|| self.at(t))
    }

    /// The parameter `s` of the point `origin + s · dir` of a line closest to this ray (`dir`
    /// need not be unit length); `None` when the line is parallel to the ray. (Dragging a goal
    /// along one of its arrows.)
    #[must_use]
    pub fn closest_on_line(&self, origin: Vec3, dir: Vec3) -> Option<f32> {
        // Minimise |o + t d - (p + s e)| over t and s.
        let (d, e) = (self.dir, dir);
        let w = self.origin - origin;
        let (a, b, c) = (d.dot(d), d.dot(e), e.dot(e));
        let (dd, ee) = (d.dot(w), e.dot(w));
        let denom = a * c - b * b;
        if denom.abs() <= 1e-9 * a * c {
            return None;
        }
        let s = (a * ee - b * dd) / denom;
        s.is_finite().then_some(s)
    }
}

/// Radians of orbit per pixel of pointer movement in [`Camera::orbit`].
pub const ORBIT_RADIANS_PER_PIXEL: f32 = 0.008;

/// Pitch stays this far from straight up or down, so the view matrix stays well defined.
const PITCH_LIMIT: f32 = 1.55;
const MIN_DISTANCE: f32 = 1e-4;
/// The narrowest and widest vertical fields of view (1° and 170°).
const MIN_FOV: f32 = 0.017_453_3;
const MAX_FOV: f32 = 2.967_06;
const MAX_DISTANCE: f32 = 1e7;

/// An orbit camera looking at `target` from `distance` away, at `yaw` about the up axis and
/// `pitch` above the ground plane, with a vertical field of view `fov_y`. Right-handed; the
/// projection maps depth to `[0, 1]` (wgpu's convention).
///
/// With `yaw = pitch = 0` the eye sits on the +Z side of the target for [`Up::Y`] (on the −Y
/// side for [`Up::Z`]); positive yaw moves it towards +X, positive pitch raises it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Camera {
    /// The point orbited around and looked at (world).
    pub target: Vec3,
    /// Distance from the eye to the target (world units, > 0).
    pub distance: f32,
    /// Angle about the up axis (rad).
    pub yaw: f32,
    /// Angle above the ground plane (rad), kept within ±89°.
    pub pitch: f32,
    /// Vertical field of view (rad).
    pub fov_y: f32,
    /// World up axis.
    pub up: Up,
}

impl Default for Camera {
    fn default() -> Self {
        Self::new(Up::Y)
    }
}

impl Camera {
    /// A three-quarter view (yaw 35°, pitch 20°, 40° field of view) of the origin from 3 units.
    #[must_use]
    pub fn new(up: Up) -> Self {
        Self {
            target: Vec3::ZERO,
            distance: 3.0,
            yaw: 35f32.to_radians(),
            pitch: 20f32.to_radians(),
            fov_y: 40f32.to_radians(),
            up,
        }
    }

    /// Why this camera cannot be used (a value not finite or out of range), if it cannot:
    /// what a camera read back from a saved session must pass.
    pub fn check(&self) -> Result<(), String> {
        if !(self.target.is_finite() && self.target.length() <= MAX_DISTANCE) {
            return Err(format!(
                "target {:?} is not a finite point in range",
                self.target
            ));
        }
        if !(self.distance.is_finite() && (MIN_DISTANCE..=MAX_DISTANCE).contains(&self.distance)) {
            return Err(format!(
                "distance {} is outside {MIN_DISTANCE}..={MAX_DISTANCE}",
                self.distance
            ));
        }
        if !self.yaw.is_finite() {
            return Err(format!("yaw {} is not finite", self.yaw));
        }
        if !(self.pitch.is_finite() && self.pitch.abs() <= PITCH_LIMIT) {
            return Err(format!("pitch {} is outside ±{PITCH_LIMIT}", self.pitch));
        }
        let (lo, hi) = (MIN_FOV, MAX_FOV);
        if !(self.fov_y.is_finite() && (lo..=hi).contains(&self.fov_y)) {
            return Err(format!(
                "field of view {} is outside {lo}..={hi} rad",
                self.fov_y
            ));
        }
        Ok(())
    }

    /// Unit vector from the target towards the eye.
    #[must_use]
    pub fn backward(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.up.world_from_orbit() * Vec3::new(cp * sy, sp, cp * cy)
    }

    /// The eye position (world).
    #[must_use]
    pub fn eye(&self) -> Vec3 {
        self.target + self.backward() * self.distance
    }

    /// Unit vector pointing right on screen (world).
    #[must_use]
    pub fn right(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        self.up.world_from_orbit() * Vec3::new(cy, 0.0, -sy)
    }

    /// Unit vector pointing up on screen (world).
    #[must_use]
    pub fn screen_up(&self) -> Vec3 {
        self.backward().cross(self.right())
    }

    /// Near and far clip distances, scaled with the orbit distance.
    #[must_use]
    pub fn clip_range(&self) -> (f32, f32) {
        let d = self.distance.max(MIN_DISTANCE);
        (d * 0.005, d * 200.0)
    }

    /// `view_from_world`: world to right-handed view space (x right, y up, looking along −z).
    #[must_use]
    pub fn view_from_world(&self) -> Mat4 {
        look_at_mat4(self.eye(), self.target, self.screen_up())
    }

    /// `clip_from_view` for a viewport of the given aspect ratio (width / height), depth in
    /// `[0, 1]`.
    #[must_use]
    pub fn clip_from_view(&self, aspect: f32) -> Mat4 {
        let (near, far) = self.clip_range();
        let aspect = if aspect.is_finite() && aspect > 0.0 {
            aspect
        } else {
            1.0
        };
        directx::perspective(self.fov_y.clamp(0.01, 3.0), aspect, near, far)
    }

    /// `clip_from_world` for a viewport of `viewport` pixels.
    #[must_use]
    pub fn clip_from_world(&self, viewport: Vec2) -> Mat4 {
        self.clip_from_view(aspect_of(viewport)) * self.view_from_world()
    }

    /// World length of one pixel at the target's depth in a viewport `viewport_height` pixels
    /// high: multiply by a pixel size to get handles of constant screen size.
    #[must_use]
    pub fn world_per_pixel(&self, viewport_height: f32) -> f32 {
        2.0 * self.distance * (0.5 * self.fov_y).tan() / viewport_height.max(1.0)
    }

    /// Orbits by a pointer movement of `(dx, dy)` pixels: dragging right turns the scene right,
    /// dragging down raises the eye. See `ORBIT_RADIANS_PER_PIXEL`.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * ORBIT_RADIANS_PER_PIXEL;
        self.yaw = self.yaw.rem_euclid(std::f32::consts::TAU);
        self.pitch = (self.pitch + dy * ORBIT_RADIANS_PER_PIXEL).clamp(-PITCH_LIMIT, PITCH_LIMIT);
    }

    /// Pans by a pointer movement of `(dx, dy)` pixels in a viewport of `viewport` pixels: the
    /// point under the pointer at the target's depth follows the pointer.
    pub fn pan(&mut self, dx: f32, dy: f32, viewport: Vec2) {
        let per_pixel = self.world_per_pixel(viewport.y);
        self.target += (-self.right() * dx + self.screen_up() * dy) * per_pixel;
    }

    /// Zooms by `factor`: the distance is divided by it (> 1 moves closer).
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance = (self.distance / factor).clamp(MIN_DISTANCE, MAX_DISTANCE);
        }
    }

    /// Frames the box `[min, max]` for a landscape (or square) viewport, keeping the angles.
    pub fn frame(&mut self, bounds_min: Vec3, bounds_max: Vec3) {
        self.frame_aspect(bounds_min, bounds_max, 1.0);
    }

    /// Frames the box `[min, max]` so that all eight corners fit a viewport of aspect ratio
    /// `aspect` (width / height) with a small margin, keeping the angles.
    pub fn frame_aspect(&mut self, bounds_min: Vec3, bounds_max: Vec3, aspect: f32) {
        let (lo, hi) = (bounds_min.min(bounds_max), bounds_min.max(bounds_max));
        if !(lo.is_finite() && hi.is_finite()) {
            return;
        }
        let centre = 0.5 * (lo + hi);
        let half = (0.5 * (hi - lo)).max(Vec3::splat(1e-4 * (hi - lo).length().max(1e-3)));
        let tan_y = (0.5 * self.fov_y).tan();
        let tan_x = tan_y * aspect.clamp(1e-3, 1e3);
        let (r, u, b) = (self.right(), self.screen_up(), self.backward());
        let mut distance = 0.0f32;
        for i in 0..8 {
            let s = Vec3::new(
                if i & 1 == 0 { -1.0 } else { 1.0 },
                if i & 2 == 0 { -1.0 } else { 1.0 },
                if i & 4 == 0 { -1.0 } else { 1.0 },
            );
            let p = half * s;
            // The corner sits |x| right of the view axis at depth (D - z): it fits when
            // |x| <= (D - z) tan(fov_x / 2), and likewise for y.
            let (x, y, z) = (p.dot(r), p.dot(u), p.dot(b));
            distance = distance.max(z + x.abs() / tan_x).max(z + y.abs() / tan_y);
        }
        self.target = centre;
        self.distance = (distance * 1.08).clamp(MIN_DISTANCE, MAX_DISTANCE);
    }

    /// The picking ray through `pixel` (origin top-left, y down) of a viewport of
    /// `viewport_size` pixels; it starts at the eye.
    #[must_use]
    pub fn ray(&self, pixel: Vec2, viewport_size: Vec2) -> Ray {
        let size = viewport_size.max(Vec2::ONE);
        let ndc = Vec2::new(2.0 * pixel.x / size.x - 1.0, 1.0 - 2.0 * pixel.y / size.y);
        let tan_y = (0.5 * self.fov_y).tan();
        let dir_view = Vec3::new(ndc.x * tan_y * aspect_of(size), ndc.y * tan_y, -1.0);
        // View space is (right, screen up, backward).
        let dir = (self.right() * dir_view.x
            + self.screen_up() * dir_view.y
            + self.backward() * dir_view.z)
            .normalize_or(-self.backward());
        Ray {
            origin: self.eye(),
            dir,
        }
    }

    /// Where `world_point` lands in a viewport of `viewport` pixels (origin top-left, y down);
    /// `None` when it is behind the eye. Points outside the viewport still get a position.
    #[must_use]
    pub fn project(&self, world_point: Vec3, viewport: Vec2) -> Option<Vec2> {
        let clip = self.clip_from_world(viewport) * world_point.extend(1.0);
        if clip.w <= 1e-9 || !clip.is_finite() {
            return None;
        }
        let ndc = clip.xy() / clip.w;
        Some(Vec2::new(
            (ndc.x + 1.0) * 0.5 * viewport.x,
            (1.0 - ndc.y) * 0.5 * viewport.y,
        ))
    }
}

fn aspect_of(viewport: Vec2) -> f32 {
    if viewport.y > 0.0 && viewport.x > 0.0 {
        viewport.x / viewport.y
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
        (a - b).length() <= tol
    }

    #[test]
    fn basis_is_orthonormal_and_right_handed() {
        for up in [Up::Y, Up::Z] {
            let mut c = Camera::new(up);
            for (yaw, pitch) in [(0.0, 0.0), (1.0, 0.5), (-2.0, -1.2), (3.0, 1.5)] {
                c.yaw = yaw;
                c.pitch = pitch;
                let (r, u, b) = (c.right(), c.screen_up(), c.backward());
                assert!((r.length() - 1.0).abs() < 1e-5);
                assert!((u.length() - 1.0).abs() < 1e-5);
                assert!(r.dot(u).abs() < 1e-5 && r.dot(b).abs() < 1e-5);
                assert!(close(r.cross(u), b, 1e-5), "right x up = backward");
                // Screen up never points below the horizon.
                assert!(u.dot(up.vector()) >= 0.0);
            }
        }
    }

    #[test]
    fn z_up_default_looks_along_plus_y() {
        let mut c = Camera::new(Up::Z);
        c.yaw = 0.0;
        c.pitch = 0.0;
        assert!(close(c.backward(), -Vec3::Y, 1e-6));
        assert!(close(c.screen_up(), Vec3::Z, 1e-6));
        assert!(close(c.right(), Vec3::X, 1e-6));
    }

    #[test]
    fn project_and_ray_agree() {
        let viewport = Vec2::new(640.0, 360.0);
        let mut c = Camera::new(Up::Y);
        c.target = Vec3::new(0.3, 1.0, -0.2);
        c.distance = 2.5;
        let p = Vec3::new(0.5, 1.2, 0.1);
        let px = c.project(p, viewport).expect("in front");
        let ray = c.ray(px, viewport);
        // The point lies on the ray through its own projection.
        let t = (p - ray.origin).dot(ray.dir);
        assert!(close(ray.at(t), p, 1e-4), "{:?} vs {p:?}", ray.at(t));
        // The target projects to the centre.
        let centre = c.project(c.target, viewport).expect("in front");
        assert!((centre - viewport * 0.5).length() < 1e-3);
        // Points behind the eye do not project.
        assert!(c.project(c.eye() + c.backward(), viewport).is_none());
    }

    #[test]
    fn ray_helpers() {
        let ray = Ray {
            origin: Vec3::new(0.0, 0.0, 5.0),
            dir: -Vec3::Z,
        };
        let p = ray.hit_plane(Vec3::ZERO, Vec3::Z).expect("hits");
        assert!(p.length() < 1e-6);
        assert!(ray.hit_plane(Vec3::ZERO, Vec3::X).is_none(), "parallel");
        assert!(
            ray.hit_plane(Vec3::new(0.0, 0.0, 6.0), Vec3::Z).is_none(),
            "behind"
        );
        // A line along x through (0, 1, 0): closest to the ray (the z axis) at x = 0.
        let s = ray
            .closest_on_line(Vec3::new(-2.0, 1.0, 0.0), Vec3::X * 2.0)
            .expect("not parallel");
        assert!((s - 1.0).abs() < 1e-5, "{s}");
        assert!(ray.closest_on_line(Vec3::X, Vec3::Z).is_none());
    }

    #[test]
    fn view_matrix_maps_target_ahead() {
        let c = Camera::new(Up::Z);
        let v = c.view_from_world();
        let t = v.transform_point3(c.target);
        assert!(close(t, Vec3::new(0.0, 0.0, -c.distance), 1e-4), "{t:?}");
        let e = v.transform_point3(c.eye());
        assert!(e.length() < 1e-4);
    }

    #[test]
    fn frame_fits_every_corner() {
        for up in [Up::Y, Up::Z] {
            for aspect in [0.5f32, 1.0, 16.0 / 9.0] {
                let mut c = Camera::new(up);
                let (lo, hi) = (Vec3::new(-0.3, 0.0, -0.2), Vec3::new(0.4, 1.8, 0.25));
                c.frame_aspect(lo, hi, aspect);
                let viewport = Vec2::new(400.0 * aspect, 400.0);
                for i in 0..8 {
                    let p = Vec3::new(
                        if i & 1 == 0 { lo.x } else { hi.x },
                        if i & 2 == 0 { lo.y } else { hi.y },
                        if i & 4 == 0 { lo.z } else { hi.z },
                    );
                    let px = c.project(p, viewport).expect("in front");
                    assert!(
                        px.x >= 0.0 && px.y >= 0.0 && px.x <= viewport.x && px.y <= viewport.y,
                        "{up:?} aspect {aspect}: corner {p:?} at {px:?}"
                    );
                }
                // And it is not absurdly far: the box spans a good part of the view.
                let a = c.project(lo, viewport).expect("in front");
                let b = c.project(hi, viewport).expect("in front");
                assert!((a - b).length() > 0.4 * viewport.y);
            }
        }
    }

    #[test]
    fn pan_moves_target_with_pointer() {
        let viewport = Vec2::new(800.0, 600.0);
        let mut c = Camera::new(Up::Y);
        let before = c.project(Vec3::ZERO, viewport).expect("in front");
        c.pan(40.0, -25.0, viewport);
        let after = c.project(Vec3::ZERO, viewport).expect("in front");
        // The world origin (at the target's depth) moved with the pointer.
        assert!((after - before - Vec2::new(40.0, -25.0)).length() < 0.5);
    }

    #[test]
    fn orbit_and_zoom_stay_in_range() {
        let mut c = Camera::new(Up::Y);
        c.orbit(0.0, 1e6);
        assert!(c.pitch <= PITCH_LIMIT);
        c.orbit(0.0, -1e6);
        assert!(c.pitch >= -PITCH_LIMIT);
        let d = c.distance;
        c.zoom(2.0);
        assert!((c.distance - d / 2.0).abs() < 1e-6);
        c.zoom(0.0);
        c.zoom(f32::NAN);
        assert!((c.distance - d / 2.0).abs() < 1e-6);
        assert!(c.view_from_world().is_finite());
    }
}
