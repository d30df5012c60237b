//! A golden image per model of `../shared/gltf` (the corpus beside the project, read in place):
//! `ik-playground screenshot MODEL` — the skinned mesh at the file's rest pose with the skeleton
//! drawn through it (x-ray) — compared with `tests/golden/models/NAME.png`, plus CesiumMan posed
//! by IK (its hands on goals, mesh view): the deformation as the GPU skins it; and the CPU
//! skinning fallback draws the same pictures as the GPU path.
//!
//! Each reference was looked at before it was committed. They were rendered by Mesa llvmpipe
//! (LLVM 15.0.6, 256 bits; Mesa 22.3.6) through wgpu's Vulkan backend (lavapipe); rewrite them
//! with `IK_UPDATE_GOLDEN=1 cargo test --release --test render models` (and look at them).
//!
//! Without any adapter this test fails (it does not skip): install `mesa-vulkan-drivers
//! libvulkan1` (lavapipe) or `libegl1 libgl1-mesa-dri` (llvmpipe).
#![cfg(feature = "gui")]

use std::path::{Path, PathBuf};
use std::process::Command;

use image::RgbaImage;

const SIZE: &str = "320x240";
/// A pixel differs when any channel is off by more than this.
const CHANNEL_TOLERANCE: u8 = 8;
/// At most this fraction of the pixels may differ.
const MAX_DIFFERING: f64 = 0.005;

/// (golden name, file under ../shared/gltf, extra screenshot arguments)
const SHOTS: &[(&str, &str, &[&str])] = &[
    (
        "AnimatedMorphCube",
        "AnimatedMorphCube/AnimatedMorphCube.glb",
        &[],
    ),
    ("CesiumMan", "CesiumMan/CesiumMan.glb", &[]),
    (
        "CesiumMan-posed",
        "CesiumMan/CesiumMan.glb",
        &[
            "--view",
            "mesh",
            "--goal",
            "Skeleton_arm_joint_L__2_=0.25,1.2,0.3",
            "--goal",
            "Skeleton_arm_joint_R__3_=-0.2,0.9,0.35",
        ],
    ),
    ("Cryptovoxels_VRM", "Cryptovoxels_VRM/cryptovoxels.vrm", &[]),
    ("Fox", "Fox/Fox.glb", &[]),
    (
        "InterpolationTest",
        "InterpolationTest/InterpolationTest.glb",
        &[],
    ),
    (
        "NegativeScaleTest",
        "NegativeScaleTest/NegativeScaleTest.glb",
        &["--view", "mesh"],
    ),
    (
        "RecursiveSkeletons",
        "RecursiveSkeletons/RecursiveSkeletons.glb",
        &[],
    ),
    ("RiggedFigure", "RiggedFigure/RiggedFigure.glb", &[]),
    ("RiggedSimple", "RiggedSimple/RiggedSimple.glb", &[]),
    (
        "RobotExpressive",
        "RobotExpressive/RobotExpressive.glb",
        &[],
    ),
    (
        "RobotExpressive_raylib",
        "RobotExpressive_raylib/robot.glb",
        &[],
    ),
    ("SimpleSkin", "SimpleSkin/SimpleSkin.gltf", &[]),
    (
        "SimpleSparseAccessor",
        "SimpleSparseAccessor/SimpleSparseAccessor.gltf",
        &[],
    ),
];

fn beyond_tolerance(a: &RgbaImage, b: &RgbaImage) -> usize {
    a.pixels()
        .zip(b.pixels())
        .filter(|(pa, pb)| {
            pa.0.iter()
                .zip(pb.0.iter())
                .any(|(x, y)| x.abs_diff(*y) > CHANNEL_TOLERANCE)
        })
        .count()
}

/// (golden name, URDF under ../shared/urdf/example-robot-data/robots, extra screenshot
/// arguments): each robot of the shared set at its rest pose (x-ray: visual meshes with the
/// joints drawn through), and the Panda with its collision primitives drawn translucent.
const ROBOT_SHOTS: &[(&str, &str, &[&str])] = &[
    ("panda", "panda_description/urdf/panda.urdf", &[]),
    (
        "panda-collision",
        "panda_description/urdf/panda.urdf",
        &["--collision"],
    ),
    ("solo12", "solo_description/robots/solo12.urdf", &[]),
    ("talos_full_v2", "talos_data/robots/talos_full_v2.urdf", &[]),
    ("so101", "so_arm_description/urdf/so101.urdf", &[]),
    (
        "double_pendulum",
        "double_pendulum_description/urdf/double_pendulum.urdf",
        &[],
    ),
];

#[test]
fn every_corpus_model_matches_its_golden_image() {
    match_goldens("gltf", SHOTS, 13);
}

#[test]
fn every_shared_robot_matches_its_golden_image() {
    match_goldens("urdf/example-robot-data/robots", ROBOT_SHOTS, 5);
}

/// Screenshots each of `shots` (files under `../shared/CORPUS`, `models` of them in all) and
/// compares it with its golden image (or, with `IK_UPDATE_GOLDEN=1`, writes that image).
fn match_goldens(corpus: &str, shots: &[(&str, &str, &[&str])], models: usize) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let Some(corpus) = crate::common::shared_or_skip(corpus) else {
        return;
    };
    let golden_dir = root.join("tests/golden/models");
    let out_dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("models");
    std::fs::create_dir_all(&out_dir).expect("output dir");
    let update = std::env::var_os("IK_UPDATE_GOLDEN").is_some_and(|v| v == "1");
    let mut files: Vec<PathBuf> = shots.iter().map(|s| corpus.join(s.1)).collect();
    files.sort();
    files.dedup();
    assert_eq!(files.len(), models, "one shot (at least) per model");
    let mut failures = Vec::new();
    for &(name, file, extra) in shots {
        let out = out_dir.join(format!("{name}.png"));
        let result = Command::new(env!("CARGO_BIN_EXE_ik-playground"))
            .arg("screenshot")
            .arg(corpus.join(file))
            .arg("--out")
            .arg(&out)
            .args(["--size", SIZE])
            .args(extra)
            .output()
            .expect("runs");
        assert!(
            result.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&result.stderr)
        );
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert!(
            !stderr.contains("skinned on the CPU"),
            "{name}: the GPU skinning path must be the one tested here: {stderr}"
        );
        let image = image::open(&out).expect("screenshot readable").to_rgba8();
        let golden_path = golden_dir.join(format!("{name}.png"));
        if update {
            std::fs::create_dir_all(&golden_dir).expect("golden dir");
            image.save(&golden_path).expect("golden written");
            continue;
        }
        let golden = image::open(&golden_path)
            .unwrap_or_else(|e| {
                panic!(
                    "{}: {e} (create it with IK_UPDATE_GOLDEN=1)",
                    golden_path.display()
                )
            })
            .to_rgba8();
        assert_eq!(golden.dimensions(), image.dimensions(), "{name}");
        let bad = beyond_tolerance(&golden, &image);
        let allowed = (MAX_DIFFERING * f64::from(image.width() * image.height())) as usize;
        if bad > allowed {
            failures.push(format!(
                "{name}: {bad} pixels differ by more than {CHANNEL_TOLERANCE}/255 (allowed \
                 {allowed}); actual image at {}",
                out.display()
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The two skinning paths draw the same picture: the vertex shader blending the palette, and the
/// CPU fallback (for devices without storage buffers in the vertex stage) blending it in Rust and
/// uploading the vertices — CesiumMan posed by IK (textured, skinned) and NegativeScaleTest
/// (mirrored nodes: the winding the determinant gives decides what is culled).
#[test]
fn gpu_and_cpu_skinning_draw_the_same_picture() {
    use ik_playground::ik::{self, Goal, Problem, SolveOptions};
    use ik_playground::io::load_gltf;
    use ik_playground::kinematics::forward_kinematics_frames;
    use ik_playground::render::{
        AdapterPreference, Camera, Highlights, MeshModel, OffscreenRenderer, SceneView, SkinPath,
        Up, ViewMode,
    };
    let Some(corpus) = crate::common::shared_or_skip("gltf") else {
        return;
    };
    let mut gpu = OffscreenRenderer::with_skin_path(AdapterPreference::Software, SkinPath::Gpu)
        .unwrap_or_else(|e| panic!("rendering tests need a wgpu adapter: {e}"));
    let mut cpu = OffscreenRenderer::with_skin_path(AdapterPreference::Software, SkinPath::Cpu)
        .unwrap_or_else(|e| panic!("rendering tests need a wgpu adapter: {e}"));
    assert!(
        gpu.gpu_skinning(),
        "the test adapter must run the skinning shader"
    );
    assert!(!cpu.gpu_skinning());
    /// (file, position goals: joint and point)
    type Case = (&'static str, &'static [(&'static str, [f64; 3])]);
    let cases: [Case; 2] = [
        (
            "CesiumMan/CesiumMan.glb",
            &[
                ("Skeleton_arm_joint_L__2_", [0.25, 1.2, 0.3]),
                ("Skeleton_arm_joint_R__3_", [-0.2, 0.9, 0.35]),
            ],
        ),
        ("NegativeScaleTest/NegativeScaleTest.glb", &[]),
    ];
    for (file, goals) in cases {
        let asset = load_gltf(&corpus.join(file)).unwrap_or_else(|e| panic!("{e}"));
        let rig = &asset.rig_file.rig;
        let mut q = rig.rest_pose();
        if !goals.is_empty() {
            let goals: Vec<Goal> = goals
                .iter()
                .map(|(n, p)| Goal::position(rig.find(n).expect("joint"), (*p).into()))
                .collect();
            let mut solver = ik::Method::Lm.solver();
            ik::solve(
                solver.as_mut(),
                &Problem::new(rig, &goals),
                &mut q,
                &SolveOptions::default(),
            )
            .expect("solves");
        }
        let (mut world, mut frames) = (Vec::new(), Vec::new());
        forward_kinematics_frames(rig, &q, &mut world, &mut frames);
        let model = MeshModel::from_asset(&asset).expect("meshes");
        let mut scene = SceneView::new();
        scene.options.view = ViewMode::Mesh;
        scene.fill_from_rig(rig, &world, &frames, &Highlights::default(), &[]);
        model.fill_palette(&world, &mut scene.skin_palette);
        let (lo, hi) = model.bounds(&scene.skin_palette).expect("a mesh");
        scene.include_box(lo, hi);
        let mut camera = Camera::new(Up::Y);
        camera.frame_aspect(lo, hi, 4.0 / 3.0);
        gpu.set_model(Some(&model)).expect("upload");
        cpu.set_model(Some(&model)).expect("upload");
        let a = gpu.render(&scene, &camera, 320, 240).expect("renders");
        let b = cpu.render(&scene, &camera, 320, 240).expect("renders");
        let bad = beyond_tolerance(&a, &b);
        // and the mesh is there at all: many pixels differ from the background-only picture
        let mut empty = scene.clone();
        empty.skin_palette.clear();
        let c = gpu.render(&empty, &camera, 320, 240).expect("renders");
        let covered = beyond_tolerance(&a, &c);
        eprintln!("{file}: mesh covers {covered} pixels; GPU vs CPU skinning: {bad} differ");
        assert!(
            covered > 2_000,
            "{file}: the mesh covers only {covered} pixels"
        );
        assert!(
            bad <= 40,
            "{file}: {bad} pixels differ between GPU and CPU skinning"
        );
    }
}
