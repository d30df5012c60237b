//! What the lab adds to the viewport's 3D scene: the ellipsoid, the column arrows, the ghosts
//! and the workspace cloud, as plain data the viewport keeps.

use glam::{DAffine3, DVec3, Vec3};

use crate::kinematics::Rig;
use crate::render::{SceneView, Srgba};

/// Colour of the reachable-workspace points.
pub const CLOUD_COLOUR: Srgba = [0x7c, 0xe8, 0xb0, 0xa0];
/// Fill of the manipulability ellipsoid.
pub const ELLIPSOID_FILL: Srgba = [0x9a, 0x7c, 0xff, 0x38];
/// Outline of the manipulability ellipsoid.
pub const ELLIPSOID_OUTLINE: Srgba = [0xc4, 0xb4, 0xff, 0xe0];

/// An arrow of the Jacobian-columns view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OverlayArrow {
    /// Tail (world).
    pub from: DVec3,
    /// Tail to tip (world).
    pub vector: DVec3,
    /// sRGB colour.
    pub colour: Srgba,
}

/// What the lab adds to the 3D view this frame (plain data, kept by the viewport).
#[derive(Clone, Debug, Default)]
pub struct LabOverlay {
    /// Centre and semi-axes of the manipulability ellipsoid.
    pub ellipsoid: Option<(DVec3, [DVec3; 3])>,
    /// The Jacobian columns as arrows.
    pub arrows: Vec<OverlayArrow>,
    /// Ghost skeletons: world transforms and colour.
    pub ghosts: Vec<(Vec<DAffine3>, Srgba)>,
    /// Reachable-workspace points.
    pub cloud: Vec<Vec3>,
    /// A line for the viewport's corner (what a lab view shows, or why it shows nothing).
    pub note: Option<String>,
    /// Version of the [`super::ReachCloud`] copied into `cloud`.
    pub(super) cloud_built: Option<usize>,
}

impl LabOverlay {
    /// Removes the per-frame parts (the cloud stays until the lab replaces or drops it).
    pub(super) fn clear(&mut self) {
        self.note = None;
        self.ellipsoid = None;
        self.arrows.clear();
        self.ghosts.clear();
    }

    /// Adds everything to `scene` (after [`SceneView::fill_from_rig`]): arrow heads are sized
    /// from the scene's joint markers.
    pub fn push_into(&self, scene: &mut SceneView, rig: &Rig) {
        let r = scene.marker_radius.max(1e-6);
        if !self.cloud.is_empty() {
            scene.push_points(&self.cloud, CLOUD_COLOUR, 3.0);
        }
        for (world, colour) in &self.ghosts {
            scene.push_ghost_rig(rig, world, *colour);
        }
        if let Some((c, axes)) = self.ellipsoid {
            scene.push_ellipsoid(
                c.as_vec3(),
                axes.map(|a| a.as_vec3()),
                ELLIPSOID_FILL,
                ELLIPSOID_OUTLINE,
            );
        }
        for a in &self.arrows {
            scene.push_arrow(a.from.as_vec3(), a.vector.as_vec3(), a.colour, 3.0, 2.5 * r);
        }
    }
}
