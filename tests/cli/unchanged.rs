//! Behaviour held across restructuring: `info --json` and its table, `solve --json` (counted
//! restarts) and the file it writes, and `export` give the same bytes as when
//! `tests/golden/outputs.json` was recorded, on built-in rigs, third-party characters and the
//! shared URDF robots (`../shared`, read in place; its cases say `skipped` when it is absent).
//!
//! The file holds a 64-bit FNV-1a digest of each output (the outputs of third-party files are
//! never copied into the project), taken after the run's own folders are replaced by
//! placeholders. `IK_UPDATE_GOLDEN=1 cargo test --release --test cli unchanged` records them
//! again — only for a change that means to change what the CLI prints or writes.

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::Value;

use crate::common::{run, shared, text};

/// The rigs: built-in names, or paths under `../shared`.
const RIGS: &[&str] = &[
    "humanoid",
    "arm7",
    "lecture4",
    "gltf/CesiumMan/CesiumMan.glb",
    "gltf/Fox/Fox.glb",
    "gltf/RiggedFigure/RiggedFigure.glb",
    "gltf/Cryptovoxels_VRM/cryptovoxels.vrm",
    "urdf/example-robot-data/robots/panda_description/urdf/panda.urdf",
    "urdf/example-robot-data/robots/so_arm_description/urdf/so100.urdf",
    "urdf/example-robot-data/robots/solo_description/robots/solo12.urdf",
    "urdf/example-robot-data/robots/talos_data/robots/talos_reduced.urdf",
    "urdf/example-robot-data/robots/double_pendulum_description/urdf/double_pendulum.urdf",
];

fn fnv1a(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// `bytes` with every occurrence of each `(from, to)` replaced (on text; binary left as is).
fn placeheld(bytes: &[u8], subs: &[(String, &str)]) -> Vec<u8> {
    match std::str::from_utf8(bytes) {
        Ok(s) => {
            let mut s = s.to_string();
            for (from, to) in subs {
                s = s.replace(from.as_str(), to);
            }
            s.into_bytes()
        }
        Err(_) => bytes.to_vec(),
    }
}

fn ok(args: &[&str]) -> Vec<u8> {
    let o = run(args);
    assert!(
        o.status.success(),
        "{args:?}: {}{}",
        text(&o.stdout),
        text(&o.stderr)
    );
    o.stdout
}

/// Every output of one rig, by name.
fn outputs(rig: &str, arg: &str, dir: &Path) -> BTreeMap<String, String> {
    let subs = [
        (dir.display().to_string(), "<tmp>"),
        (
            shared("")
                .canonicalize()
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
            "<shared>",
        ),
        (shared("").display().to_string(), "<shared>"),
    ];
    let subs: Vec<(String, &str)> = subs.into_iter().filter(|(f, _)| !f.is_empty()).collect();
    let mut out = BTreeMap::new();
    let info = ok(&["info", arg, "--json"]);
    out.insert(format!("{rig} info"), fnv1a(&placeheld(&info, &subs)));
    let text_info = ok(&["info", arg]);
    out.insert(
        format!("{rig} info text"),
        fnv1a(&placeheld(&text_info, &subs)),
    );
    // solve: the first default goal's point moved a little, from the rest pose
    let v: Value = serde_json::from_slice(&info).expect("info JSON");
    if let Some(g) = v["goals"].as_array().and_then(|g| g.first()) {
        let p: Vec<f64> = g["point"]
            .as_array()
            .expect("point")
            .iter()
            .map(|x| x.as_f64().expect("number"))
            .collect();
        let goal = format!(
            "{}={},{},{}",
            g["effector"].as_str().expect("effector"),
            p[0] + 0.02,
            p[1] - 0.03,
            p[2] + 0.01
        );
        let solved = dir.join("solved.glb");
        let s = solved.to_str().expect("utf-8");
        // counted restarts: the same answer on any machine (a timed budget is not)
        let json = ok(&[
            "solve",
            arg,
            "--goal",
            &goal,
            "--searches",
            "8",
            "--json",
            "--out",
            s,
        ]);
        out.insert(format!("{rig} solve"), fnv1a(&placeheld(&json, &subs)));
        let glb = std::fs::read(&solved).expect("solve wrote its file");
        out.insert(format!("{rig} solve file"), fnv1a(&glb));
    }
    let exported = dir.join("export.glb");
    ok(&["export", arg, "--out", exported.to_str().expect("utf-8")]);
    let glb = std::fs::read(&exported).expect("export wrote its file");
    out.insert(format!("{rig} export"), fnv1a(&glb));
    out
}

#[test]
fn cli_outputs_are_unchanged() {
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/outputs.json");
    let update = std::env::var_os("IK_UPDATE_GOLDEN").is_some_and(|v| v == "1");
    let held: BTreeMap<String, String> = match std::fs::read_to_string(&golden) {
        Ok(t) => serde_json::from_str(&t).expect("tests/golden/outputs.json is JSON"),
        Err(_) if update => BTreeMap::new(),
        Err(e) => panic!("{}: {e}", golden.display()),
    };
    let mut now = BTreeMap::new();
    let dir = tempfile::tempdir().expect("tempdir");
    for rig in RIGS {
        let arg = if rig.contains('/') {
            let p = shared(rig);
            if !p.is_file() {
                eprintln!("skipped: {} is absent", p.display());
                continue;
            }
            p.display().to_string()
        } else {
            (*rig).to_string()
        };
        now.extend(outputs(rig, &arg, dir.path()));
    }
    if update {
        let mut all = held;
        all.extend(now);
        std::fs::write(
            &golden,
            serde_json::to_string_pretty(&all).expect("JSON") + "\n",
        )
        .expect("writes outputs.json");
        return;
    }
    let changed: Vec<String> = now
        .iter()
        .filter(|(k, v)| held.get(*k) != Some(*v))
        .map(|(k, v)| format!("{k}: {v} (held: {:?})", held.get(k)))
        .collect();
    assert!(
        changed.is_empty(),
        "outputs changed:\n{}",
        changed.join("\n")
    );
}
