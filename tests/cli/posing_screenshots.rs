//! `screenshot` on characters built by [`crate::posing`], plain and `--window`: the window chases
//! exactly the given goals, and a childless bone is grabbed at its tip.

use glam::DVec3;

use crate::common::text;
use crate::posing::*;

#[cfg(feature = "gui")]
fn screenshot(args: &[&str]) -> String {
    let xdg = std::env::temp_dir().join(format!("ik-playground-xdg-{}", std::process::id()));
    std::fs::create_dir_all(&xdg).expect("runtime dir");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&xdg, std::fs::Permissions::from_mode(0o700)).expect("chmod");
    }
    let mut cmd = crate::common::bin();
    cmd.arg("screenshot").args(args).args(["--size", "320x240"]);
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        cmd.env("XDG_RUNTIME_DIR", &xdg);
    }
    let o = cmd.output().expect("the binary runs");
    assert!(
        o.status.success(),
        "screenshot {args:?} (needs a graphics adapter; lavapipe will do): {}",
        text(&o.stderr)
    );
    text(&o.stdout)
}

/// `screenshot --window`'s outcome: (words, frames, residual mm).
#[cfg(feature = "gui")]
fn window_outcome(line: &str) -> (&'static str, usize, f64) {
    let frames = |after: &str| -> usize {
        let rest = &line[line.find(after).expect("found") + after.len()..];
        rest.split_whitespace()
            .next()
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("no frame count: {line}"))
    };
    let outcome = if line.contains(", converged after ") {
        ("converged", frames("converged after "))
    } else if line.contains(", settled after ") && line.contains("frames: a goal is out of reach") {
        ("settled", frames("settled after "))
    } else if line.contains(", still solving after ") && line.contains("frames (the cap)") {
        ("still solving", frames("still solving after "))
    } else {
        panic!("not one of the three outcomes: {line}")
    };
    let residual: f64 = line
        .split("residual ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|r| r.parse().ok())
        .unwrap_or_else(|| panic!("no residual: {line}"));
    assert!(outcome.1 <= 600, "past the 600-frame cap: {line}");
    if outcome.0 == "still solving" {
        assert_eq!(outcome.1, 600, "{line}");
    }
    (outcome.0, outcome.1, residual)
}

#[cfg(feature = "gui")]
#[test]
fn screenshot_window_chases_exactly_the_given_goals() {
    let dir = tempdir();
    let (c, path) = mixamo_t_pose(dir.path());
    let png = dir.path().join("shot.png");
    // the chest turned 60° about the hips: met alone; with the default goals kept too, the
    // stretched arms and legs and the head could not hold theirs
    let spine = "mixamorig:Spine1";
    let t = turned(c.origin(spine), c.origin("mixamorig:Hips"), DVec3::Z, 60.0);
    let line = screenshot(&[
        s(&path),
        "--window",
        "--goal",
        &goal_arg(spine, t),
        "--out",
        s(&png),
    ]);
    let (outcome, _, residual) = window_outcome(&line);
    assert_eq!(outcome, "converged", "{line}");
    assert!(residual <= TOLERANCE * 1e3, "{line}");
    assert!(png.is_file());
    // far out of reach: it settles (or hits the cap), never "converged"
    let far = c.origin("mixamorig:LeftHand") + DVec3::X * 10.0 * c.size();
    let line = screenshot(&[
        s(&path),
        "--window",
        "--goal",
        &goal_arg("mixamorig:LeftHand", far),
        "--out",
        s(&png),
    ]);
    let (outcome, _, residual) = window_outcome(&line);
    assert_ne!(outcome, "converged", "{line}");
    assert!(residual > 1e3 * c.size(), "{line}");
}

#[cfg(feature = "gui")]
#[test]
fn screenshots_grab_a_childless_bone_at_its_tip() {
    let dir = tempdir();
    let names = |slot: Slot, side: Side| match slot {
        Slot::Root | Slot::Hand | Slot::Finger(..) | Slot::Foot | Slot::Toe => None,
        _ => blender(slot, side),
    };
    let c = humanoid(&T_POSE, &names).finish(Variant {
        skinned: true,
        ..PLAIN
    });
    let path = c.write(dir.path(), "leaves.gltf");
    // the forearm's tip turned 20° about the shoulder: out of the elbow pivot's reach
    let (tip, pivot) = (c.tip("forearm.L"), c.origin("shoulder.L"));
    let target = turned(tip, pivot, DVec3::Z, 20.0);
    let pivot_reach = c.origin("upper_arm.L").distance(pivot)
        + c.origin("forearm.L").distance(c.origin("upper_arm.L"));
    assert!(target.distance(pivot) > pivot_reach + 0.01);
    let goal = goal_arg("forearm.L", target);
    let png = dir.path().join("shot.png");
    let line = screenshot(&[s(&path), "--goal", &goal, "--out", s(&png)]);
    assert!(
        line.contains("1 goal(s), solver lm: reached after"),
        "{line}"
    );
    let line = screenshot(&[s(&path), "--window", "--goal", &goal, "--out", s(&png)]);
    let (outcome, _, residual) = window_outcome(&line);
    assert_eq!(outcome, "converged", "{line}");
    assert!(residual <= TOLERANCE * 1e3, "{line}");
}
