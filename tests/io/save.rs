//! Saving posed rigs: save → reload gives the same rig (names, kinds, limits, rest transforms)
//! in the same pose (same world transforms), as .glb and .gltf, for the built-in rigs and every
//! model of ../shared/gltf (read in place, never copied); the rest of the file (meshes, skins,
//! materials, animations) survives; the source is never overwritten; writes are atomic.

use std::path::{Path, PathBuf};

use glam::DVec3;
use ik_playground::io::files::{FileRef, Folders};
use ik_playground::io::gltf::save::{pose_json, save_posed};
use ik_playground::io::load_gltf;
use ik_playground::io::{builtin, load_rig, load_rig_from_slice};
use ik_playground::kinematics::{JointKind, Rig};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

/// A random pose inside the limits (balls within π/2 of rest, prisms within ±0.2 when free).
fn random_pose(rig: &Rig, rng: &mut SmallRng) -> Vec<f64> {
    let mut q = rig.rest_pose();
    for (i, j) in rig.joints().iter().enumerate() {
        let r = rig.dof_range(i);
        match &j.kind {
            JointKind::Fixed => {}
            JointKind::Revolute { limits, .. } | JointKind::Prismatic { limits, .. } => {
                q[r.start] = match limits {
                    Some(l) => rng.random_range(l.lo..=l.hi),
                    None => rng.random_range(-0.2..0.2),
                }
            }
            JointKind::Ball { .. } | JointKind::Free => {
                for v in &mut q[r] {
                    *v = rng.random_range(-0.5..0.5);
                }
            }
            // derived from its leader
            JointKind::Mimic { .. } => {}
        }
    }
    ik_playground::ik::limits::project(rig, &mut q);
    q
}

/// Equal kinds; an unlimited ball's twist axis (re-derived from the bone on load) to 1e-12.
fn same_kind(a: &JointKind, b: &JointKind) -> bool {
    match (a, b) {
        (JointKind::Ball { limits: la }, JointKind::Ball { limits: lb }) => {
            la.swing == lb.swing
                && la.twist == lb.twist
                && (la.twist_axis - lb.twist_axis).length() <= 1e-12
        }
        _ => a == b,
    }
}

use crate::common::world;

/// Saves `rig` (loaded from `bytes`) posed at a random pose into `dir` as .glb and .gltf and
/// checks the reload.
fn round_trip(bytes: &[u8], base: Option<&Path>, label: &str, dir: &Path, seed: u64) {
    let folders = base.map(|b| Folders::new(b, &[]));
    let base = folders.as_ref();
    let loaded = load_rig_from_slice(bytes, base, label).expect("the source loads");
    let rig = &loaded.rig;
    let mut rng = SmallRng::seed_from_u64(seed);
    let q = random_pose(rig, &mut rng);
    let want = world(rig, &q);
    let scale = want
        .iter()
        .map(|w| w.translation.length())
        .fold(1.0f64, f64::max);
    for ext in ["glb", "gltf"] {
        let stem = label.replace(['/', '.'], "_");
        let out = dir.join(format!("{stem}.{ext}"));
        save_posed(bytes, base, label, rig, &q, &out, &loaded.inputs)
            .unwrap_or_else(|e| panic!("{label} → .{ext}: {e}"));
        let back = load_rig(&out).unwrap_or_else(|e| panic!("{label} .{ext} reload: {e}"));
        assert_eq!(back.rig.len(), rig.len(), "{label} .{ext}: joint count");
        for (a, b) in rig.joints().iter().zip(back.rig.joints()) {
            assert_eq!(a.name, b.name, "{label} .{ext}");
            assert_eq!(a.parent, b.parent, "{label} .{ext}: parent of {}", a.name);
            assert!(
                same_kind(&a.kind, &b.kind),
                "{label} .{ext}: kind of {}: {:?} vs {:?}",
                a.name,
                a.kind,
                b.kind
            );
            let dt = (a.rest.translation - b.rest.translation).length();
            let dr = a.rest.rotation.dot(b.rest.rotation).abs();
            assert!(
                dt <= 1e-9 * scale && dr >= 1.0 - 1e-12,
                "{label} .{ext}: rest of {}",
                a.name
            );
        }
        // a rig without DOFs (only fixed nodes) has no pose to write
        let pose = match back.pose.clone() {
            Some(p) => p,
            None if rig.dof_count() == 0 => Vec::new(),
            None => panic!("{label} .{ext}: no pose read back"),
        };
        let got = world(&back.rig, &pose);
        for (k, (a, b)) in want.iter().zip(&got).enumerate() {
            let d = (a.translation - b.translation).length();
            let m = (a.matrix3 - b.matrix3)
                .abs()
                .to_cols_array()
                .iter()
                .fold(0.0f64, |x, &y| x.max(y));
            assert!(
                d <= 1e-9 * scale && m <= 1e-9,
                "{label} .{ext}: joint {k} ({}) moved by {d} / {m}",
                rig.joint(k).name
            );
        }
        // values per DOF too (rotation vectors are unique below π)
        for (i, (a, b)) in q.iter().zip(&pose).enumerate() {
            assert!((a - b).abs() <= 1e-9, "{label} .{ext}: dof {i}: {a} vs {b}");
        }
    }
}

#[test]
fn built_in_rigs_round_trip_posed() {
    let dir = tempfile::tempdir().expect("temp dir");
    for (k, b) in builtin::BUILTINS.iter().enumerate() {
        round_trip(b.gltf.as_bytes(), None, b.name, dir.path(), k as u64);
    }
}

fn shared_models() -> Option<Vec<PathBuf>> {
    let root = crate::common::shared_or_skip("gltf")?;
    let mut out = Vec::new();
    for d in std::fs::read_dir(root).ok()?.flatten() {
        if !d.path().is_dir() {
            continue;
        }
        for f in std::fs::read_dir(d.path()).ok()?.flatten() {
            let p = f.path();
            let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
            if ["gltf", "glb", "vrm"].contains(&ext) {
                out.push(p);
            }
        }
    }
    out.sort();
    Some(out)
}

/// Every model of ../shared/gltf (read in place): the saved file passes the gltf crate's
/// validation with the same meshes, skins, materials and animations, and round-trips posed.
#[test]
fn every_shared_model_round_trips_posed_with_its_content() {
    let Some(models) = shared_models() else {
        return;
    };
    assert!(models.len() >= 13, "{} models", models.len());
    let dir = tempfile::tempdir().expect("temp dir");
    for (k, path) in models.iter().enumerate() {
        let bytes = std::fs::read(path).expect("reads");
        let base = path.parent();
        let label = path.display().to_string();
        round_trip(&bytes, base, &label, dir.path(), 100 + k as u64);
        let src = load_gltf(path).unwrap_or_else(|e| panic!("{e}"));
        let loaded = load_rig(path).expect("loads");
        let q = loaded.rig.rest_pose();
        let out = dir.path().join(format!("content{k}.glb"));
        save_posed(
            &bytes,
            loaded.folders.as_ref(),
            &label,
            &loaded.rig,
            &q,
            &out,
            &loaded.inputs,
        )
        .unwrap_or_else(|e| panic!("{label}: {e}"));
        let saved = load_gltf(&out).unwrap_or_else(|e| panic!("{label} saved: {e}"));
        let (a, b) = (&src.document, &saved.document);
        assert_eq!(a.meshes().count(), b.meshes().count(), "{label}: meshes");
        assert_eq!(a.skins().count(), b.skins().count(), "{label}: skins");
        assert_eq!(
            a.materials().count(),
            b.materials().count(),
            "{label}: materials"
        );
        assert_eq!(
            a.animations().count(),
            b.animations().count(),
            "{label}: animations"
        );
        assert_eq!(a.images().count(), b.images().count(), "{label}: images");
        // the vertex data is the same bytes
        for (ma, mb) in a.meshes().zip(b.meshes()) {
            for (pa, pb) in ma.primitives().zip(mb.primitives()) {
                let ra = pa.reader(|buf| src.buffers.get(buf.index()).map(|v| v.as_slice()));
                let rb = pb.reader(|buf| saved.buffers.get(buf.index()).map(|v| v.as_slice()));
                let (Some(xa), Some(xb)) = (ra.read_positions(), rb.read_positions()) else {
                    continue;
                };
                assert!(xa.eq(xb), "{label}: positions differ");
            }
        }
    }
}

#[test]
fn the_source_is_never_overwritten_and_a_failed_write_leaves_files_intact() {
    let dir = tempfile::tempdir().expect("temp dir");
    let b = builtin::builtin("arm7").expect("arm7");
    let src = dir.path().join("arm7.gltf");
    std::fs::write(&src, b.gltf).expect("writes");
    let loaded = load_rig(&src).expect("loads");
    let q = vec![0.3; loaded.rig.dof_count()];
    let err = save_posed(
        b.gltf.as_bytes(),
        loaded.folders.as_ref(),
        "arm7.gltf",
        &loaded.rig,
        &q,
        &src,
        &loaded.inputs,
    )
    .expect_err("the source is not overwritten");
    assert!(
        err.to_string().contains("the file the rig came from"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&src).expect("reads"), b.gltf);
    // a write that fails halfway (as if killed) leaves the old file and no temporary
    let out = dir.path().join("out.glb");
    std::fs::write(&out, b"old contents").expect("writes");
    let mut outputs = ik_playground::io::files::Outputs::new(FileRef::of(&src));
    outputs.add(&out).expect("a regular file");
    let mut failing: Vec<Box<ik_playground::io::files::Writer<'_>>> =
        vec![Box::new(|w: &mut dyn std::io::Write| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("killed"))
        })];
    let r = outputs.write_with(&mut failing);
    assert!(r.is_err());
    assert_eq!(std::fs::read(&out).expect("reads"), b"old contents");
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .expect("lists")
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    // unknown extensions are refused
    let err = save_posed(
        b.gltf.as_bytes(),
        None,
        "arm7",
        &loaded.rig,
        &q,
        &dir.path().join("x.obj"),
        &[],
    )
    .expect_err("no .obj");
    assert!(err.to_string().contains(".glb"), "{err}");
}

#[test]
fn the_pose_exports_as_json() {
    let b = builtin::builtin("lecture4").expect("lecture4");
    let rf = load_rig_from_slice(b.gltf.as_bytes(), None, "lecture4").expect("loads");
    let q: Vec<f64> = (0..rf.rig.dof_count()).map(|i| 0.1 * i as f64).collect();
    let v = pose_json(&rf.rig, &q, "lecture4");
    assert_eq!(v["format"], "ik-playground-pose/1");
    assert_eq!(v["dofs"].as_array().map(Vec::len), Some(rf.rig.dof_count()));
    let back: Vec<f64> = v["q"]
        .as_array()
        .expect("q")
        .iter()
        .filter_map(serde_json::Value::as_f64)
        .collect();
    assert_eq!(back, q);
    let _ = DVec3::ZERO;
}

/// A gripper whose second finger mimics the first (sibling branch) and whose wrist mimics the
/// elbow (its parent), in `extras.ik.mimic`.
const MIMIC_GRIPPER: &str = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[
  {"name":"elbow","children":[1],"extras":{"ik":{"joint":"revolute","axis":[0,0,1],"limits":[-2,2]}}},
  {"name":"wrist","translation":[0.5,0,0],"children":[2,3],"extras":{"ik":{"joint":"revolute","axis":[0,0,1],
    "limits":[-1,1],"mimic":{"joint":"elbow","multiplier":-0.5,"offset":0.25}}}},
  {"name":"finger1","translation":[0.1,0.02,0],"extras":{"ik":{"joint":"prismatic","axis":[0,1,0],"limits":[0,0.04]}}},
  {"name":"finger2","translation":[0.1,-0.02,0],"children":[4],"extras":{"ik":{"joint":"prism","axis":[0,1,0],
    "mimic":{"joint":"finger1","multiplier":-1}}}},
  {"name":"pad","translation":[0.03,0,0]}]}"#;

#[test]
fn mimic_joints_round_trip_posed_and_export_in_the_pose_json() {
    use ik_playground::kinematics::{Mimic, Motion};
    let rf = load_rig_from_slice(MIMIC_GRIPPER.as_bytes(), None, "gripper").expect("loads");
    let rig = &rf.rig;
    assert_eq!(rig.dof_names(), ["elbow", "finger1"]);
    assert_eq!(
        rig.joint(3).kind,
        JointKind::Mimic {
            motion: Motion::Prismatic,
            axis: DVec3::Y,
            limits: None,
            mimic: Mimic {
                leader: 2,
                multiplier: -1.0,
                offset: 0.0
            }
        }
    );
    assert_eq!(rig.joint(1).kind.mimic().map(|m| m.leader), Some(0));
    let dir = tempfile::tempdir().expect("temp dir");
    for seed in 0..3 {
        round_trip(MIMIC_GRIPPER.as_bytes(), None, "gripper", dir.path(), seed);
    }
    // the pose JSON lists the followers with their derived values, never among the DOFs
    let q = [0.4, 0.03];
    let v = pose_json(rig, &q, "gripper");
    assert_eq!(v["dofs"], serde_json::json!(["elbow", "finger1"]));
    assert_eq!(v["q"], serde_json::json!(q));
    let joints = v["joints"].as_array().expect("joints");
    let names: Vec<&str> = joints.iter().filter_map(|j| j["name"].as_str()).collect();
    assert_eq!(names, ["elbow", "wrist", "finger1", "finger2"]);
    assert_eq!(joints[1]["kind"], "revolute");
    assert_eq!(joints[1]["q"], serde_json::json!([-0.5 * 0.4 + 0.25]));
    assert_eq!(
        joints[1]["mimic"],
        serde_json::json!({"joint": "elbow", "multiplier": -0.5, "offset": 0.25})
    );
    assert_eq!(joints[3]["kind"], "prismatic");
    assert_eq!(joints[3]["q"], serde_json::json!([-0.03]));
    assert_eq!(joints[3]["mimic"]["joint"], "finger1");
    assert!(joints[0].get("mimic").is_none());
}
