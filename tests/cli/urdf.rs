//! URDF robots judged by an independent implementation: Pinocchio (`pip install pin`) reads the
//! shared robots of `../shared/urdf` (beside the project, read in place) and does their forward
//! kinematics through `tests/judge/pinocchio_urdf.py`. Our DOF counts, FK at seeded random
//! poses, mimic couplings and `solve`'s answers are checked against it.
//!
//! Without Pinocchio the tests say so and pass, except where `IK_REQUIRE_JUDGES` is set (CI
//! sets it): there a missing judge fails them.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use glam::{DAffine3, DMat3, DVec3};
use ik_playground::io::load_rig;
use ik_playground::kinematics::{centre_of_mass, Rig};
use serde_json::{json, Value};

use crate::common::{run, shared, text, world};

const ROBOTS: &str = "urdf/example-robot-data/robots";

/// Every URDF of the shared subset.
const URDFS: [&str; 15] = [
    "double_pendulum_description/urdf/double_pendulum.urdf",
    "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
    "double_pendulum_description/urdf/double_pendulum_simple.urdf",
    "panda_description/urdf/panda.urdf",
    "panda_description/urdf/panda_collision.urdf",
    "so_arm_description/urdf/so100.urdf",
    "so_arm_description/urdf/so101.urdf",
    "solo_description/robots/solo.urdf",
    "solo_description/robots/solo12.urdf",
    "talos_data/robots/talos_full_v2.urdf",
    "talos_data/robots/talos_full_v2_box.urdf",
    "talos_data/robots/talos_left_arm.urdf",
    "talos_data/robots/talos_reduced.urdf",
    "talos_data/robots/talos_reduced_box.urdf",
    "talos_data/robots/talos_reduced_corrected.urdf",
];

fn robot(rel: &str) -> Option<PathBuf> {
    let p = shared(&format!("{ROBOTS}/{rel}"));
    if p.is_file() {
        Some(p)
    } else {
        eprintln!("skipped: {} not found", p.display());
        None
    }
}

fn judge_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/judge/pinocchio_urdf.py")
}

/// Whether Pinocchio is there to judge; a missing judge fails where `IK_REQUIRE_JUDGES` is set.
pub(crate) fn judge_available() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import pinocchio"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        assert!(
            std::env::var_os("IK_REQUIRE_JUDGES").is_none(),
            "IK_REQUIRE_JUDGES is set but Pinocchio is missing: python3 -m pip install pin"
        );
        eprintln!("skipped: Pinocchio is not installed (python3 -m pip install pin)");
    }
    ok
}

/// Asks the judge one question, or a list of them (answered as a list, by one process).
pub(crate) fn judge(request: &Value) -> Value {
    let mut child = Command::new("python3")
        .arg(judge_script())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python3 runs");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(request.to_string().as_bytes())
        .expect("request written");
    let out = child.wait_with_output().expect("the judge answers");
    assert!(out.status.success(), "judge failed: {}", text(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("JSON from the judge")
}

/// A small seeded generator (xorshift64*), so the poses are the same on every run.
pub(crate) struct Rng(pub(crate) u64);

impl Rng {
    pub(crate) fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A pose uniform inside the limits (unlimited entries in ±π).
fn random_pose(rig: &Rig, rng: &mut Rng) -> Vec<f64> {
    let (lo, hi) = rig.dof_bounds();
    lo.iter()
        .zip(&hi)
        .map(|(&l, &h)| {
            let (l, h) = (l.max(-std::f64::consts::PI), h.min(std::f64::consts::PI));
            l + (h - l) * rng.unit()
        })
        .collect()
}

/// Every moving joint's value at `q` (mimic followers included), by name, as the judge takes it.
fn joint_values(rig: &Rig, q: &[f64]) -> serde_json::Map<String, Value> {
    let mut values = serde_json::Map::new();
    for (i, j) in rig.joints().iter().enumerate() {
        if let Some(v) = rig.joint_value(i, q) {
            values.insert(j.name.clone(), json!(v));
        } else if !rig.dof_range(i).is_empty() {
            values.insert(j.name.clone(), json!(q[rig.dof_range(i)].to_vec()));
        }
    }
    values
}

fn affine(m: &Value) -> DAffine3 {
    let r = |i: usize, j: usize| m[i][j].as_f64().expect("a number");
    DAffine3::from_mat3_translation(
        DMat3::from_cols(
            DVec3::new(r(0, 0), r(1, 0), r(2, 0)),
            DVec3::new(r(0, 1), r(1, 1), r(2, 1)),
            DVec3::new(r(0, 2), r(1, 2), r(2, 2)),
        ),
        DVec3::new(r(0, 3), r(1, 3), r(2, 3)),
    )
}

/// The rig node of URDF link `name`: the link's own name, or `name#link` where a joint has it.
fn link_node(rig: &Rig, name: &str) -> usize {
    let renamed = format!("{name}#link");
    rig.find(&renamed)
        .or_else(|| rig.find(name))
        .unwrap_or_else(|| panic!("link {name} is a rig node"))
}

/// Pinocchio's world transforms of `links` at each of `poses` (joint values by name), asked in
/// one judge process.
fn judged_fk(
    urdf: &Path,
    poses: &[serde_json::Map<String, Value>],
    links: &[String],
) -> Vec<Vec<DAffine3>> {
    let requests: Vec<Value> = poses
        .iter()
        .map(|values| json!({"urdf": urdf, "op": "fk", "values": values, "links": links}))
        .collect();
    judge(&Value::Array(requests))
        .as_array()
        .expect("one answer per request")
        .iter()
        .map(|a| links.iter().map(|l| affine(&a["links"][l])).collect())
        .collect()
}

/// Every shared robot: DOF count, joints and links as Pinocchio reads the URDF, mimic followers
/// as its `<mimic>` elements say, and every link's world transform at 6 seeded random poses to
/// 1e-9 (all robots asked of one judge process).
#[test]
fn every_shared_robot_has_pinocchios_counts_and_forward_kinematics() {
    const POSES: usize = 6;
    if !judge_available() {
        return;
    }
    let mut robots = Vec::new();
    let mut requests = Vec::new();
    for rel in URDFS {
        let Some(path) = robot(rel) else { continue };
        let rig = load_rig(&path).unwrap_or_else(|e| panic!("{rel}: {e}")).rig;
        let mut rng = Rng(0x5eed_0000 + rel.len() as u64);
        let poses: Vec<Vec<f64>> = (0..POSES).map(|_| random_pose(&rig, &mut rng)).collect();
        requests.push(json!({"urdf": path, "op": "model"}));
        for q in &poses {
            // every link's transform ("links" left out)
            requests.push(json!({"urdf": path, "op": "fk", "values": joint_values(&rig, q)}));
        }
        robots.push((rel, rig, poses));
    }
    let answers = judge(&Value::Array(requests));
    let answers = answers.as_array().expect("one answer per request");
    assert_eq!(answers.len(), robots.len() * (1 + POSES));
    for ((rel, rig, poses), answers) in robots.iter().zip(answers.chunks(1 + POSES)) {
        check_counts_and_fk(rel, rig, poses, &answers[0], &answers[1..]);
    }
    if shared("urdf").is_dir() {
        assert_eq!(robots.len(), URDFS.len(), "every shared robot was judged");
    }
}

/// Every shared robot's total mass and centre of mass (the links' `<inertial>`s, now the rig's
/// bodies) agree with Pinocchio's at 4 seeded random poses, to 1e-9.
#[test]
fn every_shared_robots_centre_of_mass_is_pinocchios() {
    const POSES: usize = 4;
    if !judge_available() {
        return;
    }
    let mut robots = Vec::new();
    let mut requests = Vec::new();
    for rel in URDFS {
        let Some(path) = robot(rel) else { continue };
        let rig = load_rig(&path).unwrap_or_else(|e| panic!("{rel}: {e}")).rig;
        let mut rng = Rng(0xc0_0000 + rel.len() as u64);
        let poses: Vec<Vec<f64>> = (0..POSES).map(|_| random_pose(&rig, &mut rng)).collect();
        for q in &poses {
            requests.push(json!({"urdf": path, "op": "com", "values": joint_values(&rig, q)}));
        }
        robots.push((rel, rig, poses));
    }
    let answers = judge(&Value::Array(requests));
    let answers = answers.as_array().expect("one answer per request");
    assert_eq!(answers.len(), robots.len() * POSES);
    for ((rel, rig, poses), answers) in robots.iter().zip(answers.chunks(POSES)) {
        for (q, a) in poses.iter().zip(answers) {
            let (mass, com) = centre_of_mass(rig, &world(rig, q))
                .unwrap_or_else(|| panic!("{rel}: no link has a mass"));
            let want_mass = a["mass"].as_f64().expect("mass");
            let c = &a["com"];
            let want = DVec3::new(
                c[0].as_f64().expect("x"),
                c[1].as_f64().expect("y"),
                c[2].as_f64().expect("z"),
            );
            assert!(
                (mass - want_mass).abs() <= 1e-9 * want_mass.max(1.0),
                "{rel}: mass {mass} against {want_mass}"
            );
            assert!(
                (com - want).length() < 1e-9,
                "{rel} at {q:?}: centre {com} against {want}"
            );
        }
    }
}

/// One robot against the judge's `model` answer and its `fk` answers at `poses`.
fn check_counts_and_fk(rel: &str, rig: &Rig, poses: &[Vec<f64>], model: &Value, fk: &[Value]) {
    assert_eq!(
        rig.dof_count() as u64,
        model["nv"].as_u64().expect("nv"),
        "{rel}: DOFs with mimic joints coupled"
    );
    if let Some(nv) = model["nv_pinocchio_mimic"].as_u64() {
        assert_eq!(
            rig.dof_count() as u64,
            nv,
            "{rel}: Pinocchio's own mimic=True count"
        );
    }
    let links: Vec<String> = serde_json::from_value(model["links"].clone()).expect("links");
    let joints: Vec<String> = serde_json::from_value(model["joints"].clone()).expect("joints");
    for l in &links {
        link_node(rig, l);
    }
    for j in &joints {
        let i = rig
            .find(j)
            .unwrap_or_else(|| panic!("{rel}: joint {j} is a rig node"));
        assert!(
            rig.joint_value(i, &rig.rest_pose()).is_some() || !rig.dof_range(i).is_empty(),
            "{rel}: joint {j} moves"
        );
    }
    let mimic = model["mimic"].as_object().expect("mimic");
    for (q, answer) in poses.iter().zip(fk) {
        let values = joint_values(rig, q);
        // followers move with their leaders, as the URDF says
        for (follower, m) in mimic {
            let leader = m[0].as_str().expect("leader");
            let (k, o) = (m[1].as_f64().expect("m"), m[2].as_f64().expect("o"));
            let f = values[follower].as_f64().expect("a follower's value");
            let l = values[leader].as_f64().expect("a leader's value");
            assert!(
                (f - (k * l + o)).abs() < 1e-12,
                "{rel}: {follower} = {k}·{leader} + {o}"
            );
        }
        let ours = world(rig, q);
        for l in &links {
            let e = affine(&answer["links"][l]);
            let w = ours[link_node(rig, l)];
            let dt = (w.translation - e.translation).length();
            let dr = (w.matrix3 - e.matrix3)
                .to_cols_array()
                .iter()
                .map(|x| x.abs())
                .fold(0.0, f64::max);
            assert!(
                dt < 1e-9 && dr < 1e-9,
                "{rel}: link {l} at {q:?}: Δt {dt:e}, ΔR {dr:e}"
            );
        }
    }
}

/// At most this many searches per `solve` (restarts counted, not timed: the same work, and the
/// same answer, on any machine).
const SEARCHES: &str = "200";

/// `solve --searches --pose-json` on a robot: targets on `links` from Pinocchio's FK of seeded
/// random poses of the whole robot, the answer judged by Pinocchio's FK of the returned pose.
/// With `whole_chain`, each goal is given the whole robot above its link (`--chain`); without,
/// the default chains apply (an SRDF group's, widened when it cannot reach).
fn solve_judged(rel: &str, links: &[&str], cases: usize, whole_chain: bool) {
    let Some(path) = robot(rel) else { return };
    let rig = load_rig(&path).expect("loads").rig;
    let links: Vec<String> = links.iter().map(|s| s.to_string()).collect();
    let dir = tempfile::tempdir().expect("tempdir");
    let (out, pose) = (dir.path().join("o.glb"), dir.path().join("p.json"));
    let mut rng = Rng(0x0b0b_0000 + rel.len() as u64);
    let poses: Vec<_> = (0..cases)
        .map(|_| joint_values(&rig, &random_pose(&rig, &mut rng)))
        .collect();
    let all_targets = judged_fk(&path, &poses, &links);
    let mut answers = Vec::new();
    for (case, targets) in all_targets.iter().enumerate() {
        let mut args: Vec<String> = vec!["solve".into(), path.display().to_string()];
        for (l, t) in links.iter().zip(targets) {
            let p = t.translation;
            args.push(format!("--goal={l}={},{},{}", p.x, p.y, p.z));
            if whole_chain {
                args.push(format!("--chain={l}={}", rig.joint(rig.roots()[0]).name));
            }
        }
        args.extend(["--restarts", "--searches", SEARCHES, "--json"].map(String::from));
        args.extend(["--out".into(), out.display().to_string()]);
        args.extend(["--pose-json".into(), pose.display().to_string()]);
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = run(&refs);
        assert!(o.status.success(), "{rel} case {case}: {o:?}");
        let report: Value = serde_json::from_slice(&o.stdout).expect("JSON report");
        // at most SEARCHES on the goals' chains, and as many again where a chain was widened
        let searches = report["searches"].as_u64().expect("searches");
        let cap: u64 = SEARCHES.parse().expect("a count");
        assert!(
            (1..=2 * cap).contains(&searches),
            "{rel} case {case}: {searches} searches (at most {SEARCHES} per chain tried)"
        );
        let doc: Value =
            serde_json::from_str(&std::fs::read_to_string(&pose).expect("pose")).expect("JSON");
        let mut values = serde_json::Map::new();
        for j in doc["joints"].as_array().expect("joints") {
            let v = &j["q"];
            let v = if v.as_array().is_some_and(|a| a.len() == 1) {
                v[0].clone()
            } else {
                v.clone()
            };
            values.insert(j["name"].as_str().expect("name").to_string(), v);
        }
        answers.push(values);
    }
    let reached = judged_fk(&path, &answers, &links);
    assert_eq!(reached.len(), cases);
    for (case, (targets, reached)) in all_targets.iter().zip(&reached).enumerate() {
        for ((l, t), r) in links.iter().zip(targets).zip(reached) {
            let err = (t.translation - r.translation).length();
            assert!(
                err <= 1e-4,
                "{rel} case {case}: {l} misses by {err:e} m (judged by Pinocchio)"
            );
        }
    }
}

#[test]
fn solve_reaches_random_targets_on_the_pandas_links() {
    if !judge_available() {
        return;
    }
    solve_judged(
        "panda_description/urdf/panda.urdf",
        &["panda_link8"],
        4,
        false,
    );
    solve_judged(
        "panda_description/urdf/panda.urdf",
        &["panda_hand_tcp", "panda_leftfinger", "panda_rightfinger"],
        3,
        true,
    );
}

#[test]
fn solve_reaches_random_targets_on_taloss_hands_and_feet() {
    if !judge_available() {
        return;
    }
    solve_judged(
        "talos_data/robots/talos_full_v2.urdf",
        &[
            "arm_left_7_link",
            "arm_right_7_link",
            "left_sole_link",
            "right_sole_link",
        ],
        3,
        true,
    );
    // the SRDF's arm and leg chains, widened to the torso when the target needs it
    solve_judged(
        "talos_data/robots/talos_full_v2.urdf",
        &["wrist_left_ft_tool_link"],
        4,
        false,
    );
    solve_judged(
        "talos_data/robots/talos_reduced.urdf",
        &["gripper_left_fingertip_1_link", "right_sole_link"],
        3,
        false,
    );
}

/// A one-link robot whose visual is `mesh` (a URI as written in the URDF).
fn robot_file(dir: &Path, mesh: &str) -> PathBuf {
    let p = dir.join("r.urdf");
    std::fs::write(
        &p,
        format!(
            r#"<robot name="r"><link name="base"/><link name="arm"><visual><geometry><mesh filename="{mesh}"/></geometry></visual></link>
<joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#
        ),
    )
    .expect("write");
    p
}

const TRIANGLE_STL: &str =
    "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";

fn urdf_report(args: &[&str], env: Option<&Path>) -> Value {
    let mut c = crate::common::bin();
    c.args(args).env_remove("ROS_PACKAGE_PATH");
    if let Some(e) = env {
        c.env("ROS_PACKAGE_PATH", e);
    }
    let o = c.output().expect("runs");
    assert!(o.status.success(), "{args:?}: {o:?}");
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    v["urdf"].clone()
}

/// `package://NAME/…` is found through `--package-path`, `ROS_PACKAGE_PATH` (a folder named
/// NAME, or holding a package.xml naming it), or the URDF's ancestors; nowhere else.
#[test]
fn packages_are_found_through_package_path_ros_package_path_and_ancestors() {
    let root = tempfile::tempdir().expect("tempdir");
    let ws = root.path().join("ws");
    let pkg = ws.join("src_folder");
    std::fs::create_dir_all(pkg.join("meshes")).expect("mkdir");
    std::fs::write(
        pkg.join("package.xml"),
        "<package format=\"3\"><name>my_robot_pkg</name></package>",
    )
    .expect("write");
    std::fs::write(pkg.join("meshes/tri.stl"), TRIANGLE_STL).expect("write");
    let robot_dir = root.path().join("elsewhere");
    std::fs::create_dir_all(&robot_dir).expect("mkdir");
    let urdf = robot_file(&robot_dir, "package://my_robot_pkg/meshes/tri.stl");
    let u = urdf.to_str().expect("utf-8");
    let ws_s = ws.to_str().expect("utf-8");
    let missing = urdf_report(&["info", u, "--json"], None);
    assert_eq!(missing["meshes_found"], 0, "{missing}");
    assert_eq!(missing["meshes_missing"].as_array().map(Vec::len), Some(1));
    let by_flag = urdf_report(&["info", u, "--json", "--package-path", ws_s], None);
    assert_eq!(by_flag["meshes_found"], 1, "{by_flag}");
    let by_env = urdf_report(&["info", u, "--json"], Some(&ws));
    assert_eq!(by_env["meshes_found"], 1, "{by_env}");
    // inside the package itself: found through the URDF's ancestors
    let inside = robot_file(&pkg, "package://my_robot_pkg/meshes/tri.stl");
    let r = urdf_report(&["info", inside.to_str().expect("utf-8"), "--json"], None);
    assert_eq!(r["meshes_found"], 1, "{r}");
    // a relative path climbing out of the URDF's folder is not followed without a package root
    let climbing = robot_file(&robot_dir, "../ws/src_folder/meshes/tri.stl");
    let r = urdf_report(&["info", climbing.to_str().expect("utf-8"), "--json"], None);
    assert_eq!(r["meshes_found"], 0, "{r}");
}

/// `info` on a robot: URDF types, velocity and effort, mimic, links, meshes found.
#[test]
fn info_shows_urdf_types_limits_mimic_links_and_meshes() {
    let Some(panda) = robot("panda_description/urdf/panda.urdf") else {
        return;
    };
    let o = run(&["info", panda.to_str().expect("utf-8"), "--json"]);
    assert!(o.status.success(), "{o:?}");
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!(v["dof_count"], 8);
    let joint = |n: &str| {
        v["joints"]
            .as_array()
            .expect("joints")
            .iter()
            .find(|j| j["name"] == n)
            .unwrap_or_else(|| panic!("joint {n}"))
            .clone()
    };
    let j1 = joint("panda_joint1");
    assert_eq!(j1["urdf"]["type"], "revolute");
    assert_eq!(j1["urdf"]["velocity"], 2.175);
    assert_eq!(j1["urdf"]["effort"], 87.0);
    assert_eq!(j1["limits"], json!([-2.8973, 2.8973]));
    let f2 = joint("panda_finger_joint2");
    assert_eq!(f2["mimic"]["joint"], "panda_finger_joint1", "{f2}");
    assert!(!v["dof_names"]
        .as_array()
        .expect("dof names")
        .iter()
        .any(|d| d == "panda_finger_joint2"));
    assert_eq!(v["urdf"]["links"].as_array().map(Vec::len), Some(13));
    assert_eq!(v["urdf"]["meshes_missing"], json!([]));
    assert!(v["urdf"]["meshes_found"].as_u64().expect("found") >= 10);
    let o = run(&["info", panda.to_str().expect("utf-8")]);
    let t = text(&o.stdout);
    assert!(t.contains("mimics panda_finger_joint1"), "{t}");
    assert!(
        t.contains("panda_joint1         revolute    2.175 rad/s"),
        "{t}"
    );
    let Some(pendulum) = robot("double_pendulum_description/urdf/double_pendulum_continuous.urdf")
    else {
        return;
    };
    let o = run(&["info", pendulum.to_str().expect("utf-8"), "--json"]);
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let continuous = v["joints"]
        .as_array()
        .expect("joints")
        .iter()
        .filter(|j| j["urdf"]["type"] == "continuous")
        .count();
    assert_eq!(continuous, 2, "{v}");
    assert_eq!(v["dof_count"], 2, "a continuous joint counts once");
}

/// `solve --out` on a robot writes a glTF of the posed robot with its meshes that reloads as the
/// same robot (URDF joint names, kinds, limits and mimic couplings in `extras.ik`), at the pose;
/// `export --joints-only --lock` writes its arm as an ik-bench/1 chain with the same FK.
#[test]
fn a_solved_robot_saves_as_gltf_and_reloads_as_the_same_robot() {
    let Some(panda) = robot("panda_description/urdf/panda.urdf") else {
        return;
    };
    let urdf = load_rig(&panda).expect("loads");
    let dir = tempfile::tempdir().expect("tempdir");
    let (out, pose) = (dir.path().join("posed.glb"), dir.path().join("p.json"));
    let o = run(&[
        "solve",
        panda.to_str().expect("utf-8"),
        "--goal=panda_hand_tcp=0.4,0.2,0.4",
        "--out",
        out.to_str().expect("utf-8"),
        "--pose-json",
        pose.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "{o:?}");
    let saved = load_rig(&out).expect("the saved robot loads");
    assert!(saved.z_up, "the saved robot stays Z up");
    assert_eq!(saved.rig.dof_names(), urdf.rig.dof_names());
    for (a, b) in saved.rig.joints().iter().zip(urdf.rig.joints()) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.kind, b.kind, "{}", a.name);
    }
    let doc: Value =
        serde_json::from_str(&std::fs::read_to_string(&pose).expect("pose")).expect("JSON");
    let q: Vec<f64> = serde_json::from_value(doc["q"].clone()).expect("q");
    let p = saved.pose.clone().expect("saved posed");
    assert!(q.iter().zip(&p).all(|(a, b)| (a - b).abs() < 1e-9));
    let w = world(&saved.rig, &p);
    let tcp = w[saved.rig.find("panda_hand_tcp").expect("tcp")].translation;
    assert!(tcp.distance(DVec3::new(0.4, 0.2, 0.4)) < 1e-4, "{tcp}");
    let asset = ik_playground::io::load_gltf(&out).expect("the gltf crate reads it");
    let prims = ik_playground::io::gltf::mesh::primitives(&asset).expect("meshes");
    assert!(
        prims.iter().filter(|p| !p.collision).count() >= 10,
        "visual meshes kept"
    );
    assert!(prims.iter().any(|p| p.collision), "collision shapes kept");

    // the arm as a chain: fingers locked, the same FK on link8
    let chain = dir.path().join("arm.gltf");
    let o = run(&[
        "export",
        panda.to_str().expect("utf-8"),
        "--lock",
        "panda_finger_joint1",
        "--joints-only",
        "--out",
        chain.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "{o:?}");
    let arm = load_rig(&chain).expect("the chain loads").rig;
    assert_eq!(arm.dof_names(), ARM_JOINTS);
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(&chain).expect("chain")).expect("JSON");
    assert!(json.get("meshes").is_none() && json.get("buffers").is_none());
    let mut rng = Rng(7);
    for _ in 0..5 {
        let qa = random_pose(&arm, &mut rng);
        let mut qf = qa.clone();
        qf.push(0.0); // the finger, at rest
        let a = world(&arm, &qa)[arm.find("panda_link8").expect("link8")];
        let b = world(&urdf.rig, &qf)[urdf.rig.find("panda_link8").expect("link8")];
        assert!((a.translation - b.translation).length() < 1e-12);
    }
}

const ARM_JOINTS: [&str; 7] = [
    "panda_joint1",
    "panda_joint2",
    "panda_joint3",
    "panda_joint4",
    "panda_joint5",
    "panda_joint6",
    "panda_joint7",
];

/// An ik-bench/1 targets file may name a URDF as its chain (and list its arm's DOFs only):
/// `bench` solves it, judged by Pinocchio.
#[test]
fn bench_runs_on_a_urdf_chain() {
    if !judge_available() {
        return;
    }
    let Some(panda) = robot("panda_description/urdf/panda.urdf") else {
        return;
    };
    let rig = load_rig(&panda).expect("loads").rig;
    let links = vec!["panda_link8".to_string()];
    let mut rng = Rng(11);
    let mut solutions = Vec::new();
    let mut seeds = Vec::new();
    for _ in 0..4 {
        let mut q = random_pose(&rig, &mut rng);
        q[7] = 0.0;
        solutions.push(q);
        seeds.push(random_pose(&rig, &mut rng)[..7].to_vec());
    }
    let poses: Vec<_> = solutions.iter().map(|q| joint_values(&rig, q)).collect();
    let cases: Vec<Value> = judged_fk(&panda, &poses, &links)
        .iter()
        .zip(solutions.iter().zip(&seeds))
        .map(|(t, (q, seed))| {
            json!({"seed": seed, "solution": q[..7].to_vec(),
                "targets": [{"position": t[0].translation.to_array(), "orientation": [0.0, 0.0, 0.0, 1.0]}]})
        })
        .collect();
    let dir = tempfile::tempdir().expect("tempdir");
    let targets = dir.path().join("panda.targets.json");
    std::fs::write(
        &targets,
        json!({"format": "ik-bench/1", "chain": panda, "effectors": ["panda_link8"],
            "mode": "position", "dofs": ARM_JOINTS, "tolerance": {"position": 1e-5, "orientation": 1e-4},
            "cases": cases})
        .to_string(),
    )
    .expect("write");
    let out = dir.path().join("s.json");
    let urdf_dir = panda.parent().expect("folder");
    let o = run(&[
        "bench",
        targets.to_str().expect("utf-8"),
        "--restarts",
        "--out",
        out.to_str().expect("utf-8"),
        "--allow-dir",
        urdf_dir.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "{o:?}");
    assert!(
        text(&o.stderr).contains("held at rest: panda_finger_joint1"),
        "{o:?}"
    );
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(&out).expect("out")).expect("JSON");
    let answers: Vec<_> = v["solutions"]
        .as_array()
        .expect("solutions")
        .iter()
        .map(|s| {
            let mut q: Vec<f64> = serde_json::from_value(s.clone()).expect("a pose");
            q.push(0.0);
            joint_values(&rig, &q)
        })
        .collect();
    assert_eq!(answers.len(), cases.len(), "a solution per case");
    for (r, case) in judged_fk(&panda, &answers, &links).iter().zip(&cases) {
        let t: Vec<f64> =
            serde_json::from_value(case["targets"][0]["position"].clone()).expect("t");
        let err = (r[0].translation - DVec3::from_slice(&t)).length();
        assert!(
            err <= 1e-5,
            "a bench solution misses by {err:e} m (judged by Pinocchio)"
        );
    }
}
