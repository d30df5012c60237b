//! The real-rig corpus (`../shared/gltf`) and the ik-bench chains (`../shared/bench/suite`):
//! every file loads with the documented skins, the rig's rest-pose world transforms equal an
//! independent product of the node transforms, and the chains have the suite's DOF layout.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use glam::{DAffine3, DMat4, DQuat, DVec3};
use ik_playground::io::load_gltf;
use ik_playground::io::{load_rig, RigFile};
use ik_playground::kinematics::forward_kinematics;
use serde_json::Value;

use crate::common::shared_or_skip;

/// The JSON of a `.gltf` or `.glb`/`.vrm`, read here without the loader.
fn raw_json(path: &Path) -> Value {
    let bytes = std::fs::read(path).expect("readable");
    let json = if bytes.starts_with(b"glTF") {
        let len = u32::from_le_bytes(bytes[12..16].try_into().expect("4 bytes")) as usize;
        assert_eq!(&bytes[16..20], b"JSON");
        &bytes[20..20 + len]
    } else {
        &bytes[..]
    };
    serde_json::from_slice(json).expect("valid JSON")
}

fn nums(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn indices(v: &Value) -> Vec<usize> {
    v.as_array()
        .map(|a| {
            a.iter()
                .map(|x| x.as_u64().expect("index") as usize)
                .collect()
        })
        .unwrap_or_default()
}

/// Each node's local matrix, straight from the JSON (`matrix` as is, else T·R·S).
fn local_matrices(json: &Value) -> Vec<DMat4> {
    let nodes = json["nodes"].as_array().cloned().unwrap_or_default();
    nodes
        .iter()
        .map(|n| {
            if let Some(m) = n.get("matrix") {
                let m: [f64; 16] = nums(m).try_into().expect("16 numbers");
                return DMat4::from_cols_array(&m);
            }
            let t = n
                .get("translation")
                .map_or(DVec3::ZERO, |v| DVec3::from_slice(&nums(v)));
            let s = n
                .get("scale")
                .map_or(DVec3::ONE, |v| DVec3::from_slice(&nums(v)));
            let r = n.get("rotation").map_or(DQuat::IDENTITY, |v| {
                let q = nums(v);
                DQuat::from_xyzw(q[0], q[1], q[2], q[3]).normalize()
            });
            DMat4::from_translation(t) * DMat4::from_quat(r) * DMat4::from_scale(s)
        })
        .collect()
}

fn parents(json: &Value) -> Vec<Option<usize>> {
    let nodes = json["nodes"].as_array().cloned().unwrap_or_default();
    let mut parent = vec![None; nodes.len()];
    for (i, n) in nodes.iter().enumerate() {
        for c in indices(&n["children"]) {
            parent[c] = Some(i);
        }
    }
    parent
}

/// World matrix of node `n`: the product of the locals along its parent chain.
fn world_of(n: usize, locals: &[DMat4], parent: &[Option<usize>]) -> DMat4 {
    let mut m = locals[n];
    let mut p = parent[n];
    while let Some(i) = p {
        m = locals[i] * m;
        p = parent[i];
    }
    m
}

fn close(a: DMat4, b: DMat4) -> Option<f64> {
    let scale = b.to_cols_array().iter().fold(1.0f64, |s, v| s.max(v.abs()));
    let err = (a - b)
        .to_cols_array()
        .iter()
        .fold(0.0f64, |s, v| s.max(v.abs()));
    (err > 1e-6 * scale).then_some(err)
}

/// Checks a loaded file against its JSON; returns the problems found.
fn check_against_json(rel: &str, rf: &RigFile, json: &Value) -> Vec<String> {
    let mut bad = Vec::new();
    let locals = local_matrices(json);
    let parent = parents(json);
    let n = locals.len();
    let skins = json["skins"].as_array().cloned().unwrap_or_default();

    // Which nodes the rig must hold: joints of all skins plus their ancestors (the corpus
    // keeps every skin in its scene), else every node.
    let mut expect: HashSet<usize> = HashSet::new();
    for s in &skins {
        for j in indices(&s["joints"]) {
            let mut k = Some(j);
            while let Some(i) = k {
                expect.insert(i);
                k = parent[i];
            }
        }
    }
    if skins.is_empty() {
        expect = (0..n).collect();
    }
    let got: HashSet<usize> = rf
        .rig
        .joints()
        .iter()
        .filter_map(|j| j.source_node)
        .collect();
    if got != expect {
        bad.push(format!(
            "{rel}: rig holds {} nodes, expected {}",
            got.len(),
            expect.len()
        ));
    }
    for (j, joint) in rf.rig.joints().iter().enumerate() {
        let Some(node) = joint.source_node else {
            bad.push(format!("{rel}: joint {j} has no source node"));
            continue;
        };
        if rf.joint_of_node[node] != Some(j) {
            bad.push(format!("{rel}: joint_of_node[{node}] is not {j}"));
        }
        let want_parent = parent[node].and_then(|p| rf.joint_of_node[p]);
        if joint.parent != want_parent {
            bad.push(format!(
                "{rel}: joint {j} has parent {:?}, node parent gives {want_parent:?}",
                joint.parent
            ));
        }
    }

    // Skins: count, joints in order, IBMs.
    if rf.skins.len() != skins.len() {
        bad.push(format!(
            "{rel}: {} skins loaded, file has {}",
            rf.skins.len(),
            skins.len()
        ));
    }
    for (k, (s, js)) in rf.skins.iter().zip(&skins).enumerate() {
        let want = indices(&js["joints"]);
        let nodes: Vec<Option<usize>> = s
            .joints
            .iter()
            .map(|&j| rf.rig.joint(j).source_node)
            .collect();
        if s.source_skin != k || nodes != want.iter().map(|&w| Some(w)).collect::<Vec<_>>() {
            bad.push(format!(
                "{rel}: skin {k} joints map to nodes {nodes:?}, file says {want:?}"
            ));
        }
        if s.inverse_bind_matrices.len() != want.len()
            || s.inverse_bind_matrices.iter().any(|m| !m.is_finite())
        {
            bad.push(format!("{rel}: skin {k} has bad inverse bind matrices"));
        }
        let sk = js
            .get("skeleton")
            .and_then(Value::as_u64)
            .map(|v| v as usize);
        if s.skeleton.map(|j| rf.rig.joint(j).source_node) != sk.map(Some) {
            bad.push(format!("{rel}: skin {k} skeleton mismatch"));
        }
    }

    // Rest pose world transforms against the independent product. The node transforms are the
    // pose q = 0, which is `rest_pose()` unless some limits exclude 0 (panda's joint 4).
    let q0 = vec![0.0; rf.rig.dof_count()];
    let rest = rf.rig.rest_pose();
    if !skins.is_empty() && rest != q0 {
        bad.push(format!(
            "{rel}: rest pose of a skinned rig is not all zeros"
        ));
    }
    let mut world: Vec<DAffine3> = Vec::new();
    forward_kinematics(&rf.rig, &q0, &mut world);
    for (j, joint) in rf.rig.joints().iter().enumerate() {
        let Some(node) = joint.source_node else {
            continue;
        };
        let want = world_of(node, &locals, &parent);
        if let Some(err) = close(DMat4::from(world[j]), want) {
            bad.push(format!(
                "{rel}: joint {j} ('{}') world transform off by {err:e}",
                joint.name
            ));
        }
    }
    bad
}

fn stats() -> Option<(PathBuf, Vec<Value>)> {
    let dir = shared_or_skip("gltf")?;
    let stats: Value =
        serde_json::from_slice(&std::fs::read(dir.join("STATS.json")).expect("STATS.json"))
            .expect("JSON");
    Some((dir, stats.as_array().expect("a list").clone()))
}

#[test]
fn real_rigs_load_with_their_skins_and_rest_pose() {
    let Some((dir, entries)) = stats() else {
        return;
    };
    assert_eq!(entries.len(), 13);
    let mut bad = Vec::new();
    for e in &entries {
        let rel = e["path"].as_str().expect("path");
        let path = dir.join(rel);
        let t = std::time::Instant::now();
        let rf = match load_rig(&path) {
            Ok(rf) => rf,
            Err(err) => {
                bad.push(format!("{rel}: {err}"));
                continue;
            }
        };
        let st = &e["stats"];
        let want: Vec<usize> = indices(&st["joints_per_skin"]);
        let got: Vec<usize> = rf.skins.iter().map(|s| s.joints.len()).collect();
        if got != want {
            bad.push(format!(
                "{rel}: joints per skin {got:?}, README/STATS say {want:?}"
            ));
        }
        let unique: HashSet<usize> = rf
            .skins
            .iter()
            .flat_map(|s| s.joints.iter().copied())
            .collect();
        if let Some(u) = st["unique_joint_nodes"].as_u64() {
            if unique.len() as u64 != u {
                bad.push(format!(
                    "{rel}: {} unique joints, STATS say {u}",
                    unique.len()
                ));
            }
        }
        // Default kinds: skin joints are balls, everything else fixed (no extras.ik here).
        for (j, joint) in rf.rig.joints().iter().enumerate() {
            let is_joint = unique.contains(&j);
            if is_joint != (joint.kind.name() == "ball") {
                bad.push(format!(
                    "{rel}: joint {j} ('{}') is {}",
                    joint.name,
                    joint.kind.name()
                ));
            }
        }
        bad.extend(check_against_json(rel, &rf, &raw_json(&path)));
        // The stricter entry point (the gltf crate must accept the document too).
        match load_gltf(&path) {
            Ok(asset) => {
                if asset.document.nodes().count() != rf.joint_of_node.len()
                    || asset.buffers.len() != asset.document.buffers().count()
                {
                    bad.push(format!("{rel}: load_gltf document does not match"));
                }
            }
            Err(err) => bad.push(format!("{rel}: load_gltf: {err}")),
        }
        println!(
            "{rel}: {} joints, {} DOFs, {} skins, {} warnings, {:?}",
            rf.rig.len(),
            rf.rig.dof_count(),
            rf.skins.len(),
            rf.warnings.len(),
            t.elapsed()
        );
    }
    assert!(
        bad.is_empty(),
        "{} problem(s):\n{}",
        bad.len(),
        bad.join("\n")
    );
}

#[test]
fn bench_chains_have_the_suite_dof_layout() {
    let Some(dir) = shared_or_skip("bench/suite") else {
        return;
    };
    let chains = [
        "planar2",
        "lecture4",
        "ur5",
        "panda",
        "snake10",
        "snake100",
        "snake1000",
        "humanoid",
    ];
    for chain in chains {
        let path = dir.join(format!("{chain}.gltf"));
        let rf = load_rig(&path).unwrap_or_else(|e| panic!("{e}"));
        let targets: Value = serde_json::from_slice(
            &std::fs::read(dir.join(format!("{chain}.targets.json"))).expect("targets"),
        )
        .expect("JSON");
        let dofs: Vec<String> = targets["dofs"]
            .as_array()
            .expect("dofs")
            .iter()
            .map(|d| d.as_str().expect("name").to_string())
            .collect();
        assert_eq!(rf.rig.dof_names(), dofs, "{chain}");
        assert!(rf.warnings.is_empty(), "{chain}: {:?}", rf.warnings);
        let json = raw_json(&path);
        let problems = check_against_json(chain, &rf, &json);
        assert!(problems.is_empty(), "{problems:?}");

        // The suite's own solutions reach its targets through this rig's FK.
        let effectors: Vec<usize> = targets["effectors"]
            .as_array()
            .expect("effectors")
            .iter()
            .map(|e| {
                rf.rig
                    .find(e.as_str().expect("name"))
                    .expect("effector joint")
            })
            .collect();
        let mut world = Vec::new();
        for case in targets["cases"].as_array().expect("cases").iter().take(5) {
            let q = nums(&case["solution"]);
            forward_kinematics(&rf.rig, &q, &mut world);
            for (t, &e) in case["targets"]
                .as_array()
                .expect("targets")
                .iter()
                .zip(&effectors)
            {
                let p = DVec3::from_slice(&nums(&t["position"]));
                let err = (world[e].translation - p).length();
                assert!(err < 1e-9, "{chain}: effector position off by {err}");
                let o = nums(&t["orientation"]);
                let want = DQuat::from_xyzw(o[0], o[1], o[2], o[3]);
                let got = DQuat::from_mat3(&world[e].matrix3);
                assert!(
                    got.dot(want).abs() > 1.0 - 1e-9,
                    "{chain}: effector orientation off"
                );
            }
        }
    }
    let panda = load_rig(&dir.join("panda.gltf")).expect("panda");
    assert_eq!((panda.rig.len(), panda.rig.dof_count()), (8, 7));
    let mut world = Vec::new();
    forward_kinematics(&panda.rig, &[0.0; 7], &mut world);
    let flange = world[panda.rig.find("panda_flange").expect("flange")].translation;
    assert!(
        (flange - DVec3::new(0.088, 0.0, 0.926)).length() < 1e-9,
        "{flange}"
    );
    let humanoid = load_rig(&dir.join("humanoid.gltf")).expect("humanoid");
    assert_eq!((humanoid.rig.len(), humanoid.rig.dof_count()), (24, 46));
}
