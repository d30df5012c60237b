//! A URDF robot in the real window (egui_kittest, wgpu on whatever adapter is present): the
//! Panda of `../shared/urdf/example-robot-data` (beside the project, read-only) opens with its
//! SRDF's goal on the hand, a mouse drag of that goal's handle moves the hand there (the finger
//! follower keeping to its leader), File → Save never writes over the URDF, and the collision
//! shapes are drawn on request.
#![cfg(feature = "gui")]

use std::path::PathBuf;

use egui_kittest::kittest::{NodeT, Queryable};
use glam::DVec3;
use ik_playground::app::{Command, PlaygroundApp};

use crate::common::{drag, harness_in_window_dialogs, open, screen};

const PANDA: &str = "urdf/example-robot-data/robots/panda_description/urdf/panda.urdf";

/// The Panda's URDF, or `None` (with a message) when the shared robots are not there.
fn panda() -> Option<PathBuf> {
    let p = crate::common::shared(PANDA);
    if !p.is_file() {
        eprintln!("skipped: {} is not there", p.display());
        return None;
    }
    Some(p)
}

/// The follower finger and its leader's value, and what the follower's should be.
fn fingers(app: &PlaygroundApp) -> (f64, f64) {
    let rig = app.doc.rig();
    let f2 = rig.find("panda_finger_joint2").expect("finger 2");
    let mimic = rig.joint(f2).kind.mimic().expect("finger 2 mimics");
    let lead = rig.joint_value(mimic.leader, &app.doc.q).expect("leader");
    let follow = rig.joint_value(f2, &app.doc.q).expect("follower");
    (follow, mimic.apply(lead))
}

/// The Panda opens with 8 DOFs (7 arm joints and finger 1; finger 2 mimics it) and its SRDF's
/// goal on `panda_hand_tcp`; dragging that goal's handle some centimetres moves the hand onto
/// it (the chase converges to 1e-4 m), the follower finger still following its (opened) leader;
/// File → Save is disabled, and Ctrl+S's command refuses to write over the URDF.
#[test]
fn the_panda_opens_with_its_srdf_goal_and_its_hand_follows_a_drag() {
    let Some(path) = panda() else { return };
    let source = std::fs::read(&path).expect("read the URDF");
    let mut h = harness_in_window_dialogs();
    open(&mut h, &path);
    let app = h.state();
    assert!(app.doc.urdf.is_some(), "not opened as a URDF");
    let rig = app.doc.rig();
    assert_eq!(rig.dof_count(), 8, "the Panda's DOFs");
    let tcp = rig.find("panda_hand_tcp").expect("panda_hand_tcp");
    let k = app
        .doc
        .goals
        .iter()
        .position(|g| g.effector == tcp && !g.pole)
        .unwrap_or_else(|| {
            let names: Vec<&str> = app
                .doc
                .goals
                .iter()
                .map(|g| rig.joint(g.effector).name.as_str())
                .collect();
            panic!("no default goal on panda_hand_tcp: {names:?}")
        });

    // The arm at the SRDF's "default" state (the Panda's ready pose: at the URDF's zeros the
    // arm stands straight up, joint 4 pinned at its upper limit, and a goal dragged down
    // stalls there), the gripper opened (the follower follows at once), the goal put back
    // on the hand.
    #[allow(clippy::approx_constant)] // the SRDF's values, as written there
    let ready = [
        ("panda_joint1", 0.0),
        ("panda_joint2", -0.785398),
        ("panda_joint3", 0.0),
        ("panda_joint4", -2.35619),
        ("panda_joint5", 0.0),
        ("panda_joint6", 1.5707),
        ("panda_joint7", 0.785398),
        ("panda_finger_joint1", 0.03),
    ];
    let dofs: Vec<usize> = ready
        .iter()
        .map(|(n, _)| rig.dof_range(rig.find(n).expect(n)).start)
        .collect();
    for (&dof, &(_, value)) in dofs.iter().zip(&ready) {
        h.state_mut().apply(Command::SetDof { dof, value });
    }
    h.state_mut().apply(Command::SnapGoal(k));
    h.run_steps(4);
    let (follow, want) = fingers(h.state());
    assert!((follow - 0.03).abs() < 1e-12 && (follow - want).abs() < 1e-12);

    let app = h.state();
    let g = app.doc.goals[k];
    let grabbed = app.doc.world()[g.effector].transform_point3(g.point);
    assert!(
        (g.position - grabbed).length() < 1e-9,
        "the goal is on the hand"
    );
    let q0 = app.doc.q.clone();
    // some centimetres sideways and down, in front of the robot: reachable
    let wanted = grabbed + DVec3::new(0.0, 0.08, -0.06);
    assert!(
        (app.doc.q[dofs[3]] + 2.35619).abs() < 1e-9,
        "not at the ready pose"
    );
    let (from, to) = (screen(&h, grabbed), screen(&h, wanted));
    assert!(
        (to - from).length() > 20.0,
        "the drag is too short on screen: {from:?} → {to:?}"
    );
    drag(&mut h, from, to, 12, true);
    // the chase reaches the goal within 150 frames (run frame by frame until it has)
    let on_goal = |app: &PlaygroundApp| {
        let g = app.doc.goals[k];
        (app.doc.world()[g.effector].transform_point3(g.point) - g.position).length() < 1e-4
    };
    let mut frames = 0;
    while frames < 150 && !on_goal(h.state()) {
        h.run_steps(1);
        frames += 1;
    }
    eprintln!("the hand reached its goal after {frames} frames");

    let app = h.state();
    let g = app.doc.goals[k];
    let moved = (g.position - grabbed).length();
    assert!(
        (0.02..0.3).contains(&moved),
        "the goal moved {moved} m: {grabbed} → {}",
        g.position
    );
    let hand = app.doc.world()[g.effector].transform_point3(g.point);
    assert!(
        (hand - g.position).length() < 1e-4,
        "the hand did not reach its goal: {hand} vs {} ({} m off)",
        g.position,
        (hand - g.position).length()
    );
    assert!(
        q0.iter().zip(&app.doc.q).any(|(a, b)| (a - b).abs() > 1e-3),
        "the arm did not move"
    );
    let (follow, want) = fingers(app);
    assert!(
        (follow - want).abs() < 1e-12 && (follow - 0.03).abs() < 1e-9,
        "finger 2 is at {follow}, its leader says {want}"
    );

    // File → Save is disabled for a URDF; Save As is not
    h.get_by_label("File").click();
    h.run_steps(2);
    let save = h.get_by_label("Save (Ctrl+S)…");
    assert!(save.accesskit_node().is_disabled(), "Save is enabled");
    let save_as = h.get_by_label("Save As…");
    assert!(!save_as.accesskit_node().is_disabled());
    h.key_press(egui::Key::Escape);
    h.run_steps(1);
    // and the command (Ctrl+S) asks nothing, writes nothing: it points to Save As
    assert!(h.state().doc.save_over_source().is_none());
    h.state_mut().apply(Command::Save);
    h.run_steps(3);
    let app = h.state();
    assert!(
        app.files.confirm_overwrite.is_none(),
        "asked to write over the URDF"
    );
    let notice = app.messages.notice.clone().unwrap_or_default();
    assert!(notice.contains("never written over"), "{notice}");
    assert!(
        app.files.dialogs.is_open(),
        "Save As's browser did not open"
    );
    h.state_mut().apply(Command::SaveOverSource);
    h.run_steps(1);
    assert_eq!(
        std::fs::read(&path).expect("read the URDF"),
        source,
        "the URDF changed"
    );
}

/// The Panda has collision shapes: View → "Collision geometry" is enabled, and
/// `Command::SetShowCollision` turns them on in the renderer's scene options — the window draws
/// them (its image changes) — and off again.
#[test]
fn collision_geometry_is_drawn_on_request() {
    let Some(path) = panda() else { return };
    let mut h = harness_in_window_dialogs();
    open(&mut h, &path);
    assert!(
        h.state()
            .doc
            .model
            .as_ref()
            .is_some_and(|m| m.has_collision()),
        "the Panda's model has no collision geometry"
    );
    assert!(!h.state().viewport.scene().options.show_collision);
    h.get_by_label("View").click();
    h.run_steps(2);
    let checkbox = h.get_by_label("Collision geometry");
    assert!(!checkbox.accesskit_node().is_disabled());
    h.key_press(egui::Key::Escape);
    h.run_steps(2);
    let plain = h.render().expect("renders");

    h.state_mut().apply(Command::SetShowCollision(true));
    h.run_steps(2);
    assert!(h.state().viewport.show_collision);
    assert!(h.state().viewport.scene().options.show_collision);
    let shown = h.render().expect("renders");
    let differing = plain
        .pixels()
        .zip(shown.pixels())
        .filter(|(a, b)| a.0.iter().zip(b.0.iter()).any(|(x, y)| x.abs_diff(*y) > 8))
        .count();
    assert!(
        differing > 2_000,
        "the collision shapes changed only {differing} pixels"
    );

    h.state_mut().apply(Command::SetShowCollision(false));
    h.run_steps(2);
    assert!(!h.state().viewport.scene().options.show_collision);
}
