//! What the GPU draws, one record each: instanced solids, thick lines and translucent
//! triangle vertices, in the layouts the shaders read.

use bytemuck::{Pod, Zeroable};
use glam::{Affine3A, Mat3, Vec3};

use super::Srgba;
#[cfg(doc)]
use super::{MeshKind, SceneView};

/// Instance flag: draw in the overlay layer, in front of all scene geometry (goal handles).
pub const FLAG_OVERLAY: u32 = 1;
/// Line flag: fade out with distance from the grid centre ([`SceneView::grid_centre`]).
pub const FLAG_GRID_FADE: u32 = 2;
/// Solid flag: flat colour, no lighting.
pub const FLAG_UNLIT: u32 = 4;

/// One instanced solid: a [`MeshKind`] placed by an affine map. GPU layout (64 bytes), matches
/// `MeshIn` locations 2–6 in `shaders/mesh.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct MeshInstance {
    /// Rows of the 3×4 matrix `world_from_mesh` (linear part and translation).
    pub rows: [[f32; 4]; 3],
    /// sRGB colour (alpha ignored: solids are opaque).
    pub colour: Srgba,
    /// `FLAG_*` bits.
    pub flags: u32,
    _pad: [u32; 2],
}

impl MeshInstance {
    /// An instance at `world_from_mesh` (keep its determinant positive: back faces are culled).
    #[must_use]
    pub fn new(world_from_mesh: Affine3A, colour: Srgba, flags: u32) -> Self {
        let m = world_from_mesh.matrix3;
        let t = world_from_mesh.translation;
        Self {
            rows: [
                [m.x_axis.x, m.y_axis.x, m.z_axis.x, t.x],
                [m.x_axis.y, m.y_axis.y, m.z_axis.y, t.y],
                [m.x_axis.z, m.y_axis.z, m.z_axis.z, t.z],
            ],
            colour,
            flags,
            _pad: [0; 2],
        }
    }

    /// The affine map back.
    #[must_use]
    pub fn world_from_mesh(&self) -> Affine3A {
        let r = &self.rows;
        Affine3A::from_mat3_translation(
            Mat3::from_cols(
                Vec3::new(r[0][0], r[1][0], r[2][0]),
                Vec3::new(r[0][1], r[1][1], r[2][1]),
                Vec3::new(r[0][2], r[1][2], r[2][2]),
            ),
            Vec3::new(r[0][3], r[1][3], r[2][3]),
        )
    }
}

/// One thick line segment, expanded to a screen-space quad by `shaders/line.wgsl` (40 bytes,
/// locations 0–5 there).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct LineInstance {
    /// Start (world).
    pub a: [f32; 3],
    /// Width in pixels.
    pub width: f32,
    /// End (world).
    pub b: [f32; 3],
    /// `FLAG_*` bits.
    pub flags: u32,
    /// sRGB colour with alpha.
    pub colour: Srgba,
    /// Dash period in world units (half on, half off); 0 for a solid line.
    pub dash: f32,
}

/// A vertex of the translucent triangle list (limit fans and cones), 16 bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct TriVertex {
    /// Position (world).
    pub position: [f32; 3],
    /// sRGB colour with alpha.
    pub colour: Srgba,
}
