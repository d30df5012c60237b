//! The real app driven through egui_kittest (headless, rendered with wgpu on whatever adapter
//! is present — a CPU one in CI): select in the outliner, drag a DOF slider, drag a goal in the
//! viewport, open a bad file.
#![cfg(feature = "gui")]

use egui_kittest::kittest::{NodeT, Queryable};
use egui_kittest::Harness;
use glam::DVec3;
use ik_playground::app::{AppOptions, Command, PlaygroundApp, Selection};
use ik_playground::ik::Method;
use ik_playground::kinematics::forward_kinematics;

fn harness() -> Harness<'static, PlaygroundApp> {
    crate::common::harness(1280.0, 720.0)
}

#[test]
fn outliner_selects_a_joint() {
    let mut h = harness();
    h.run_steps(3);
    assert!(
        h.state().viewport.has_gpu(),
        "the viewport must render with wgpu in tests"
    );
    h.get_by_label("elbow_l").click();
    h.run_steps(3);
    let elbow = h
        .state()
        .doc
        .rig()
        .find("elbow_l")
        .expect("humanoid has elbow_l");
    assert_eq!(h.state().doc.selection, Selection::Joint(elbow));
    // the inspector now shows the joint's slider
    let _ = h.get_by_role_and_label(egui::accesskit::Role::Slider, "elbow_l value");
}

#[test]
fn dragging_a_dof_slider_moves_the_rig_as_fk_says() {
    let mut h = harness();
    h.run_steps(3);
    h.get_by_label("elbow_l").click();
    h.run_steps(3);
    let rig = h.state().doc.rig().clone();
    let elbow = rig.find("elbow_l").expect("elbow_l");
    let hand = rig.find("hand_l").expect("hand_l");
    let dof = rig.dof_range(elbow).start;
    let before_q = h.state().doc.q[dof];
    let before = h.state().doc.world()[hand].translation;

    let slider = h
        .get_by_role_and_label(egui::accesskit::Role::Slider, "elbow_l value")
        .rect();
    let y = slider.center().y;
    // drag the handle from the left end (0°) to about two thirds of the track
    h.drag_at(egui::pos2(slider.left() + 4.0, y));
    h.run_steps(2);
    for k in 1..=10 {
        h.hover_at(egui::pos2(
            slider.left() + 4.0 + k as f32 * 0.065 * slider.width(),
            y,
        ));
        h.run_steps(1);
    }
    h.drop_at(egui::pos2(slider.left() + 0.65 * slider.width(), y));
    h.run_steps(5);

    let app = h.state();
    let q = app.doc.q.clone();
    assert!(
        q[dof] > before_q + 0.5,
        "the elbow did not bend: {} -> {}",
        before_q,
        q[dof]
    );
    // independent FK of the app's pose puts the hand where the app shows it
    let mut world = Vec::new();
    forward_kinematics(&rig, &q, &mut world);
    let shown = app.doc.world()[hand].translation;
    assert!((world[hand].translation - shown).length() < 1e-12);
    assert!((shown - before).length() > 0.05, "the hand did not move");
    // the hand's goal followed the hand (so IK does not pull it back)
    let goal = app
        .doc
        .goals
        .iter()
        .find(|g| g.effector == hand)
        .expect("hand goal");
    assert!((goal.position - shown).length() < 1e-9);
}

#[test]
fn dragging_a_goal_in_the_viewport_moves_it_and_the_effector_follows() {
    let mut h = harness();
    h.run_steps(5);
    let hand = h.state().doc.rig().find("hand_l").expect("hand_l");
    let k = h
        .state()
        .doc
        .goals
        .iter()
        .position(|g| g.effector == hand)
        .expect("goal on hand_l");
    let start = h.state().doc.goals[k].position;
    // towards the chest and down: reachable by bending the elbow
    let wanted = start + DVec3::new(-0.25, -0.15, 0.0);
    let screen = |p: DVec3| {
        let s = h.state().viewport.screen_position(p).expect("on screen");
        egui::pos2(s[0], s[1])
    };
    let (from, to) = (screen(start), screen(wanted));
    h.drag_at(from);
    h.run_steps(2);
    for i in 1..=15 {
        h.hover_at(from + (to - from) * (i as f32 / 15.0));
        h.run_steps(1);
    }
    h.drop_at(to);
    h.run_steps(60);

    let app = h.state();
    let goal = app.doc.goals[k];
    assert!(
        (goal.position - start).length() > 0.05,
        "the goal did not move: {start} -> {}",
        goal.position
    );
    let effector = app.doc.world()[hand].translation;
    assert!(
        (effector - goal.position).length() < 1e-4,
        "the hand did not reach its goal: {effector} vs {}",
        goal.position
    );
    assert_eq!(app.doc.selection, Selection::Goal(k));
}

#[test]
fn a_bad_file_shows_an_error_and_keeps_the_rig() {
    let dir = tempfile::tempdir().expect("tempdir");
    let bad = dir.path().join("broken.glb");
    std::fs::write(&bad, b"glTF\x02\x00\x00\x00garbage").expect("write");
    let mut h = harness();
    h.run_steps(3);
    let before = h.state().doc.name.clone();
    let joints = h.state().doc.rig().len();
    h.state_mut().apply(Command::Open(bad.clone()));
    h.state_mut().wait_for_load();
    h.run_steps(3);
    let app = h.state();
    assert_eq!(app.doc.name, before);
    assert_eq!(app.doc.rig().len(), joints);
    let err = app.messages.error.clone().expect("an error is shown");
    assert!(err.contains("broken.glb"), "{err}");
    // it is on screen, and can be dismissed
    let _ = h.get_by_label_contains("broken.glb");
    h.get_by_label("Dismiss").click();
    h.run_steps(3);
    assert!(h.state().messages.error.is_none());
}

#[test]
fn goals_panel_adds_snaps_and_removes() {
    let mut h = harness();
    h.run_steps(3);
    let n = h.state().doc.goals.len();
    let head = h.state().doc.rig().find("head").expect("head");
    h.state_mut().apply(Command::AddGoal { effector: head });
    h.run_steps(3);
    assert_eq!(h.state().doc.goals.len(), n + 1);
    // nod: a spot the neck alone can reach
    h.state_mut().nudge_goal(n, DVec3::new(0.0, -0.015, 0.04));
    h.run_steps(40);
    let app = h.state();
    let g = app.doc.goals[n];
    assert!((app.doc.world()[head].translation - g.position).length() < 1e-4);
    // with nothing selected every goal shows its details; with one selected, only that one
    h.state_mut().apply(Command::Select(Selection::None));
    h.run_steps(2);
    assert_eq!(h.query_all_by_label("remove").count(), n + 1);
    h.state_mut().apply(Command::Select(Selection::Goal(n)));
    h.run_steps(2);
    assert_eq!(h.query_all_by_label("remove").count(), 1);
}

#[test]
fn every_shared_rig_opens_in_the_window() {
    let Some(dir) = crate::common::shared_or_skip("gltf") else {
        return;
    };
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(&dir)
        .expect("readable")
        .flatten()
        .flat_map(|e| std::fs::read_dir(e.path()).into_iter().flatten().flatten())
        .map(|f| f.path())
        .filter(|p| {
            matches!(
                p.extension().and_then(|x| x.to_str()),
                Some("gltf" | "glb" | "vrm")
            )
        })
        .collect();
    files.sort();
    assert_eq!(files.len(), 13);
    let mut h = harness();
    h.run_steps(2);
    for f in files {
        h.state_mut().apply(Command::Open(f.clone()));
        h.state_mut().wait_for_load();
        h.run_steps(3);
        let app = h.state();
        assert!(
            app.messages.error.is_none(),
            "{}: {:?}",
            f.display(),
            app.messages.error
        );
        let name = f.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        assert_eq!(app.doc.name, name);
        // drag the first goal a little, if the rig got one, and let IK run
        if !app.doc.goals.is_empty() {
            h.state_mut().nudge_goal(0, DVec3::new(0.01, 0.0, 0.0));
            h.run_steps(5);
            assert!(
                h.state().doc.q.iter().all(|v| v.is_finite()),
                "{}",
                f.display()
            );
        }
    }
    // they all went into the recent-files list (newest first, at most 8)
    assert_eq!(h.state().files.recent.len(), 8);
}

#[test]
fn the_app_idles_once_the_goals_are_met() {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 720.0))
        .with_max_steps(200)
        .wgpu()
        .build_eframe(|cc| PlaygroundApp::new(cc, AppOptions::default()));
    // after start-up nothing moves: the app stops asking for frames
    let steps = h
        .try_run()
        .expect("the app keeps repainting although nothing moves");
    assert!(steps < 20, "{steps} frames to settle at start-up");
    // a goal move makes it chase, converge, and go idle again
    h.state_mut().nudge_goal(0, DVec3::new(-0.05, -0.05, 0.05));
    let steps = h
        .try_run()
        .expect("the app keeps repainting after converging");
    assert!(h.state().stats.converged, "{:?}", h.state().stats);
    assert!(steps >= 1);
    // an unreachable goal: it settles, and goes idle too
    h.state_mut().nudge_goal(0, DVec3::new(3.0, 0.0, 0.0));
    h.try_run()
        .expect("the app keeps repainting while settled short of an unreachable goal");
    let app = h.state();
    assert!(
        app.stats.stalled && app.chase.is_unreachable(0),
        "{:?}",
        app.stats
    );
}

/// The goals panel's "pole" button adds a pole for the limb (on the elbow, rooted at the
/// shoulder, one level down); moving the pole turns the elbow towards it while the hand stays
/// on its goal. "pin" holds a goal: it can no longer be moved.
#[test]
fn goals_panel_adds_a_pole_that_turns_the_elbow_and_pins_goals() {
    let mut h = harness();
    h.run_steps(3);
    let rig = h.state().doc.rig().clone();
    let (hand, elbow, shoulder) = (
        rig.find("hand_l").expect("hand_l"),
        rig.find("elbow_l").expect("elbow_l"),
        rig.find("shoulder_l").expect("shoulder_l"),
    );
    let k = h
        .state()
        .doc
        .goals
        .iter()
        .position(|g| g.effector == hand)
        .expect("a default goal on hand_l");
    let n = h.state().doc.goals.len();
    // bend the arm a little first, so the limb has a plane
    h.state_mut().nudge_goal(k, DVec3::new(-0.12, -0.05, 0.12));
    h.run_steps(40);
    h.query_all_by_label("pole")
        .nth(k)
        .expect("a pole button per goal")
        .click();
    h.run_steps(3);
    let app = h.state();
    assert_eq!(app.doc.goals.len(), n + 1);
    let p = app.doc.goals[n];
    assert!(p.pole && p.effector == elbow && p.priority == 1, "{p:?}");
    assert_eq!(p.root, Some(shoulder));
    // swing the pole to behind the shoulder–hand line and let the rig chase
    let w = app.doc.world().to_vec();
    let target = app.doc.goals[k].position;
    let a = w[shoulder].translation;
    let u = (w[hand].translation - a).normalize();
    let side = DVec3::new(0.0, 0.0, -1.0);
    let side = (side - u * side.dot(u)).normalize();
    let pole = a + u * 0.2 + side * 0.5;
    h.state_mut().apply(Command::MoveGoal {
        goal: n,
        position: pole,
    });
    h.run_steps(200);
    let app = h.state();
    let w = app.doc.world();
    assert!(
        (w[hand].translation - target).length() < 1e-4,
        "the hand left its goal"
    );
    let a = w[shoulder].translation;
    let u = (w[hand].translation - a).normalize();
    let off = |p: DVec3| (p - a) - u * (p - a).dot(u);
    let angle = off(w[elbow].translation).angle_between(off(pole));
    assert!(angle < 2e-2, "elbow {angle} rad off the pole's side");
    // pin the hand's goal: moving it is refused
    h.state_mut().apply(Command::Select(Selection::Goal(k)));
    h.run_steps(2);
    h.query_all_by_label("pin")
        .next()
        .expect("the selected goal's pin checkbox")
        .click();
    h.run_steps(3);
    assert!(h.state().doc.goals[k].pinned);
    let before = h.state().doc.goals[k].position;
    h.state_mut().nudge_goal(k, DVec3::new(0.1, 0.0, 0.0));
    assert_eq!(h.state().doc.goals[k].position, before);
}

/// The solver panel shows the chosen method's own parameters, and says when the method cannot
/// solve the current goals (two-bone with the humanoid's four effectors); changing a parameter
/// reaches the solver the app runs.
#[test]
fn solver_panel_shows_each_methods_parameters_and_refusals() {
    let mut h = harness();
    h.run_steps(3);
    let shown =
        |h: &Harness<'static, PlaygroundApp>, label: &str| h.query_all_by_label(label).count() > 0;
    assert!(shown(&h, "rest bias") && shown(&h, "initial damping"));
    for (method, label) in [
        (Method::Dls, "null-space gain"),
        (Method::Pinv, "σ cut-off"),
        (Method::Sdls, "γ max"),
        (Method::Jt, "max step"),
        (Method::Ccd, "extrapolate"),
    ] {
        let mut s = h.state().settings.clone();
        s.method = method;
        h.state_mut().apply(Command::SetSolverSettings(s));
        h.run_steps(3);
        assert!(shown(&h, label), "{method}: no '{label}'");
        assert!(!shown(&h, "rest bias"), "{method} shows lm's parameters");
        assert!(
            h.state().messages.error.is_none(),
            "{method}: {:?}",
            h.state().messages.error
        );
    }
    let mut s = h.state().settings.clone();
    s.method = Method::TwoBone;
    h.state_mut().apply(Command::SetSolverSettings(s));
    h.run_steps(3);
    let refusal = h
        .query_all(egui_kittest::kittest::by().label_contains("two-bone cannot solve these goals"))
        .count();
    assert_eq!(refusal, 1, "the panel must say why two-bone cannot run");
    // back to lm with a rest bias: the app's solver is rebuilt with it
    let mut s = h.state().settings.clone();
    s.method = Method::Lm;
    s.params.lm.rest_bias = 0.3;
    h.state_mut().apply(Command::SetSolverSettings(s));
    h.run_steps(3);
    assert_eq!(h.state().settings.params.lm.rest_bias, 0.3);
}

/// Ctrl+Z undoes joint edits, goal moves and goal changes one step at a time (pose included),
/// Ctrl+Shift+Z redoes them; a drag's many moves are one step.
#[test]
fn undo_and_redo_joint_edits_goal_moves_and_goal_changes() {
    use egui::{Key, Modifiers};
    let mut h = harness();
    h.run_steps(3);
    let rig = h.state().doc.rig().clone();
    let elbow = rig.find("elbow_l").expect("elbow_l");
    let q0 = h.state().doc.q.clone();
    let g0 = h.state().doc.goals[0].position;
    let n0 = h.state().doc.goals.len();
    // a drag: many small moves of goal 0, one undo step
    for _ in 0..10 {
        h.state_mut().nudge_goal(0, DVec3::new(0.005, 0.0, 0.005));
        h.run_steps(1);
    }
    h.run_steps(20);
    let q1 = h.state().doc.q.clone();
    let g1 = h.state().doc.goals[0].position;
    assert!((g1 - g0).length() > 0.05 && q1 != q0);
    // a joint edit and a goal change
    h.state_mut().apply(Command::SetLocked {
        joint: elbow,
        locked: true,
    });
    h.state_mut().apply(Command::AddGoal { effector: elbow });
    h.run_steps(2);
    assert_eq!(h.state().doc.goals.len(), n0 + 1);

    let undo = |h: &mut Harness<'static, PlaygroundApp>| {
        h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
        h.run_steps(1);
    };
    undo(&mut h);
    assert_eq!(h.state().doc.goals.len(), n0, "the added goal is gone");
    assert!(h.state().doc.locked[elbow]);
    undo(&mut h);
    assert!(!h.state().doc.locked[elbow], "the lock is undone");
    undo(&mut h);
    let app = h.state();
    assert_eq!(app.doc.goals[0].position, g0, "the whole drag is one step");
    assert_eq!(app.doc.q, q0, "and the pose it made is undone with it");
    // redo all three
    for _ in 0..3 {
        h.key_press_modifiers(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
        h.run_steps(1);
    }
    let app = h.state();
    assert_eq!(app.doc.goals[0].position, g1);
    assert!(app.doc.locked[elbow]);
    assert_eq!(app.doc.goals.len(), n0 + 1);
    // a new edit clears what could be redone
    h.state_mut().apply(Command::Undo);
    h.state_mut().apply(Command::SetGoalWeight {
        goal: 0,
        weight: 2.0,
    });
    assert!(!h.state().history.can_redo());
}

/// Undoing a joint-kind edit puts the rig itself back (kind, axis, limits, and the pose).
#[test]
fn undo_restores_a_joint_kind_edit() {
    use ik_playground::kinematics::{JointKind, Limits};
    let mut h = harness();
    h.run_steps(3);
    let before = h.state().doc.rig().clone();
    let q0 = h.state().doc.q.clone();
    let elbow = before.find("elbow_l").expect("elbow_l");
    h.state_mut().apply(Command::SetJointKind {
        joint: elbow,
        kind: JointKind::Prismatic {
            axis: DVec3::X,
            limits: Some(Limits { lo: -0.1, hi: 0.1 }),
        },
    });
    h.run_steps(2);
    assert!(matches!(
        h.state().doc.rig().joint(elbow).kind,
        JointKind::Prismatic { .. }
    ));
    h.state_mut().apply(Command::Undo);
    h.run_steps(2);
    let app = h.state();
    assert_eq!(app.doc.rig().joint(elbow).kind, before.joint(elbow).kind);
    assert_eq!(app.doc.rig().dof_count(), before.dof_count());
    assert_eq!(app.doc.q, q0);
}

/// Save As writes the posed rig; reopening it in the app gives the same pose. Saving over the
/// file the rig came from is refused with a message and leaves that file as it was.
#[test]
fn save_as_writes_the_posed_rig_and_never_the_source() {
    let dir = tempfile::tempdir().expect("temp dir");
    let mut h = harness();
    h.run_steps(3);
    h.state_mut().nudge_goal(0, DVec3::new(-0.1, -0.1, 0.1));
    h.run_steps(40);
    let q = h.state().doc.q.clone();
    let out = dir.path().join("posed.glb");
    h.state_mut().apply(Command::SaveAs(out.clone()));
    h.run_steps(2);
    assert!(
        h.state().messages.error.is_none(),
        "{:?}",
        h.state().messages.error
    );
    assert!(h
        .state()
        .messages
        .notice
        .as_deref()
        .is_some_and(|n| n.contains("posed.glb")));
    h.state_mut().apply(Command::Open(out.clone()));
    h.state_mut().wait_for_load();
    h.run_steps(2);
    let app = h.state();
    assert_eq!(app.doc.name, "posed.glb");
    assert_eq!(app.doc.q.len(), q.len());
    for (a, b) in app.doc.q.iter().zip(&q) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
    // now the document's source is posed.glb: saving over it is refused
    let before = std::fs::read(&out).expect("reads");
    h.state_mut().apply(Command::SaveAs(out.clone()));
    h.run_steps(2);
    let err = h.state().messages.error.clone().unwrap_or_default();
    assert!(err.contains("the file the rig came from"), "{err}");
    assert_eq!(std::fs::read(&out).expect("reads"), before);
    // the pose as JSON
    let pose = dir.path().join("pose.json");
    h.state_mut().apply(Command::ExportPose(pose.clone()));
    let text = std::fs::read_to_string(&pose).expect("written");
    assert!(text.contains("ik-playground-pose/1"));
}

/// File → Save (Ctrl+S) overwrites the source only after asking: Cancel leaves it alone,
/// Overwrite writes the posed rig over it (and it reloads in that pose); a built-in rig has no
/// file, so the item is greyed out.
#[test]
fn save_overwrites_the_source_only_when_the_user_confirms() {
    let dir = tempfile::tempdir().expect("temp dir");
    let src = dir.path().join("mine.glb");
    let mut h = harness();
    h.run_steps(3);
    // a file of the user's: the humanoid saved once
    h.state_mut().apply(Command::SaveAs(src.clone()));
    h.state_mut().apply(Command::Open(src.clone()));
    h.state_mut().wait_for_load();
    h.run_steps(3);
    let original = std::fs::read(&src).expect("reads");
    h.state_mut().nudge_goal(0, DVec3::new(-0.1, -0.1, 0.1));
    h.run_steps(40);
    let q = h.state().doc.q.clone();

    // Ctrl+S asks; Cancel keeps the file
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    h.run_steps(2);
    assert_eq!(
        h.state().files.confirm_overwrite.as_deref(),
        Some(src.as_path())
    );
    h.get_by_label("Overwrite the source file?");
    h.get_by_label("Cancel").click();
    h.run_steps(2);
    assert!(h.state().files.confirm_overwrite.is_none());
    assert_eq!(std::fs::read(&src).expect("reads"), original);

    // File → Save… then Overwrite writes it
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label("Save (Ctrl+S)…").click();
    h.run_steps(2);
    h.get_by_label("Overwrite").click();
    h.run_steps(2);
    assert!(
        h.state().messages.error.is_none(),
        "{:?}",
        h.state().messages.error
    );
    assert_ne!(std::fs::read(&src).expect("reads"), original);
    h.state_mut().apply(Command::Open(src.clone()));
    h.state_mut().wait_for_load();
    h.run_steps(2);
    for (a, b) in h.state().doc.q.iter().zip(&q) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }

    // a built-in rig: no file to save over
    h.state_mut().apply(Command::OpenBuiltin("humanoid".into()));
    h.run_steps(2);
    h.get_by_label("File").click();
    h.run_steps(2);
    assert!(h
        .get_by_label("Save (Ctrl+S)…")
        .accesskit_node()
        .is_disabled());
}

/// The session (rig, pose, locks, goals, camera, solver settings) survives a restart: what the
/// app hands eframe's storage, serialised and read back, restores the same state in a new app.
#[test]
fn the_session_is_restored_after_a_restart() {
    let mut h = harness();
    h.run_steps(3);
    h.state_mut()
        .apply(Command::OpenBuiltin("arm7".to_string()));
    h.run_steps(3);
    h.state_mut().nudge_goal(0, DVec3::new(0.05, -0.05, 0.02));
    let mut s = h.state().settings.clone();
    s.method = Method::Dls;
    s.iterations_per_frame = 13;
    h.state_mut().apply(Command::SetSolverSettings(s));
    h.run_steps(30);
    h.state_mut().viewport.camera.yaw = 1.234;
    let saved = h.state().session();
    let text = serde_json::to_string(&saved).expect("serialises");
    let back: ik_playground::app::Session = serde_json::from_str(&text).expect("reads back");

    let mut h2 = harness();
    h2.run_steps(2);
    h2.state_mut().restore_session(back);
    h2.state_mut().wait_for_load();
    h2.run_steps(2);
    let (a, b) = (h.state(), h2.state());
    assert_eq!(b.doc.name, "arm7");
    assert_eq!(b.doc.goals.len(), a.doc.goals.len());
    assert_eq!(b.doc.goals[0].position, a.doc.goals[0].position);
    assert_eq!(b.settings.method, Method::Dls);
    assert_eq!(b.settings.iterations_per_frame, 13);
    assert!((b.viewport.camera.yaw - 1.234).abs() < 1e-6);
    for (x, y) in a.doc.q.iter().zip(&b.doc.q) {
        assert!((x - y).abs() < 1e-9);
    }
    // a session whose rig is gone leaves the app as it was, with a message
    let mut h3 = harness();
    h3.run_steps(2);
    h3.state_mut().restore_session(ik_playground::app::Session {
        file: Some(std::path::PathBuf::from("/nonexistent/rig.glb")),
        ..Default::default()
    });
    h3.state_mut().wait_for_load();
    assert_eq!(h3.state().doc.name, "humanoid");
    assert!(h3.state().messages.error.is_some());
}

/// A file's animation as the starting pose: the Animation panel lists the clips; "Use as pose"
/// poses the rig as the clip at the chosen time (undoable).
#[test]
fn an_animation_clip_becomes_the_starting_pose() {
    let Some(path) = crate::common::shared_or_skip("gltf/CesiumMan/CesiumMan.glb") else {
        return;
    };
    let mut h = harness();
    h.run_steps(2);
    h.state_mut().apply(Command::Open(path.to_path_buf()));
    h.state_mut().wait_for_load();
    h.run_steps(3);
    assert!(
        !h.state().doc.clips.is_empty(),
        "CesiumMan has a walk cycle"
    );
    let q0 = h.state().doc.q.clone();
    let clip = h.state().doc.clips[0].index;
    h.state_mut()
        .apply(Command::PoseFromAnimation { clip, time: 0.5 });
    h.run_steps(2);
    assert!(
        h.state().messages.error.is_none(),
        "{:?}",
        h.state().messages.error
    );
    let q1 = h.state().doc.q.clone();
    let moved = q0
        .iter()
        .zip(&q1)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(moved > 0.05, "the pose did not change ({moved})");
    h.get_by_label("Use as pose").click();
    h.run_steps(2);
    h.state_mut().apply(Command::Undo);
    h.state_mut().apply(Command::Undo);
    assert_eq!(h.state().doc.q, q0);
}

/// The window never blocks on a file: a session whose last rig is a FIFO, or `/dev/zero`, shows
/// a message at once and keeps the default rig (the UI thread never reads it).
#[cfg(unix)]
#[test]
fn a_session_on_a_fifo_or_a_device_never_blocks_the_window() {
    let dir = tempfile::tempdir().expect("tempdir");
    let fifo = dir.path().join("rig.glb");
    let c = std::ffi::CString::new(fifo.display().to_string()).expect("path");
    // SAFETY: a valid C string.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    for (path, needle) in [(fifo.clone(), "FIFO"), ("/dev/zero".into(), "device")] {
        let mut h = harness();
        h.run_steps(2);
        let t0 = std::time::Instant::now();
        h.state_mut().restore_session(ik_playground::app::Session {
            file: Some(path),
            q: vec![0.0; 3],
            ..Default::default()
        });
        // frames go on while the file is looked at
        h.run_steps(3);
        h.state_mut().wait_for_load();
        h.run_steps(2);
        assert!(t0.elapsed() < std::time::Duration::from_secs(5), "blocked");
        let app = h.state();
        assert_eq!(app.doc.name, "humanoid");
        let err = app.messages.error.clone().expect("a message");
        assert!(err.contains(needle), "{err}");
    }
}

/// Loading shows its progress and can be cancelled; the current rig stays usable meanwhile.
#[test]
fn a_load_in_progress_is_shown_and_can_be_cancelled() {
    let Some(path) = crate::common::shared_or_skip("gltf/Fox/Fox.glb") else {
        return;
    };
    let mut h = harness();
    h.run_steps(2);
    h.state_mut().apply(Command::Open(path.to_path_buf()));
    let status = h.state().files.loading.as_ref().map(|l| l.status());
    assert!(
        status
            .as_deref()
            .is_some_and(|s| s.contains("loading Fox.glb")),
        "the load runs off the UI thread: {status:?}"
    );
    h.run_steps(1);
    if h.state().files.loading.is_some() {
        // (a fast machine may have finished already)
        let _ = h.get_by_label_contains("loading Fox.glb");
        let _ = h.get_by_label("Cancel");
    }
    // cancelled before its result is taken: the rig stays
    h.state_mut().apply(Command::OpenBuiltin("planar2".into()));
    h.state_mut().apply(Command::Open(path.to_path_buf()));
    h.state_mut().apply(Command::CancelLoad);
    std::thread::sleep(std::time::Duration::from_millis(300));
    h.run_steps(3);
    assert!(h.state().files.loading.is_none());
    assert_eq!(h.state().doc.name, "planar2", "cancelled: the rig stays");
    // opened again and waited for, it loads
    h.state_mut().apply(Command::Open(path.to_path_buf()));
    h.state_mut().wait_for_load();
    assert_eq!(h.state().doc.name, "Fox.glb");
}

/// A saved session is checked field by field: a camera at 1e30, a NaN pitch, a pose of 1e308 are
/// dropped with a message, and what is saved back is valid.
#[test]
fn a_session_out_of_range_is_dropped_field_by_field() {
    let mut h = harness();
    h.run_steps(2);
    let camera = ik_playground::render::Camera {
        distance: 1e30,
        pitch: f32::NAN,
        ..Default::default()
    };
    let dofs = h.state().doc.rig().dof_count();
    h.state_mut().restore_session(ik_playground::app::Session {
        builtin: Some("arm7".into()),
        q: vec![1e308; 7],
        camera: Some(camera),
        ..Default::default()
    });
    h.run_steps(2);
    let app = h.state();
    assert_eq!(app.doc.name, "arm7");
    let warning = app.messages.warning.clone().expect("a message");
    assert!(
        warning.contains("pose") && warning.contains("camera"),
        "{warning}"
    );
    assert!(app.viewport.camera.check().is_ok());
    assert!(app.doc.q.iter().all(|v| v.abs() < 10.0));
    let back = app.session();
    assert!(back.camera.is_some_and(|c| c.check().is_ok()));
    assert!(back.q.iter().all(|v| v.is_finite() && v.abs() < 10.0));
    let _ = dofs;
}

/// `--dump-state` aimed at the rig (or any file the rig refers to) never writes over it.
#[test]
fn the_state_dump_never_writes_over_the_rig() {
    let dir = tempfile::tempdir().expect("tempdir");
    let rig = dir.path().join("arm7.gltf");
    let b = ik_playground::io::builtin::builtin("arm7").expect("arm7");
    std::fs::write(&rig, b.gltf).expect("write");
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 720.0))
        .wgpu()
        .build_eframe(|cc| {
            PlaygroundApp::new(
                cc,
                AppOptions {
                    rig: Some(rig.clone()),
                    dump_state: Some(rig.clone()),
                    ..AppOptions::default()
                },
            )
        });
    h.state_mut().wait_for_load();
    h.state_mut().nudge_goal(0, DVec3::new(0.02, 0.0, 0.0));
    for _ in 0..5 {
        // past the dump's 100 ms interval
        std::thread::sleep(std::time::Duration::from_millis(120));
        h.run_steps(1);
    }
    assert_eq!(std::fs::read_to_string(&rig).expect("read"), b.gltf);
    let err = h.state().messages.error.clone().expect("a message");
    assert!(
        err.contains("the file the rig came from") || err.contains("the file being loaded"),
        "{err}"
    );
}
