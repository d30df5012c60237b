//! `solve --rotation EFFECTOR=QX,QY,QZ,QW` on the built-in humanoid's left hand: targets made
//! from poses inside the joint limits (the hand's frame turned about 60°, 120° and 170° from
//! rest) are reached from rest, judged from the saved file's node transforms (composed here,
//! not by the project's FK); an orientation out of reach keeps the position and names the limit.

use glam::{DAffine3, DQuat, DVec3};
use ik_playground::ik::body::grab_point;
use ik_playground::ik::limits;
use ik_playground::io::load_rig;
use ik_playground::kinematics::forward_kinematics;
use serde_json::Value;

use crate::common::{run, text};
use crate::urdf::Rng;

fn humanoid() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/humanoid.gltf")
}

/// World transforms of the saved glTF's nodes by name, composed from their TRS (or matrix).
fn saved_world(gltf: &Value) -> std::collections::HashMap<String, DAffine3> {
    let nodes = gltf["nodes"].as_array().expect("nodes");
    let local = |n: &Value| {
        let f = |k: &str, d: &[f64]| -> Vec<f64> {
            n[k].as_array()
                .map(|a| a.iter().map(|x| x.as_f64().expect("number")).collect())
                .unwrap_or_else(|| d.to_vec())
        };
        if let Some(m) = n["matrix"].as_array() {
            let m: Vec<f64> = m.iter().map(|x| x.as_f64().expect("number")).collect();
            return DAffine3::from_mat4(glam::DMat4::from_cols_slice(&m));
        }
        let t = f("translation", &[0.0, 0.0, 0.0]);
        let r = f("rotation", &[0.0, 0.0, 0.0, 1.0]);
        let s = f("scale", &[1.0, 1.0, 1.0]);
        DAffine3::from_scale_rotation_translation(
            DVec3::from_slice(&s),
            DQuat::from_xyzw(r[0], r[1], r[2], r[3]),
            DVec3::from_slice(&t),
        )
    };
    let mut parent = vec![None; nodes.len()];
    for (i, n) in nodes.iter().enumerate() {
        for c in n["children"].as_array().into_iter().flatten() {
            parent[c.as_u64().expect("child") as usize] = Some(i);
        }
    }
    let mut out = std::collections::HashMap::new();
    for (i, n) in nodes.iter().enumerate() {
        let mut m = local(n);
        let mut p = parent[i];
        while let Some(k) = p {
            m = local(&nodes[k]) * m;
            p = parent[k];
        }
        if let Some(name) = n["name"].as_str() {
            out.insert(name.to_string(), m);
        }
    }
    out
}

/// The rotation of an affine map's linear part (columns normalised).
fn rotation(m: &DAffine3) -> DQuat {
    DQuat::from_mat3(&glam::DMat3::from_cols(
        m.matrix3.x_axis.normalize(),
        m.matrix3.y_axis.normalize(),
        m.matrix3.z_axis.normalize(),
    ))
}

#[test]
fn typed_rotations_of_60_120_and_170_degrees_are_reached_from_rest() {
    let path = humanoid();
    let rf = load_rig(&path).expect("loads");
    let rig = &rf.rig;
    let hand = rig.find("hand_l").expect("hand_l");
    let point = grab_point(rig, &rf.hints, hand);
    let chain: Vec<usize> = rig
        .path_to_root(hand)
        .into_iter()
        .filter(|&j| {
            let n = rig.joint(j).name.as_str();
            ["clavicle_l", "shoulder_l", "elbow_l", "wrist_l"].contains(&n)
        })
        .collect();
    let rest = rig.rest_pose();
    let mut world = Vec::new();
    forward_kinematics(rig, &rest, &mut world);
    let rest_rot = rotation(&world[hand]);
    let dir = tempfile::tempdir().expect("tempdir");
    let mut rng = Rng(0x0060_0120_0170);
    for want in [60.0f64, 120.0, 170.0] {
        // a pose inside the limits whose hand frame is turned about `want` degrees from rest
        let (target, turn) = (0..20_000)
            .find_map(|_| {
                let mut q = rest.clone();
                for &j in &chain {
                    for d in rig.dof_range(j) {
                        q[d] = (rng.unit() * 2.0 - 1.0) * 2.5;
                    }
                }
                limits::project(rig, &mut q);
                forward_kinematics(rig, &q, &mut world);
                let r = rotation(&world[hand]);
                let angle = r.angle_between(rest_rot).to_degrees();
                ((angle - want).abs() < 8.0)
                    .then(|| ((world[hand].transform_point3(point), r), angle))
            })
            .expect("a pose inside the limits with that turn");
        let (p, r) = target;
        let out = dir.path().join(format!("turn{want}.gltf"));
        let goal = format!("hand_l={},{},{}", p.x, p.y, p.z);
        let rot = format!("hand_l={},{},{},{}", r.x, r.y, r.z, r.w);
        let o = run(&[
            "solve",
            path.to_str().expect("utf-8"),
            "--goal",
            &goal,
            "--rotation",
            &rot,
            "--searches",
            "200",
            "--json",
            "--out",
            out.to_str().expect("utf-8"),
        ]);
        assert!(o.status.success(), "{}", text(&o.stderr));
        let report: Value = serde_json::from_slice(&o.stdout).expect("JSON");
        assert_eq!(report["reached"], true, "{want}° ({turn:.0}°): {report}");
        let saved: Value =
            serde_json::from_str(&std::fs::read_to_string(&out).expect("written")).expect("JSON");
        let w = saved_world(&saved)["hand_l"];
        let dp = (w.transform_point3(point) - p).length();
        let da = rotation(&w).angle_between(r);
        assert!(dp < 1e-4, "{want}°: the saved hand is {dp} m off");
        assert!(da < 1e-3, "{want}°: the saved hand is turned {da} rad off");
    }
}

/// An orientation no pose inside the limits gives with that position (the Panda's hand
/// pointed along +y in front of it; `../shared`, skipped when absent) keeps the position (to
/// 1 mm) and names the limit in the way; the saved file's hand is where the report says.
#[test]
fn an_orientation_out_of_reach_keeps_the_position_and_names_the_limit() {
    let panda =
        crate::common::shared("urdf/example-robot-data/robots/panda_description/urdf/panda.urdf");
    if !panda.is_file() {
        eprintln!("skipped: {} is absent", panda.display());
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out.gltf");
    let p = DVec3::new(0.5, 0.0, 0.3);
    let args = [
        "solve",
        panda.to_str().expect("utf-8"),
        "--goal",
        "panda_hand_tcp=0.5,0.0,0.3",
        "--rotation",
        "panda_hand_tcp=0,0.7071068,0,0.7071068",
        "--searches",
        "100",
        "--out",
        out.to_str().expect("utf-8"),
    ];
    let o = run(&[&args[..], &["--json"]].concat());
    assert!(o.status.success(), "{}", text(&o.stderr));
    let report: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let g = &report["goals"][0];
    assert_eq!(report["reached"], false, "{report}");
    assert!(
        g["error"].as_f64().expect("error") < 1e-3,
        "the position wins: {report}"
    );
    assert!(
        g["orientation_error"].as_f64().expect("turn") > 1e-3,
        "{report}"
    );
    let limited = g["limited_by"].as_array().expect("limited_by");
    assert!(
        limited
            .iter()
            .any(|l| l.as_str().is_some_and(|l| l.contains("limit"))),
        "no limit named: {report}"
    );
    let saved: Value =
        serde_json::from_str(&std::fs::read_to_string(&out).expect("written")).expect("JSON");
    let w = saved_world(&saved)["panda_hand_tcp"];
    assert!((w.translation - p).length() < 1e-3, "{}", w.translation);
    let o = run(&args);
    let said = text(&o.stdout);
    assert!(
        said.contains("panda_hand_tcp: orientation limited by panda_joint"),
        "{said}"
    );
}

/// `--rotation` needs a `--goal` on its effector and a quaternion of nonzero length.
#[test]
fn rotation_arguments_are_checked() {
    let path = humanoid();
    let p = path.to_str().expect("utf-8");
    for (rot, want) in [
        ("hand_r=0,0,0,1", "there is no --goal on 'hand_r'"),
        ("hand_l=0,0,0,0", "is not a rotation"),
        ("hand_l=0,0,1", "four comma-separated numbers"),
    ] {
        let o = run(&[
            "solve",
            p,
            "--goal",
            "hand_l=0.5,1.4,0",
            "--rotation",
            rot,
            "--out",
            "/tmp/x.glb",
        ]);
        assert_eq!(o.status.code(), Some(2), "{rot}: {}", text(&o.stderr));
        assert!(text(&o.stderr).contains(want), "{rot}: {}", text(&o.stderr));
    }
}
