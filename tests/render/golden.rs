//! Offscreen golden-image test of the default view of a small in-code rig, plus checks of the
//! offscreen path (resizing, MSAA, determinism).
//!
//! The reference `tests/golden/default_view.png` was rendered by Mesa llvmpipe (LLVM 15.0.6,
//! 256 bits; Mesa 22.3.6) through wgpu's Vulkan backend (lavapipe). The GL backend on the same
//! llvmpipe gives the same picture to within 1/255 on a few dozen pixels. Rewrite it with
//! `IK_UPDATE_GOLDEN=1 cargo test --release --test render golden`.
//!
//! Without any adapter this test fails (it does not skip): install
//! `mesa-vulkan-drivers libvulkan1` (lavapipe) or `libegl1 libgl1-mesa-dri` (llvmpipe).
#![cfg(feature = "gui")]

use std::path::{Path, PathBuf};

use glam::DVec3;
use ik_playground::kinematics::{
    forward_kinematics_frames, BallLimits, Joint, JointKind, Limits, Rig,
};
use ik_playground::render::{
    AdapterPreference, Axis, Camera, GoalMarker, Highlights, OffscreenRenderer, PickTarget,
    Renderer, SceneView, Up, ViewportTarget,
};
use image::RgbaImage;

const WIDTH: u32 = 400;
const HEIGHT: u32 = 300;
/// A pixel differs when any channel is off by more than this.
const CHANNEL_TOLERANCE: u8 = 8;
/// At most this fraction of the pixels may differ.
const MAX_DIFFERING: f64 = 0.005;

use crate::common::at;

/// A small y-up arm with every joint kind: free root, ball shoulder (swing-limited), pin
/// elbow (limited), prism slide, fixed tip; and a second branch off the root.
fn rig() -> Rig {
    Rig::new(vec![
        Joint::new("root", None, at(0.0, 0.15, 0.0), JointKind::Free),
        Joint::new(
            "shoulder",
            Some(0),
            at(0.0, 0.45, 0.0),
            JointKind::Ball {
                limits: BallLimits {
                    swing: Some(0.7),
                    twist: None,
                    twist_axis: DVec3::Y,
                },
            },
        ),
        Joint::new(
            "elbow",
            Some(1),
            at(0.0, 0.5, 0.0),
            JointKind::Revolute {
                axis: DVec3::Z,
                limits: Some(Limits::new(-2.2, 0.4).expect("ordered")),
            },
        ),
        Joint::new(
            "slide",
            Some(2),
            at(0.35, 0.0, 0.0),
            JointKind::Prismatic {
                axis: DVec3::X,
                limits: Some(Limits::new(0.0, 0.15).expect("ordered")),
            },
        ),
        Joint::new("tip", Some(3), at(0.15, 0.0, 0.0), JointKind::Fixed),
        Joint::new("side", Some(0), at(-0.3, 0.1, 0.1), JointKind::Fixed),
    ])
    .expect("valid rig")
}

/// The default view: the rig at a bent pose, the elbow selected, one reachable goal (its y
/// arrow hovered) and one unreachable goal, framed by the camera.
fn scene() -> (SceneView, Camera) {
    let rig = rig();
    let mut q = rig.rest_pose();
    // shoulder: a little swing; elbow bent.
    q[6..9].copy_from_slice(&[0.0, 0.0, -0.35]);
    q[9] = -0.9;
    let (mut world, mut frames) = (Vec::new(), Vec::new());
    forward_kinematics_frames(&rig, &q, &mut world, &mut frames);
    let tip = world[4].translation;
    let goals = [
        GoalMarker::new(4, tip + DVec3::new(0.05, 0.2, 0.1)),
        GoalMarker {
            unreachable: true,
            ..GoalMarker::new(5, DVec3::new(-0.7, 0.9, 0.2))
        },
    ];
    let selection = Highlights {
        joint: Some(2),
        hovered: Some(PickTarget::GoalAxis {
            goal: 0,
            axis: Axis::Y,
        }),
        active: None,
        chain: None,
    };
    let mut scene = SceneView::new();
    scene.fill_from_rig(&rig, &world, &frames, &selection, &goals);
    let mut camera = Camera::new(Up::Y);
    let (lo, hi) = scene.bounds.expect("non-empty scene");
    camera.frame_aspect(lo, hi, WIDTH as f32 / HEIGHT as f32);
    (scene, camera)
}

fn offscreen() -> OffscreenRenderer {
    OffscreenRenderer::new(AdapterPreference::Software).unwrap_or_else(|e| {
        panic!("rendering tests need a wgpu adapter (a software one is enough): {e}")
    })
}

fn golden_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/default_view.png")
}

/// What differs between two images of the same size.
#[derive(Debug, PartialEq, Eq)]
struct Difference {
    /// Pixels with a channel off by more than [`CHANNEL_TOLERANCE`].
    beyond_tolerance: usize,
    /// Pixels that differ at all.
    any: usize,
    /// Largest channel difference.
    worst: u8,
}

fn compare(a: &RgbaImage, b: &RgbaImage) -> Difference {
    let mut diff = Difference {
        beyond_tolerance: 0,
        any: 0,
        worst: 0,
    };
    for (pa, pb) in a.pixels().zip(b.pixels()) {
        let d =
            pa.0.iter()
                .zip(pb.0.iter())
                .map(|(x, y)| x.abs_diff(*y))
                .max()
                .unwrap_or(0);
        diff.worst = diff.worst.max(d);
        diff.any += usize::from(d > 0);
        diff.beyond_tolerance += usize::from(d > CHANNEL_TOLERANCE);
    }
    diff
}

#[test]
fn default_view_matches_golden() {
    let (scene, camera) = scene();
    let mut r = offscreen();
    let info = r.adapter_info().clone();
    let image = r.render(&scene, &camera, WIDTH, HEIGHT).expect("renders");
    let path = golden_path();
    if std::env::var_os("IK_UPDATE_GOLDEN").is_some_and(|v| v == "1") {
        image.save(&path).expect("golden written");
        eprintln!(
            "wrote {} with {} ({:?})",
            path.display(),
            info.name,
            info.backend
        );
        return;
    }
    let golden = image::open(&path)
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e} (create it with IK_UPDATE_GOLDEN=1)",
                path.display()
            )
        })
        .to_rgba8();
    assert_eq!(golden.dimensions(), image.dimensions(), "golden size");
    let diff = compare(&golden, &image);
    let allowed = (MAX_DIFFERING * f64::from(WIDTH * HEIGHT)) as usize;
    if diff.beyond_tolerance > allowed {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("default_view.actual.png");
        image.save(&out).expect("actual image written");
        panic!(
            "{} pixels differ by more than {CHANNEL_TOLERANCE}/255 (allowed {allowed}; {diff:?}) \
             on {} ({:?}); actual image at {}",
            diff.beyond_tolerance,
            info.name,
            info.backend,
            out.display()
        );
    }
    eprintln!("golden: {diff:?} on {} ({:?})", info.name, info.backend);
}

#[test]
fn renders_are_deterministic_and_resizable() {
    let (scene, camera) = scene();
    let mut r = offscreen();
    let a = r.render(&scene, &camera, WIDTH, HEIGHT).expect("renders");
    let small = r
        .render(&scene, &camera, 123, 77)
        .expect("renders at an odd size");
    assert_eq!(small.dimensions(), (123, 77));
    let b = r
        .render(&scene, &camera, WIDTH, HEIGHT)
        .expect("renders again");
    assert_eq!(compare(&a, &b).any, 0, "same scene, same pixels");
    // Opaque everywhere, and not one flat colour.
    assert!(a.pixels().all(|p| p.0[3] == 255));
    let first = a.get_pixel(0, 0);
    assert!(a.pixels().filter(|p| *p != first).count() > 1000);
    assert!(r.render(&scene, &camera, 0, 10).is_err());
}

#[test]
fn msaa_target_renders_without_errors() {
    let (scene, camera) = scene();
    let r = offscreen();
    let gpu = r.gpu();
    let scope = gpu.device.push_error_scope(wgpu::ErrorFilter::Validation);
    let mut renderer = Renderer::with_samples(&gpu.device, ViewportTarget::COLOUR_FORMAT, 4);
    let mut target = ViewportTarget::new(&gpu.device, [64, 48], 4);
    assert!(target.resize(&gpu.device, [96, 64]));
    assert!(!target.resize(&gpu.device, [96, 64]));
    renderer.prepare(&gpu.device, &gpu.queue, &scene, &camera, target.size());
    let mut encoder = gpu
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
    renderer.render_to_target(&mut encoder, &target);
    gpu.queue.submit([encoder.finish()]);
    let error = pollster::block_on(scope.pop());
    assert!(error.is_none(), "{error:?}");
    let image =
        ik_playground::render::offscreen::read_texture(&gpu.device, &gpu.queue, target.texture())
            .expect("reads back");
    assert_eq!(image.dimensions(), (96, 64));
}
