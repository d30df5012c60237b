//! The command-line contract: subcommands, flags, output formats and exit codes
//! (0 success, 1 error with one line on stderr, 2 usage error). Uses the project's own rigs in
//! `assets/`; the checks against `../shared` run when it is present.

use std::path::{Path, PathBuf};
use std::process::Output;

use glam::DVec3;
use ik_playground::io::{builtin, load_rig};
use ik_playground::kinematics::forward_kinematics;
use serde_json::{json, Value};

use crate::common::{bin, run};

fn asset(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets")
        .join(format!("{name}.gltf"))
        .display()
        .to_string()
}

fn stderr_line(o: &Output) -> String {
    let s = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(
        s.trim_end().lines().count(),
        1,
        "stderr must be one line: {s:?}"
    );
    s
}

/// A tiny ik-bench/1 problem on the built-in planar arm, written into `dir`.
fn planar_targets(dir: &Path, cases: usize) -> PathBuf {
    let chain = dir.join("planar2.gltf");
    std::fs::write(
        &chain,
        builtin::generate_gltf("planar2").expect("generator"),
    )
    .expect("write chain");
    let rig = load_rig(&chain).expect("loads").rig;
    let tip = rig.find("tip").expect("tip");
    let mut world = Vec::new();
    let mut out = Vec::new();
    for i in 0..cases {
        let sol = [-2.0 + 0.37 * i as f64, 1.9 - 0.3 * i as f64];
        forward_kinematics(&rig, &sol, &mut world);
        let p = world[tip].translation;
        out.push(json!({"seed": [0.3, 0.2], "targets": [{"position": p.to_array(), "orientation": [0.0, 0.0, 0.0, 1.0]}], "solution": sol}));
    }
    let targets = json!({
        "format": "ik-bench/1", "chain": "planar2.gltf", "effectors": ["tip"], "mode": "position",
        "dofs": ["theta1", "theta2"], "tolerance": {"position": 1e-5, "orientation": 1e-4}, "cases": out,
    });
    let path = dir.join("planar2.targets.json");
    std::fs::write(&path, targets.to_string()).expect("write targets");
    path
}

#[test]
fn info_prints_joints_and_effectors() {
    let o = run(&["info", &asset("humanoid")]);
    assert!(o.status.success(), "{o:?}");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("24 joints, 46 DOFs"), "{text}");
    assert!(text.contains("elbow_l") && text.contains("revolute") && text.contains("ball"));
    assert!(
        text.contains("candidate effectors (leaves): head, hand_l, hand_r, foot_l, foot_r"),
        "{text}"
    );
}

#[test]
fn info_json_is_machine_readable() {
    let o = run(&["info", &asset("lecture4"), "--json"]);
    assert!(o.status.success(), "{o:?}");
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!(v["dof_count"], 4);
    assert_eq!(
        v["dof_names"],
        json!(["theta1", "d2a", "theta2b", "theta3"])
    );
    let prism = &v["joints"][2];
    assert_eq!(prism["kind"], "prismatic");
    assert_eq!(prism["limits"], json!([0.0, 0.4]));
    assert_eq!(v["effectors"], json!(["tip"]));
}

#[test]
fn errors_are_one_line_and_exit_1() {
    let dir = tempfile::tempdir().expect("tempdir");
    let missing = dir.path().join("nope.glb");
    let o = run(&["info", &missing.display().to_string()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr_line(&o).contains("nope.glb"));

    let garbage = dir.path().join("garbage.gltf");
    std::fs::write(&garbage, "{ not json").expect("write");
    let o = run(&["info", &garbage.display().to_string()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr_line(&o).contains("garbage.gltf"));

    let targets = dir.path().join("t.json");
    std::fs::write(&targets, r#"{"format": "something/else"}"#).expect("write");
    let o = run(&["bench", &targets.display().to_string()]);
    assert_eq!(o.status.code(), Some(1));
    stderr_line(&o);
}

#[test]
fn usage_errors_exit_2() {
    let a = asset("planar2");
    for args in [
        vec!["bench", "x.json", "--solver", "no-such-method"],
        vec!["bench", "x.json", "--budget-ms", "3"],
        vec!["track", "x.json"],
        vec!["info"],
        vec!["frobnicate", a.as_str()],
    ] {
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {o:?}");
    }
}

#[test]
fn bench_writes_verifiable_solutions() {
    let dir = tempfile::tempdir().expect("tempdir");
    let targets = planar_targets(dir.path(), 6);
    let out = dir.path().join("solutions.json");
    for extra in [&[][..], &["--restarts", "--budget-ms", "20"][..]] {
        let mut args = vec![
            "bench",
            targets.to_str().expect("utf-8"),
            "--out",
            out.to_str().expect("utf-8"),
        ];
        args.extend_from_slice(extra);
        let o = run(&args);
        assert!(o.status.success(), "{o:?}");
        let summary = String::from_utf8_lossy(&o.stdout);
        assert_eq!(summary.lines().count(), 1, "{summary}");
        assert!(summary.contains("6 cases"), "{summary}");
        let v: Value =
            serde_json::from_str(&std::fs::read_to_string(&out).expect("written")).expect("JSON");
        let sols = v["solutions"].as_array().expect("solutions");
        assert_eq!(sols.len(), 6);
        assert_eq!(v["times_us"].as_array().map(Vec::len), Some(6));
        assert_eq!(v["iterations"].as_array().map(Vec::len), Some(6));
        // independent check: FK of each solution reaches its target
        let t: Value =
            serde_json::from_str(&std::fs::read_to_string(&targets).expect("read")).expect("JSON");
        let rig = load_rig(&dir.path().join("planar2.gltf"))
            .expect("loads")
            .rig;
        let tip = rig.find("tip").expect("tip");
        let mut world = Vec::new();
        for (s, case) in sols.iter().zip(t["cases"].as_array().expect("cases")) {
            let q: Vec<f64> = serde_json::from_value(s.clone()).expect("a pose");
            forward_kinematics(&rig, &q, &mut world);
            let p = case["targets"][0]["position"].as_array().expect("position");
            let target = DVec3::new(
                p[0].as_f64().unwrap_or(0.0),
                p[1].as_f64().unwrap_or(0.0),
                p[2].as_f64().unwrap_or(0.0),
            );
            assert!((world[tip].translation - target).length() <= 1e-5, "{q:?}");
        }
    }
    // a reduced run records how many cases it covered
    let o = run(&[
        "bench",
        targets.to_str().expect("utf-8"),
        "--cases",
        "2",
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success());
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(&out).expect("written")).expect("JSON");
    assert_eq!(v["cases_run"], 2);
}

#[test]
fn track_writes_one_pose_per_frame() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(
        dir.path().join("planar2.gltf"),
        builtin::generate_gltf("planar2").expect("generator"),
    )
    .expect("write");
    let frames: Vec<Value> = (0..30)
        .map(|i| {
            let a = 0.5 + 0.02 * i as f64;
            json!([{"position": [1.2 * a.cos(), 0.1 + 1.2 * a.sin(), 0.0]}])
        })
        .collect();
    let track = json!({
        "format": "ik-bench-track/1", "chain": "planar2.gltf", "effectors": ["tip"], "mode": "position",
        "dofs": ["theta1", "theta2"], "fps": 60, "start": [0.5, 1.0], "frames": frames,
    });
    let path = dir.path().join("t.track.json");
    std::fs::write(&path, track.to_string()).expect("write");
    let out = dir.path().join("frames.json");
    let o = run(&[
        "track",
        path.to_str().expect("utf-8"),
        "--iterations",
        "4",
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "{o:?}");
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(&out).expect("written")).expect("JSON");
    assert_eq!(v["frames"].as_array().map(Vec::len), Some(30));
    assert_eq!(v["times_us"].as_array().map(Vec::len), Some(30));
    assert!(v["iterations"]
        .as_array()
        .is_some_and(|its| its.iter().all(|i| i.as_u64().is_some_and(|n| n <= 4))));
}

/// Without `--max-iterations` each search gets the method's own cap (`jt`: 2 000, as it
/// converges linearly); with it, that cap. On the suite's ur5 (`../shared/bench/suite`), `jt`
/// needs more than 500 iterations for its 114th case from the seed (821 when this was written).
#[test]
fn bench_uses_the_methods_own_iteration_cap() {
    let dir = tempfile::tempdir().expect("tempdir");
    let Some(targets) = crate::common::shared_or_skip("bench/suite/ur5.targets.json") else {
        return;
    };
    let out = dir.path().join("solutions.json");
    let bench = |extra: &[&str]| -> Value {
        let mut args = vec![
            "bench",
            targets.to_str().expect("utf-8"),
            "--solver",
            "jt",
            "--cases",
            "114",
            "--out",
            out.to_str().expect("utf-8"),
        ];
        args.extend_from_slice(extra);
        let o = run(&args);
        assert!(o.status.success(), "{o:?}");
        serde_json::from_str(&std::fs::read_to_string(&out).expect("written")).expect("JSON")
    };
    let own = bench(&[]);
    let iterations = |v: &Value| -> Vec<u64> {
        v["iterations"]
            .as_array()
            .expect("iterations")
            .iter()
            .map(|i| i.as_u64().expect("a count"))
            .collect()
    };
    let long = iterations(&own)[113];
    assert!((501..=2000).contains(&long), "{long}");
    assert!(iterations(&own).iter().all(|&i| i <= 2000));
    assert_eq!(own["converged"][113], true);
    let capped = bench(&["--max-iterations", "500"]);
    assert!(iterations(&capped).iter().all(|&i| i <= 500));
    assert_eq!(capped["converged"][113], false);
}

#[test]
fn info_opens_every_shared_rig() {
    let Some(dir) = crate::common::shared_or_skip("gltf") else {
        return;
    };
    let mut files = Vec::new();
    for e in std::fs::read_dir(&dir).expect("readable").flatten() {
        for f in std::fs::read_dir(e.path()).into_iter().flatten().flatten() {
            let p = f.path();
            if matches!(
                p.extension().and_then(|x| x.to_str()),
                Some("gltf" | "glb" | "vrm")
            ) {
                files.push(p);
            }
        }
    }
    assert_eq!(files.len(), 13, "{files:?}");
    for f in files {
        let o = run(&["info", f.to_str().expect("utf-8"), "--json"]);
        assert!(
            o.status.success(),
            "{}: {}",
            f.display(),
            String::from_utf8_lossy(&o.stderr)
        );
        let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
        assert!(
            v["joint_count"].as_u64().is_some_and(|n| n > 0),
            "{}",
            f.display()
        );
    }
}

#[test]
fn a_closed_stdout_is_not_a_crash() {
    use std::process::Stdio;
    let mut child = bin()
        .args(["info", &asset("tentacle")])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawns");
    drop(child.stdout.take()); // like `| head -0`
    let o = child.wait_with_output().expect("exits");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(o.status.code(), Some(0), "{err}");
}

/// `solve RIG --goal … --out OUT.glb [--pole …] [--pose-json …]`: writes the posed rig (which
/// loads back with the hand on its goal and the pose the JSON gives), refuses to write over the
/// input, and reports bad joints and bad output names as one-line errors.
#[test]
fn solve_writes_the_posed_rig_and_the_pose() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("posed.glb");
    let pose = dir.path().join("pose.json");
    let target = DVec3::new(0.45, 1.0, 0.25);
    let o = run(&[
        "solve",
        &asset("humanoid"),
        "--goal",
        "hand_l=0.45,1.0,0.25",
        "--pole",
        "elbow_l=0.45,0.75,-0.35",
        "--out",
        out.to_str().expect("utf-8"),
        "--pose-json",
        pose.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("reached"));
    let rf = load_rig(&out).expect("the saved rig loads");
    let q = rf.pose.clone().expect("with its pose");
    let mut w = Vec::new();
    forward_kinematics(&rf.rig, &q, &mut w);
    let hand = rf.rig.find("hand_l").expect("hand_l");
    assert!((w[hand].translation - target).length() < 1e-4);
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(&pose).expect("pose written")).expect("JSON");
    assert_eq!(v["format"], "ik-playground-pose/1");
    let jq: Vec<f64> = v["q"]
        .as_array()
        .expect("q")
        .iter()
        .filter_map(Value::as_f64)
        .collect();
    assert_eq!(jq.len(), q.len());
    for (a, b) in jq.iter().zip(&q) {
        assert!((a - b).abs() < 1e-9);
    }
    // never over the input
    let src = dir.path().join("arm.gltf");
    std::fs::write(&src, builtin::builtin("arm7").expect("arm7").gltf).expect("writes");
    let before = std::fs::read(&src).expect("reads");
    let s = src.to_str().expect("utf-8");
    let o = run(&["solve", s, "--goal", "flange=0.3,0.6,0.3", "--out", s]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr_line(&o).contains("the file the rig came from"));
    assert_eq!(std::fs::read(&src).expect("reads"), before);
    // bad joint, bad extension: one line, exit 1; no goal: usage, exit 2
    let o = run(&["solve", s, "--goal", "nosuch=1,2,3", "--out", "x.glb"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr_line(&o).contains("nosuch"));
    let bad = dir.path().join("x.obj");
    let o = run(&[
        "solve",
        s,
        "--goal",
        "flange=0.3,0.6,0.3",
        "--out",
        bad.to_str().expect("utf-8"),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr_line(&o).contains(".glb"));
    let o = run(&["solve", s, "--out", "x.glb"]);
    assert_eq!(o.status.code(), Some(2));
}

/// Killing `solve` at any moment while it writes over an existing output leaves that file
/// whole: the old bytes, or a complete new file that loads (the write goes to a temporary file
/// that is renamed into place). The rig is RecursiveSkeletons (560 KB, read in place from
/// `../shared/gltf`); kills land across the whole run, start to end.
#[cfg(unix)]
#[test]
fn killing_solve_mid_write_leaves_the_output_whole() {
    let Some(rig) = crate::common::shared_or_skip("gltf/RecursiveSkeletons/RecursiveSkeletons.glb")
    else {
        return;
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out.glb");
    let old = b"the user's previous file".to_vec();
    let args = |out: &Path| {
        let mut c = bin();
        c.arg("solve")
            .arg(&rig)
            .args(["--goal", "node9=20,80,25", "--out"])
            .arg(out);
        c
    };
    // how long a whole run takes
    let t0 = std::time::Instant::now();
    let probe = args(&dir.path().join("probe.glb")).output().expect("runs");
    assert!(
        probe.status.success(),
        "{}",
        String::from_utf8_lossy(&probe.stderr)
    );
    let whole = t0.elapsed();
    let new = std::fs::read(dir.path().join("probe.glb")).expect("probe written");
    let mut outcomes = (0, 0);
    for k in 0..24 {
        std::fs::write(&out, &old).expect("old file");
        let mut child = args(&out)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("spawns");
        std::thread::sleep(whole.mul_f64(f64::from(k) / 20.0));
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        let now = std::fs::read(&out).expect("the output is still there");
        if now == old {
            outcomes.0 += 1;
        } else {
            assert_eq!(
                now, new,
                "kill {k}: the output is neither the old file nor the new one"
            );
            load_rig(&out).expect("the new file loads");
            outcomes.1 += 1;
        }
    }
    eprintln!(
        "24 kills: {} left the old file, {} the complete new one",
        outcomes.0, outcomes.1
    );
    assert!(outcomes.0 > 0, "no kill landed before the rename");
}

/// A targets file may list a subset of the chain's DOFs (a robot's arm without its fingers):
/// the others are held at rest, and every method leaves them there.
#[test]
fn bench_holds_the_dofs_a_file_leaves_out_at_rest() {
    let dir = tempfile::tempdir().expect("tempdir");
    let chain = dir.path().join("planar2.gltf");
    std::fs::write(
        &chain,
        builtin::generate_gltf("planar2").expect("generator"),
    )
    .expect("write");
    let rig = load_rig(&chain).expect("loads").rig;
    let tip = rig.find("tip").expect("tip");
    let mut world = Vec::new();
    let cases: Vec<Value> = (0..4)
        .map(|i| {
            let sol = [-1.5 + 0.8 * i as f64, 0.0];
            forward_kinematics(&rig, &sol, &mut world);
            let p = world[tip].translation;
            json!({"seed": [0.3], "targets": [{"position": p.to_array(), "orientation": [0.0, 0.0, 0.0, 1.0]}], "solution": [sol[0]]})
        })
        .collect();
    let targets = json!({
        "format": "ik-bench/1", "chain": "planar2.gltf", "effectors": ["tip"], "mode": "position",
        "dofs": ["theta1"], "tolerance": {"position": 1e-5, "orientation": 1e-4}, "cases": cases,
    });
    let path = dir.path().join("arm.targets.json");
    std::fs::write(&path, targets.to_string()).expect("write");
    let out = dir.path().join("s.json");
    for solver in ["lm", "ccd", "fabrik", "jt"] {
        let o = run(&[
            "bench",
            path.to_str().expect("utf-8"),
            "--solver",
            solver,
            "--out",
            out.to_str().expect("utf-8"),
        ]);
        assert!(o.status.success(), "{solver}: {o:?}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("held at rest: theta2"),
            "{o:?}"
        );
        let v: Value =
            serde_json::from_str(&std::fs::read_to_string(&out).expect("written")).expect("JSON");
        for (s, case) in v["solutions"]
            .as_array()
            .expect("solutions")
            .iter()
            .zip(&cases)
        {
            let q: Vec<f64> = serde_json::from_value(s.clone()).expect("a pose");
            assert_eq!(q.len(), 1, "{solver}: one value per listed dof");
            forward_kinematics(&rig, &[q[0], 0.0], &mut world);
            let t: Vec<f64> =
                serde_json::from_value(case["targets"][0]["position"].clone()).expect("target");
            let err = (world[tip].translation - DVec3::from_slice(&t)).length();
            assert!(
                err <= 1e-5,
                "{solver}: {q:?} misses by {err} with theta2 at rest"
            );
        }
    }
    // a dof the chain lacks is still an error
    let bad = json!({
        "format": "ik-bench/1", "chain": "planar2.gltf", "effectors": ["tip"], "mode": "position",
        "dofs": ["theta9"], "tolerance": {"position": 1e-5, "orientation": 1e-4}, "cases": [],
    });
    std::fs::write(&path, bad.to_string()).expect("write");
    let o = run(&["bench", path.to_str().expect("utf-8")]);
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    assert!(stderr_line(&o).contains("theta9"), "{o:?}");
}

/// A gripper whose finger2 mimics finger1 (×−1 + 0.01) in the sibling branch.
const MIMIC_GRIPPER: &str = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[
  {"name":"base","children":[1],"extras":{"ik":{"joint":"revolute","axis":[0,0,1],"limits":[-3,3]}}},
  {"name":"arm","translation":[0,0,0.3],"children":[2],"extras":{"ik":{"joint":"revolute","axis":[0,1,0],"limits":[-2,2]}}},
  {"name":"hand","translation":[0,0,0.5],"children":[3,4]},
  {"name":"finger1","translation":[0,0.02,0.1],"extras":{"ik":{"joint":"prismatic","axis":[0,1,0],"limits":[-0.05,0.05]}}},
  {"name":"finger2","translation":[0,-0.02,0.1],"children":[5],"extras":{"ik":{"joint":"prismatic","axis":[0,1,0],
    "mimic":{"joint":"finger1","multiplier":-1,"offset":0.01}}}},
  {"name":"pad","translation":[0,0,0.05]}]}"#;

/// `info` names a follower's leader and coupling; `solve` through the follower writes a pose
/// JSON that lists it (with its derived value) but not among the DOFs.
#[test]
fn mimic_joints_in_info_and_solve() {
    let dir = tempfile::tempdir().expect("temp dir");
    let src = dir.path().join("gripper.gltf");
    std::fs::write(&src, MIMIC_GRIPPER).expect("writes");
    let s = src.to_str().expect("utf-8");
    let o = run(&["info", s]);
    assert!(o.status.success(), "{o:?}");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("mimics finger1 (×-1 + 0.01)"), "{text}");
    let o = run(&["info", s, "--json"]);
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!(v["dof_count"], 3);
    let f2 = &v["joints"][4];
    assert_eq!(f2["kind"], "prismatic");
    assert_eq!(
        f2["mimic"],
        json!({"joint": "finger1", "multiplier": -1.0, "offset": 0.01})
    );
    let out = dir.path().join("posed.glb");
    let pose = dir.path().join("pose.json");
    let o = run(&[
        "solve",
        s,
        "--goal",
        "pad=0,0.02,0.95",
        "--out",
        out.to_str().expect("utf-8"),
        "--pose-json",
        pose.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // the pad's default chain is its finger, which its leader finger1 moves
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(said.contains(": reached"), "{said}");
    let rf = load_rig(&out).expect("the saved rig loads");
    assert_eq!(rf.rig.followers(3), &[4]);
    let q = rf.pose.clone().expect("with its pose");
    assert!((q[2] - (-0.03)).abs() < 1e-4, "{q:?}");
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(&pose).expect("pose written")).expect("JSON");
    assert_eq!(v["dofs"], json!(["base", "arm", "finger1"]));
    let f2 = v["joints"]
        .as_array()
        .expect("joints")
        .iter()
        .find(|j| j["name"] == "finger2")
        .expect("finger2 listed");
    let value = f2["q"][0].as_f64().expect("a value");
    assert!((value - (-q[2] + 0.01)).abs() < 1e-9, "{value} vs {q:?}");
    assert_eq!(f2["mimic"]["joint"], "finger1");
    // ccd cannot honour the coupling, and says so
    let o = run(&[
        "solve",
        s,
        "--goal",
        "pad=0,0.02,0.95",
        "--solver",
        "ccd",
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr_line(&o);
    assert!(
        e.contains(
            "'finger2' on a goal's chain mimics 'finger1', and ccd moves one joint at a time"
        ),
        "{e}"
    );
}

/// The name of a 70 000-character joint, link or node (longer than any format width takes).
fn long_name(c: char) -> String {
    std::iter::repeat_n(c, 70_000).collect()
}

/// A run's exit code and the start of its stderr (a failure's message, without a whole long
/// name).
fn brief(o: &Output) -> String {
    let e = String::from_utf8_lossy(&o.stderr);
    format!("exit {:?}: {:.400}", o.status.code(), e)
}

/// Every line of `text` is short: a long name is cut with an ellipsis, never printed whole.
fn lines_are_short(text: &str, what: &str) {
    assert!(text.contains('…'), "{what}: no ellipsis in {text:.400}");
    for line in text.lines() {
        assert!(
            line.chars().count() < 400,
            "{what}: a line of {} characters: {line:.400}",
            line.chars().count()
        );
    }
}

/// Names of any length work in every output of every subcommand: `info`'s tables (the joints,
/// a URDF's moving joints), its lists and `bench`'s notes show them cut short with an ellipsis;
/// `info --json` keeps them whole; `solve`, `export` and `bench` take them.
#[test]
fn names_of_any_length_work_in_every_output() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    let (j, n) = (long_name('j'), long_name('n'));
    let pin = json!({"joint": "revolute", "axis": [0, 0, 1], "limits": [-3, 3]});
    let gltf = json!({
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "skins": [{"name": n, "joints": [0, 1, 2]}],
        "nodes": [
            {"name": j, "children": [1], "extras": {"ik": pin}},
            {"name": "elbow", "translation": [1, 0, 0], "children": [2], "extras": {"ik": pin}},
            {"name": n, "translation": [1, 0, 0]}
        ]
    });
    let rig = d.join("long.gltf");
    std::fs::write(&rig, gltf.to_string()).expect("write");
    let urdf = d.join("long.urdf");
    std::fs::write(
        &urdf,
        format!(
            r#"<?xml version="1.0"?>
<robot name="{n}">
  <link name="base"/>
  <link name="arm"/>
  <link name="{n}"/>
  <joint name="{j}" type="revolute">
    <parent link="base"/><child link="arm"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="2" effort="3"/>
  </joint>
  <joint name="tool" type="fixed">
    <parent link="arm"/><child link="{n}"/><origin xyz="1 0 0"/>
  </joint>
</robot>
"#
        ),
    )
    .expect("write");
    for file in [&rig, &urdf] {
        let f = file.to_str().expect("utf-8");
        let o = run(&["info", f]);
        assert_eq!(o.status.code(), Some(0), "info {f}: {}", brief(&o));
        let text = String::from_utf8_lossy(&o.stdout);
        lines_are_short(&text, f);
        assert!(text.contains(&format!("{}…", &j[..63])), "{text:.2000}");
        let o = run(&["info", f, "--json"]);
        assert_eq!(o.status.code(), Some(0), "info --json {f}: {}", brief(&o));
        let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
        assert!(
            v["joints"]
                .as_array()
                .expect("joints")
                .iter()
                .any(|x| x["name"] == j.as_str()),
            "{f}: the JSON keeps the name whole"
        );
        assert!(
            v["effectors"][0] == n.as_str(),
            "{f}: {:.400}",
            v["effectors"]
        );
        let out = d.join("posed.glb");
        let goal = format!("{n}=0,1,0");
        let o = run(&[
            "solve",
            f,
            "--goal",
            &goal,
            "--out",
            out.to_str().expect("utf-8"),
        ]);
        assert_eq!(o.status.code(), Some(0), "solve {f}: {}", brief(&o));
        lines_are_short(&format!("{}…", String::from_utf8_lossy(&o.stdout)), f);
        let o = run(&[
            "export",
            f,
            "--lock",
            &j,
            "--out",
            out.to_str().expect("utf-8"),
        ]);
        assert_eq!(o.status.code(), Some(0), "export {f}: {}", brief(&o));
        assert!(
            String::from_utf8_lossy(&o.stdout).contains("1 locked"),
            "{}",
            brief(&o)
        );
    }
    // bench names the joints its file leaves out (held at rest), cut short
    let targets = json!({
        "format": "ik-bench/1", "chain": "long.gltf", "effectors": [n], "mode": "position",
        "dofs": ["elbow"], "tolerance": {"position": 1e-5, "orientation": 1e-4},
        "cases": [{"seed": [0.1], "targets": [{"position": [1.6, 0.8, 0], "orientation": [0, 0, 0, 1]}], "solution": [0.9273]}],
    });
    let path = d.join("long.targets.json");
    std::fs::write(&path, targets.to_string()).expect("write");
    let o = run(&["bench", path.to_str().expect("utf-8")]);
    assert_eq!(o.status.code(), Some(0), "bench: {}", brief(&o));
    let said = String::from_utf8_lossy(&o.stderr);
    lines_are_short(&said, "bench");
    assert!(said.contains("held at rest: jjj"), "{said:.400}");
}

/// `export --lock` on a mimic follower is refused, naming the leader to lock instead; locking the
/// leader fixes its follower with it.
#[test]
fn locking_a_mimic_follower_names_its_leader() {
    let dir = tempfile::tempdir().expect("temp dir");
    let src = dir.path().join("gripper.gltf");
    std::fs::write(&src, MIMIC_GRIPPER).expect("writes");
    let s = src.to_str().expect("utf-8");
    let out = dir.path().join("locked.glb");
    let o_s = out.to_str().expect("utf-8");
    let o = run(&["export", s, "--lock", "finger2", "--out", o_s]);
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    let e = stderr_line(&o);
    assert!(e.contains("gripper.gltf"), "{e}");
    assert!(
        e.contains("--lock: joint 'finger2' mimics 'finger1': lock 'finger1' instead"),
        "{e}"
    );
    assert!(!out.exists(), "nothing is written");
    // with another joint beside it, still refused
    let o = run(&[
        "export", s, "--lock", "arm", "--lock", "finger2", "--out", o_s,
    ]);
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    assert!(!out.exists(), "nothing is written");
    // the leader locks, and its follower with it
    let o = run(&["export", s, "--lock", "finger1", "--out", o_s]);
    assert!(o.status.success(), "{o:?}");
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("1 locked"),
        "{o:?}"
    );
    let rig = load_rig(&out).expect("the export loads").rig;
    assert_eq!(rig.dof_count(), 2);
    for name in ["finger1", "finger2"] {
        let j = rig.find(name).expect("kept");
        assert_eq!(rig.joint(j).kind.name(), "fixed", "{name}");
    }
}
