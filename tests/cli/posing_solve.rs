//! Solve's flags on a character built by [`crate::posing`]: `--chain`, `--whole-body`, the
//! restart flags, `--json` (which still needs `--out`), and the benchmark suite's Panda reached
//! by default.

use glam::DVec3;

use crate::common::{run, shared, text};
use crate::posing::*;

#[test]
fn chain_flag_limits_what_moves() {
    let dir = tempdir();
    let (c, path) = mixamo_t_pose(dir.path());
    let (hand, fore) = ("mixamorig:LeftHand", "mixamorig:LeftForeArm");
    let pivot = c.origin(fore);
    let p = c.origin(hand);
    let target = turned(p, pivot, square_to(p - pivot), 20.0);
    let out = dir.path().join("out.glb");
    let goal = goal_arg(hand, target);
    let chain = format!("{hand}={fore}");
    let doc = solve_json(&path, &out, &["--goal", &goal, "--chain", &chain]);
    assert_eq!(doc["reached"], true, "{doc}");
    assert_eq!(doc["goals"][0]["chain_root"], fore);
    let moved = moved_of(&doc);
    assert!(moved.iter().any(|m| m == fore), "{moved:?}");
    assert!(moved.iter().all(|m| m == fore || m == hand), "{moved:?}");
    // a root that is not above the effector: one line, exit 1
    let bad = format!("{hand}=mixamorig:RightForeArm");
    let o = run(&[
        "solve",
        s(&path),
        "--goal",
        &goal,
        "--chain",
        &bad,
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    assert_eq!(text(&o.stderr).trim_end().lines().count(), 1, "{o:?}");
    // a chain for an effector without a goal, or together with --whole-body: usage errors
    let stray = "mixamorig:RightHand=mixamorig:RightArm";
    for extra in [
        vec!["--chain", stray],
        vec!["--whole-body", "--chain", chain.as_str()],
    ] {
        let mut args = vec!["solve", s(&path), "--goal", goal.as_str(), "--out", s(&out)];
        args.extend(extra);
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {o:?}");
    }
}

#[test]
fn whole_body_lets_the_spine_help_the_arm() {
    let dir = tempdir();
    let (c, path) = mixamo_t_pose(dir.path());
    let hand = "mixamorig:LeftHand";
    let top = "mixamorig:LeftShoulder";
    let arm = c.chain(top, hand);
    // straight out past the stretched arm's reach, within the body's
    let p = c.origin(hand);
    let target = p + (p - c.origin(top)).normalize() * 0.05 * c.size();
    let reach = |from: &str| {
        let bones = c.chain(from, hand);
        bones
            .windows(2)
            .map(|w| c.origin(&w[0]).distance(c.origin(&w[1])))
            .sum::<f64>()
    };
    assert!(target.distance(c.origin(top)) > reach(top) + 1e-3);
    assert!(target.distance(c.origin("mixamorig:Hips")) < 0.95 * reach("mixamorig:Hips"));
    let out = dir.path().join("out.gltf");
    let goal = goal_arg(hand, target);
    let limb = solve_json(&path, &out, &["--goal", &goal]);
    assert_eq!(limb["reached"], false, "{limb}");
    assert!(limb["goals"][0]["error"].as_f64().expect("error") > TOLERANCE);
    assert!(moved_of(&limb).iter().all(|m| arm.contains(m)), "{limb}");
    let body = solve_json(&path, &out, &["--goal", &goal, "--whole-body"]);
    assert_eq!(body["reached"], true, "{body}");
    assert_eq!(body["goals"][0]["chain_root"], "mixamorig:Hips");
    let moved = moved_of(&body);
    assert!(
        moved.iter().any(|m| !arm.contains(m)),
        "the body joined the reach: {moved:?}"
    );
    // a goal on a joint without a default goal moves the body above it
    let spine1 = "mixamorig:Spine1";
    let hips = c.origin("mixamorig:Hips");
    let t = turned(c.origin(spine1), hips, DVec3::Z, 20.0);
    let doc = solve_json(&path, &out, &["--goal", &goal_arg(spine1, t)]);
    assert_eq!(doc["reached"], true, "{doc}");
    assert_eq!(doc["goals"][0]["chain_root"], "mixamorig:Hips");
}

#[test]
fn restarts_are_the_default_and_no_restarts_conflicts() {
    let dir = tempdir();
    let (c, path) = mixamo_t_pose(dir.path());
    let p = c.origin("mixamorig:LeftHand");
    let goal = goal_arg(
        "mixamorig:LeftHand",
        turned(p, c.origin("mixamorig:LeftShoulder"), DVec3::Z, 20.0),
    );
    let out = dir.path().join("out.glb");
    let base = ["solve", s(&path), "--goal", &goal, "--out", s(&out)];
    for extra in [
        &["--no-restarts", "--restarts"][..],
        &["--no-restarts", "--budget-ms", "20"],
        &["--restarts", "--no-restarts", "--budget-ms", "20"],
    ] {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {o:?}");
        assert!(text(&o.stderr).contains("cannot be used with"), "{o:?}");
    }
    for extra in [
        &["--budget-ms", "20"][..],
        &["--restarts"],
        &["--restarts", "--budget-ms", "20"],
        &["--no-restarts"],
    ] {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        args.push("--json");
        let doc = json_of(&run(&args), &format!("{extra:?}"));
        assert_eq!(doc["reached"], true, "{extra:?}: {doc}");
    }
}

/// `--searches N` counts the restarts: exactly N searches on a goal out of reach, the same pose
/// from run to run; it replaces --budget-ms and needs restarts.
#[test]
fn searches_count_the_restarts() {
    let dir = tempdir();
    let (c, path) = mixamo_t_pose(dir.path());
    let far = c.origin("mixamorig:LeftShoulder") + DVec3::new(50.0, 0.0, 0.0);
    let goal = goal_arg("mixamorig:LeftHand", far);
    let (out, pose) = (dir.path().join("out.glb"), dir.path().join("pose.json"));
    let base = ["solve", s(&path), "--goal", &goal, "--out", s(&out)];
    for extra in [
        &["--searches", "3", "--budget-ms", "20"][..],
        &["--searches", "3", "--no-restarts"],
        &["--searches", "0"],
        &["--searches", "10001"],
        &["--searches", "two"],
    ] {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {o:?}");
    }
    let mut poses = Vec::new();
    for _ in 0..2 {
        let mut args = base.to_vec();
        args.extend_from_slice(&["--searches", "7", "--json", "--pose-json", s(&pose)]);
        let doc = json_of(&run(&args), "--searches 7");
        assert_eq!(doc["reached"], false, "{doc}");
        assert_eq!(doc["searches"], 7, "{doc}");
        poses.push(std::fs::read(&pose).expect("pose written"));
    }
    assert_eq!(poses[0], poses[1], "the same searches give the same pose");
}

#[test]
fn json_still_needs_out() {
    let dir = tempdir();
    let (c, path) = mixamo_t_pose(dir.path());
    let goal = goal_arg("mixamorig:LeftHand", c.origin("mixamorig:LeftHand"));
    // `solve --help`: --out is required; --json prints the result besides writing it
    let help = text(&run(&["solve", "--help"]).stdout);
    assert!(help.contains("--out <OUT>"), "{help}");
    let o = run(&["solve", s(&path), "--goal", &goal, "--json"]);
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    assert!(text(&o.stderr).contains("--out"), "{o:?}");
    assert!(o.stdout.is_empty(), "{o:?}");
}

#[test]
fn panda_reaches_its_target_by_default() {
    // the benchmark suite's Franka Panda (../shared/bench/suite, beside the project)
    let panda = shared("bench/suite/panda.gltf");
    if !panda.is_file() {
        eprintln!("skipped: {} not found", panda.display());
        return;
    }
    let dir = tempdir();
    let out = dir.path().join("panda.glb");
    let doc = solve_json(&panda, &out, &["--goal", "panda_flange=0.4,0.2,0.5"]);
    assert_eq!(doc["reached"], true, "{doc}");
    let g = &doc["goals"][0];
    assert!(g["error"].as_f64().expect("error") < TOLERANCE, "{g}");
    assert!(vec3(&g["point"]).distance(DVec3::new(0.4, 0.2, 0.5)) < TOLERANCE);
    // the plain line says the same
    let o = run(&[
        "solve",
        s(&panda),
        "--goal",
        "panda_flange=0.4,0.2,0.5",
        "--out",
        s(&out),
    ]);
    assert!(o.status.success(), "{o:?}");
    assert!(text(&o.stdout).contains(": reached after"), "{o:?}");
}
