//! Rendering a posed rig to an image, headless, with the same renderer as the app (the
//! `screenshot` subcommand and the golden-image tests).

use anyhow::{Context, Result};
use image::RgbaImage;

use super::camera::{Camera, Up};
use super::model::MeshModel;
use super::offscreen::{describe_adapter, AdapterPreference, OffscreenRenderer};
use super::scene::{guess_up, GoalMarker, Highlights, SceneView, ViewMode};
use crate::io::gltf::GltfAsset;
use crate::io::RigFile;
use crate::kinematics::forward_kinematics_frames;

/// Radius of a goal sphere in a 720-pixel-high screenshot.
const HANDLE_PIXELS: f32 = 9.0;
/// Smallest joint marker radius in a 720-pixel-high screenshot.
const MIN_MARKER_PIXELS: f32 = 3.0;

/// What to draw: a rig from a glTF asset, posed, with its goals.
#[derive(Clone, Copy, Debug)]
pub struct RigShot<'a> {
    /// The rig.
    pub rig_file: &'a RigFile,
    /// Its meshes, as the `gltf` crate reads them (`None`: the skeleton alone).
    pub asset: Option<&'a GltfAsset>,
    /// The pose, in the rig's DOF layout.
    pub q: &'a [f64],
    /// Goal handles to draw.
    pub goals: &'a [GoalMarker],
    /// A joint drawn highlighted with its axis and limits.
    pub selected: Option<usize>,
    /// The up axis (`None`: guessed from the rig).
    pub up: Option<Up>,
    /// What to draw of a rig with a mesh.
    pub view: ViewMode,
    /// Also draw the collision geometry, translucent.
    pub collision: bool,
    pub width: u32,
    pub height: u32,
}

/// A rendered image and what is worth saying about it.
#[derive(Debug)]
pub struct Shot {
    pub image: RgbaImage,
    /// The adapter that drew it, in words.
    pub adapter: String,
    /// Warnings (images left out, meshes that could not be read, CPU skinning).
    pub notes: Vec<String>,
}

/// Frames the rig (and its mesh) and renders it offscreen.
pub fn render_rig(req: &RigShot<'_>) -> Result<Shot> {
    let file = req.rig_file;
    let rig = &file.rig;
    anyhow::ensure!(
        !rig.is_empty(),
        "{}: the rig has no joints",
        file.path.display()
    );
    anyhow::ensure!(
        req.q.len() == rig.dof_count(),
        "{}: the pose has {} values for {} DOFs",
        file.path.display(),
        req.q.len(),
        rig.dof_count()
    );
    let (mut world, mut frames) = (Vec::new(), Vec::new());
    forward_kinematics_frames(rig, req.q, &mut world, &mut frames);
    // a file that says it is Z up (a URDF) is taken at its word
    let up = req.up.unwrap_or_else(|| {
        if file.z_up {
            Up::Z
        } else {
            guess_up(rig, &world, &frames)
        }
    });
    // The mesh (a file whose meshes cannot be read is still drawn as a skeleton).
    let mut notes = Vec::new();
    let model = match req.asset.map(MeshModel::from_asset).transpose() {
        Ok(Some(m)) if !m.is_empty() => {
            notes.extend(m.warnings.iter().cloned());
            Some(m)
        }
        Ok(_) => None,
        Err(e) => {
            notes.push(format!("{e}; drawing the skeleton only"));
            None
        }
    };
    let mut scene = SceneView::new();
    scene.options.up = up;
    scene.options.show_collision = req.collision;
    scene.options.view = if model.is_some() {
        req.view
    } else {
        ViewMode::Skeleton
    };
    let selection = Highlights {
        joint: req.selected,
        ..Highlights::default()
    };
    let mut mesh_box = None;
    if let Some(m) = &model {
        m.fill_palette(&world, &mut scene.skin_palette);
        mesh_box = m.bounds(&scene.skin_palette);
    }
    let fill = |scene: &mut SceneView| {
        scene.fill_from_rig(rig, &world, &frames, &selection, req.goals);
        if let (Some((lo, hi)), true) = (mesh_box, scene.options.view.shows_mesh()) {
            scene.include_box(lo, hi);
        }
    };
    fill(&mut scene);

    // Frame, then size the goal handles (and, for huge rigs, the markers) in pixels and frame
    // again with the final sizes.
    let (width, height) = (req.width, req.height);
    let aspect = width as f32 / height as f32;
    let mut camera = Camera::new(up);
    if let Some((lo, hi)) = scene.bounds {
        camera.frame_aspect(lo, hi, aspect);
        let px = camera.world_per_pixel(height as f32) * (height as f32 / 720.0).max(0.5);
        scene.options.handle_radius = Some(HANDLE_PIXELS * px);
        if scene.marker_radius < MIN_MARKER_PIXELS * px {
            scene.options.marker_scale = MIN_MARKER_PIXELS * px / scene.marker_radius.max(1e-9);
        }
        fill(&mut scene);
        if let Some((lo, hi)) = scene.bounds {
            camera.frame_aspect(lo, hi, aspect);
        }
    }
    let mut offscreen =
        OffscreenRenderer::new(AdapterPreference::Hardware).context("opening a GPU device")?;
    if model.is_some() && !offscreen.gpu_skinning() {
        notes.push(format!(
            "{} has no storage buffers in vertex shaders: the mesh is skinned on the CPU",
            describe_adapter(offscreen.adapter_info())
        ));
    }
    offscreen
        .set_model(model.as_ref())
        .context("uploading the mesh")?;
    let image = offscreen
        .render(&scene, &camera, width, height)
        .context("rendering")?;
    Ok(Shot {
        image,
        adapter: describe_adapter(offscreen.adapter_info()),
        notes,
    })
}
