//! The wgpu renderer: camera, scene description, pipelines, offscreen target and readback,
//! and CPU picking. Used by the app, the `screenshot` subcommand and the golden-image tests.
//!
//! This module knows wgpu and nothing of egui: the app renders into a [`ViewportTarget`] and
//! shows its colour texture as an egui image.
//!
//! # How a frame flows
//!
//! 1. Fill a [`SceneView`] from the rig (plain data; its `Vec`s keep their capacity):
//!    [`SceneView::fill_from_rig`] with the world transforms, the joint frames, a
//!    [`Highlights`] and the [`GoalMarker`]s.
//! 2. [`Renderer::prepare`] uploads it with the [`Camera`]'s matrices.
//! 3. [`Renderer::render_to_target`] (or [`Renderer::render`] inside your own pass) draws it.
//! 4. [`pick`] answers "what is under the pointer" from the same `SceneView`, on the CPU.
//!
//! A file's meshes: build a [`MeshModel`] once per file, upload it with
//! [`Renderer::set_model`] (a renderer made by [`Renderer::for_adapter`] skins them), and each
//! frame fill [`SceneView::skin_palette`] with [`MeshModel::fill_palette`] from the same world
//! transforms; [`SceneOptions::view`] says whether the mesh, the skeleton or both are drawn.
//!
//! ```no_run
//! use ik_playground::kinematics::{forward_kinematics_frames, Rig};
//! use ik_playground::render::{Camera, Renderer, SceneView, Highlights, ViewportTarget};
//!
//! fn setup(device: &wgpu::Device) -> (Renderer, ViewportTarget) {
//!     // Once: pipelines for the viewport's format, and the viewport's own textures.
//!     let renderer = Renderer::new(device, ViewportTarget::COLOUR_FORMAT);
//!     let target = ViewportTarget::new(device, [800, 600], 1);
//!     (renderer, target)
//! }
//!
//! #[allow(clippy::too_many_arguments)]
//! fn frame(
//!     device: &wgpu::Device,
//!     queue: &wgpu::Queue,
//!     renderer: &mut Renderer,
//!     target: &mut ViewportTarget,
//!     scene: &mut SceneView,
//!     camera: &Camera,
//!     rig: &Rig,
//!     q: &[f64],
//!     viewport_px: [u32; 2],
//! ) {
//!     let (mut world, mut frames) = (Vec::new(), Vec::new()); // keep these across frames
//!     forward_kinematics_frames(rig, q, &mut world, &mut frames);
//!     scene.fill_from_rig(rig, &world, &frames, &Highlights::default(), &[]);
//!     if target.resize(device, viewport_px) {
//!         // New textures: register target.colour_view() with egui again.
//!     }
//!     renderer.prepare(device, queue, scene, camera, target.size());
//!     let mut encoder = device.create_command_encoder(&Default::default());
//!     renderer.render_to_target(&mut encoder, target);
//!     queue.submit([encoder.finish()]);
//! }
//! ```
//!
//! # Conventions
//!
//! The GPU side is f32; kinematics is f64 and is converted while the scene is built. Colours
//! in the scene are sRGB bytes with straight alpha ([`Srgba`]); shading happens in linear
//! light and the shader encodes to sRGB itself when the target format is not an `*Srgb` one.
//! World units are the rig's; "pixels" are whatever unit the viewport size is given in.
//!
//! # Palette
//!
//! Joints are coloured by kind (see [`palette`]): pin (revolute) amber, drawn as a short
//! cylinder along its axis; ball cyan sphere; prism (prismatic) violet box along its axis;
//! fixed small grey sphere; free green sphere. Bones are ivory octahedra. Goals are yellow
//! spheres with red/green/blue axis arrows (x/y/z), red when unreachable, linked to their
//! effector by a dashed line; the effector gets a ring of the goal's colour.

mod camera;
mod mesh;
pub mod model;
pub mod offscreen;
mod pick;
mod pipelines;
mod renderer;
pub mod rig_image;
mod scene;
mod skin_gpu;

pub use camera::{Camera, Ray, Up};
pub use mesh::MeshKind;
pub use model::MeshModel;
pub use offscreen::{render_offscreen, AdapterPreference, HeadlessGpu, OffscreenRenderer};
pub use pick::{pick, Hit};
pub use renderer::{gpu_skinning_supported, FrameUniforms, Renderer, ViewportTarget, DEPTH_FORMAT};
pub use scene::{
    guess_up, palette, Axis, GoalMarker, Highlights, LineInstance, MeshInstance, PickShape,
    PickTarget, Pickable, SceneOptions, SceneView, Srgba, TriVertex, ViewMode, FLAG_GRID_FADE,
    FLAG_OVERLAY, FLAG_UNLIT,
};
pub use skin_gpu::{MaterialUniform, SkinPath};

/// `shaders/common.wgsl`: the `Frame` uniforms, depth layering and colour encoding, prepended
/// to every shader (WGSL has no includes).
pub const COMMON_WGSL: &str = include_str!("../../shaders/common.wgsl");
pub(crate) const BACKGROUND_WGSL: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/background.wgsl")
);
pub(crate) const MESH_WGSL: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/mesh.wgsl")
);
pub(crate) const LINE_WGSL: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/line.wgsl")
);

pub(crate) const SKIN_WGSL: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/skin.wgsl")
);

/// WGSL sources of the renderer as compiled — `shaders/common.wgsl` followed by the file —
/// (file name, source).
pub const SHADERS: &[(&str, &str)] = &[
    ("background.wgsl", BACKGROUND_WGSL),
    ("mesh.wgsl", MESH_WGSL),
    ("line.wgsl", LINE_WGSL),
    ("skin.wgsl", SKIN_WGSL),
];

/// Errors of the renderer's headless paths (device creation, offscreen rendering, readback).
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No adapter could be found on any enabled backend.
    #[error(
        "no graphics adapter found (backends: {backends}); install a software renderer, e.g. \
         `apt-get install -y mesa-vulkan-drivers libvulkan1` (Vulkan, lavapipe) or \
         `apt-get install -y libegl1 libgl1-mesa-dri` (OpenGL, llvmpipe), or pick a backend \
         with WGPU_BACKEND=vulkan|gl"
    )]
    NoAdapter {
        /// The backends that were searched.
        backends: String,
    },
    /// The adapter refused to create a device.
    #[error("could not create a device on {adapter}: {source}")]
    RequestDevice {
        /// Name and backend of the adapter.
        adapter: String,
        /// wgpu's reason.
        #[source]
        source: wgpu::RequestDeviceError,
    },
    /// Width or height is zero or larger than the device allows.
    #[error("image size {width}x{height} is out of range (1..={max} per side)")]
    BadSize {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// Largest side the device supports.
        max: u32,
    },
    /// wgpu reported a validation or out-of-memory error.
    #[error("GPU error: {0}")]
    Gpu(String),
    /// Reading the rendered image back failed.
    #[error("reading the image back failed: {0}")]
    Readback(String),
}
