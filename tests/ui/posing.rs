//! Posing characters in the real window (egui_kittest, wgpu on whatever adapter is present — a
//! CPU one in CI): what an animator does with the mouse — grabbing a childless bone by its tip,
//! dragging a hand that moves only its arm, a pole that turns the elbow, removing goals, goals
//! out of reach, kind changes, rotation rings, snapping, plane lock, mirroring, help, framing.
//! Third-party characters are read from `../shared/gltf` (beside the project, read-only).
#![cfg(feature = "gui")]

use std::path::PathBuf;

use egui_kittest::kittest::{NodeT, Queryable};
use egui_kittest::Harness;
use glam::{DQuat, DVec3};
use ik_playground::app::{Command, GoalMode, PlaygroundApp, Selection};
use ik_playground::ik::body::{self, Role};
use ik_playground::kinematics::{forward_kinematics, JointKind};
use ik_playground::render::palette;
use ik_playground::render::PickTarget;

type H = Harness<'static, PlaygroundApp>;

use crate::common::{drag, open, screen, shared_or_skip};

fn harness() -> H {
    let mut h = crate::common::harness(1280.0, 800.0);
    h.run_steps(3);
    h
}

fn open_builtin(h: &mut H, name: &str) {
    h.state_mut().apply(Command::OpenBuiltin(name.to_string()));
    h.state_mut().wait_for_load();
    h.run_steps(8);
}

fn goal_with_role(app: &PlaygroundApp, role: Role) -> usize {
    app.doc
        .goals
        .iter()
        .position(|g| g.role == role && !g.pole)
        .unwrap_or_else(|| panic!("no {} goal", role.name()))
}

/// The height of the rig's joints at the current pose (its largest extent).
fn extent(app: &PlaygroundApp) -> f64 {
    let w = app.doc.world();
    let (lo, hi) = w.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), t| (lo.min(t.translation), hi.max(t.translation)),
    );
    (hi - lo).max_element()
}

fn dofs_of(app: &PlaygroundApp, joints: &[usize]) -> Vec<usize> {
    let rig = app.doc.rig();
    joints.iter().flat_map(|&j| rig.dof_range(j)).collect()
}

/// CesiumMan's arm bones are leaves (no end bones): the hand's goal grabs the forearm's tip,
/// not its pivot, and dragging it bends that arm only — the spine, the other arm and the legs
/// keep their values — with the chain drawn highlighted while it is dragged.
#[test]
fn a_leaf_bone_is_grabbed_by_its_tip_and_a_drag_moves_only_its_arm() {
    let Some(file) = shared_or_skip("gltf/CesiumMan/CesiumMan.glb") else {
        return;
    };
    let mut h = harness();
    open(&mut h, &file);
    let app = h.state();
    let k = goal_with_role(app, Role::HandLeft);
    let g = app.doc.goals[k];
    let rig = app.doc.rig();
    assert!(
        rig.children(g.effector).is_empty(),
        "the hand's effector should be a leaf"
    );
    let height = extent(app);
    let pivot = app.doc.world()[g.effector].translation;
    let grabbed = app.doc.world()[g.effector].transform_point3(g.point);
    assert!(
        (grabbed - pivot).length() > 0.05 * height,
        "the goal sits on the pivot: {grabbed} vs {pivot}"
    );
    assert!((g.position - grabbed).length() < 1e-9);
    let movers = body::chain_movers(rig, g.effector, g.root);
    assert!(
        (2..=4).contains(&movers.len()),
        "an arm's chain, not the body: {movers:?}"
    );
    let moving = dofs_of(app, &movers);
    let q0 = app.doc.q.clone();

    // towards the body and down by a tenth of the height: reachable by the arm alone
    let inward = DVec3::new(-grabbed.x.signum(), 0.0, 0.0);
    let wanted = grabbed + (inward * 0.6 + DVec3::new(0.0, -0.5, 0.3)) * 0.15 * height;
    let (from, to) = (screen(&h, grabbed), screen(&h, wanted));
    drag(&mut h, from, to, 12, false);
    let chain_bones = h
        .state()
        .viewport
        .scene()
        .meshes
        .iter()
        .flatten()
        .filter(|m| m.colour == palette::BONE_CHAIN)
        .count();
    assert!(
        chain_bones >= movers.len() - 1,
        "the dragged chain is not highlighted ({chain_bones} bones)"
    );
    h.drop_at(to);
    h.run_steps(120);
    let app = h.state();
    let g = app.doc.goals[k];
    assert!(
        (g.position - grabbed).length() > 0.05 * height,
        "the goal did not move"
    );
    let tip = app.doc.world()[g.effector].transform_point3(g.point);
    assert!(
        (tip - g.position).length() < 1e-4 * height,
        "the tip did not reach its goal: {tip} vs {}",
        g.position
    );
    for (i, (a, b)) in q0.iter().zip(&app.doc.q).enumerate() {
        if !moving.contains(&i) {
            assert!(
                (a - b).abs() < 1e-12,
                "pose entry {i} outside the arm moved"
            );
        }
    }
    assert!(
        moving.iter().any(|&i| (q0[i] - app.doc.q[i]).abs() > 1e-3),
        "the arm did not move"
    );
    let chain_bones = app
        .viewport
        .scene()
        .meshes
        .iter()
        .flatten()
        .filter(|m| m.colour == palette::BONE_CHAIN)
        .count();
    assert_eq!(chain_bones, 0, "the highlight outlives the drag");
}

/// The built-in humanoid keeps its listed effectors (hands, feet and head); the shared
/// characters get both hands, both feet and a head, none crowding another, the head's goal
/// off until switched on; RobotExpressive's IK-control bones (`Foot.L`, `PoleTarget.L`,
/// children of its root outside the legs) never get one.
#[test]
fn default_goals_are_hands_feet_and_head_and_never_control_bones() {
    let mut h = harness();
    let roles = |app: &PlaygroundApp| -> Vec<Role> {
        let mut r: Vec<Role> = app.doc.goals.iter().map(|g| g.role).collect();
        r.sort_by_key(|r| r.name());
        r
    };
    let spacing = |app: &PlaygroundApp| {
        let w = app.doc.world();
        let pts: Vec<DVec3> = app
            .doc
            .goals
            .iter()
            .map(|g| w[g.effector].transform_point3(g.point))
            .collect();
        let mut least = f64::INFINITY;
        for (i, a) in pts.iter().enumerate() {
            for b in &pts[i + 1..] {
                least = least.min((*a - *b).length());
            }
        }
        least / extent(app)
    };
    assert_eq!(
        roles(h.state()),
        vec![
            Role::FootLeft,
            Role::FootRight,
            Role::HandLeft,
            Role::HandRight,
            Role::Head
        ],
        "the built-in humanoid's goals (its listed effectors)"
    );
    // the head's goal waits off; the hands' and feet's are on
    let on = |app: &PlaygroundApp| -> bool {
        app.doc
            .goals
            .iter()
            .all(|g| g.enabled == (g.role != Role::Head))
    };
    assert!(on(h.state()), "only the head's goal starts off");
    for file in [
        "CesiumMan/CesiumMan.glb",
        "RiggedFigure/RiggedFigure.glb",
        "Cryptovoxels_VRM/cryptovoxels.vrm",
        "RobotExpressive/RobotExpressive.glb",
        "Fox/Fox.glb",
    ] {
        let Some(path) = shared_or_skip(&format!("gltf/{file}")) else {
            continue;
        };
        open(&mut h, &path);
        let app = h.state();
        let r = roles(app);
        for want in [
            Role::HandLeft,
            Role::HandRight,
            Role::FootLeft,
            Role::FootRight,
            Role::Head,
        ] {
            assert!(r.contains(&want), "{file}: no {} goal: {r:?}", want.name());
        }
        assert!(on(app), "{file}: only the head's goal starts off");
        assert!(
            spacing(app) >= 0.05,
            "{file}: goals crowd ({})",
            spacing(app)
        );
        let names: Vec<&str> = app
            .doc
            .goals
            .iter()
            .map(|g| app.doc.rig().joint(g.effector).name.as_str())
            .collect();
        for control in ["Foot.L", "Foot.R", "PoleTarget.L", "PoleTarget.R"] {
            assert!(!names.contains(&control), "{file}: {control} got a goal");
        }
        // the feet are on the legs: their chains never reach above the hips
        for role in [Role::FootLeft, Role::FootRight] {
            let g = app.doc.goals[goal_with_role(app, role)];
            let movers = body::chain_movers(app.doc.rig(), g.effector, g.root);
            assert!(
                (2..=4).contains(&movers.len()),
                "{file}: {} moves {} joints",
                role.name(),
                movers.len()
            );
        }
    }
}

/// The elbow and the pole: after the hand is moved, the goals panel's "pole" button adds a
/// pole; dragging that pole with the mouse from beside the elbow to well below it turns the
/// elbow towards it while the hand stays on its goal, and then the window goes idle
/// (converged, not "solving").
#[test]
fn dragging_the_pole_turns_the_elbow_and_the_chase_goes_idle() {
    let mut h = harness();
    let rig = h.state().doc.rig().clone();
    let (hand, elbow, shoulder) = (
        rig.find("hand_l").expect("hand_l"),
        rig.find("elbow_l").expect("elbow_l"),
        rig.find("shoulder_l").expect("shoulder_l"),
    );
    let k = goal_with_role(h.state(), Role::HandLeft);
    // bend the arm with the mouse first
    let start = h.state().doc.goals[k].position;
    let bent = start + DVec3::new(-0.2, -0.1, 0.15);
    let (a, b) = (screen(&h, start), screen(&h, bent));
    drag(&mut h, a, b, 10, true);
    h.run_steps(30);
    let n = h.state().doc.goals.len();
    h.query_all_by_label("pole")
        .nth(k)
        .expect("a pole button per goal")
        .click();
    h.run_steps(3);
    assert_eq!(h.state().doc.goals.len(), n + 1);
    let pole = h.state().doc.goals[n];
    assert!(pole.pole && pole.effector == elbow, "{pole:?}");
    let off = |w: &[glam::DAffine3], p: DVec3| {
        let a = w[shoulder].translation;
        let u = (w[hand].translation - a).normalize();
        (p - a) - u * (p - a).dot(u)
    };
    let w0 = h.state().doc.world().to_vec();
    let elbow_before = off(&w0, w0[elbow].translation);
    let target = h.state().doc.goals[k].position;

    // drag the pole's handle down, well below the shoulder–hand line
    let from = screen(&h, pole.position);
    let to = screen(&h, pole.position + DVec3::new(0.0, -0.6, 0.0));
    drag(&mut h, from, to, 15, true);
    let app = h.state();
    let moved = app.doc.goals[n].position;
    assert!(
        (moved - pole.position).length() > 0.2,
        "the pole's handle did not move: {} -> {moved}",
        pole.position
    );
    let steps = h
        .try_run()
        .expect("the window keeps repainting after the pole has turned the elbow");
    assert!(steps > 0);
    let app = h.state();
    assert!(app.stats.converged, "{:?}", app.stats);
    let w = app.doc.world();
    assert!(
        (w[hand].translation - target).length() < 1e-4,
        "the hand left its goal"
    );
    let elbow_after = off(w, w[elbow].translation);
    let pole_side = off(w, moved);
    assert!(
        elbow_after.angle_between(pole_side) < 2e-2,
        "the elbow is {} rad off the pole's side",
        elbow_after.angle_between(pole_side)
    );
    assert!(
        elbow_after.angle_between(elbow_before) > 0.3,
        "the elbow hardly turned ({} rad)",
        elbow_after.angle_between(elbow_before)
    );
}

/// Runs frames until the chase is idle (converged or settled), at most 600.
fn settle(h: &mut H, what: &str) {
    for _ in 0..600 {
        h.run_steps(1);
        if !h.state().chase.is_active() {
            h.run_steps(2);
            return;
        }
    }
    panic!(
        "{what}: the chase did not go idle in 600 frames: {:?}",
        h.state().stats
    );
}

/// The user's order: a pole is added and the chase is left to settle (idle, converged); only
/// then is the pole's handle dragged about 200 px down. The elbow swings toward it while the
/// hand stays — for a position hand and for a pose-mode hand.
#[test]
fn a_pole_moved_after_the_chase_settled_swings_the_elbow() {
    for pose_mode in [false, true] {
        let mut h = harness();
        let rig = h.state().doc.rig().clone();
        let (hand, elbow, shoulder) = (
            rig.find("hand_l").expect("hand_l"),
            rig.find("elbow_l").expect("elbow_l"),
            rig.find("shoulder_l").expect("shoulder_l"),
        );
        let k = goal_with_role(h.state(), Role::HandLeft);
        let start = h.state().doc.goals[k].position;
        let bent = start + DVec3::new(-0.2, -0.1, 0.15);
        let (a, b) = (screen(&h, start), screen(&h, bent));
        drag(&mut h, a, b, 10, true);
        settle(&mut h, "the hand's drag");
        if pose_mode {
            // the hand's orientation held where it is now
            h.state_mut().apply(Command::SetGoalMode {
                goal: k,
                mode: GoalMode::Pose,
            });
            settle(&mut h, "the pose mode");
        }
        let n = h.state().doc.goals.len();
        h.query_all_by_label("pole")
            .nth(k)
            .expect("a pole button per goal")
            .click();
        settle(&mut h, "the new pole");
        assert!(h.state().stats.converged, "{:?}", h.state().stats);
        assert!(
            !h.state().chase.is_active(),
            "idle before the pole is moved"
        );
        let pole = h.state().doc.goals[n];
        assert!(pole.pole && pole.effector == elbow, "{pole:?}");
        let off = |w: &[glam::DAffine3], p: DVec3| {
            let a = w[shoulder].translation;
            let u = (w[hand].translation - a).normalize();
            (p - a) - u * (p - a).dot(u)
        };
        let w0 = h.state().doc.world().to_vec();
        let elbow_before = off(&w0, w0[elbow].translation);
        let target = w0[hand].translation;
        let from = screen(&h, pole.position);
        drag(&mut h, from, from + egui::vec2(0.0, 200.0), 15, true);
        let moved = h.state().doc.goals[n].position;
        assert!(
            (moved - pole.position).length() > 0.1,
            "the pole's handle did not move: {} -> {moved}",
            pole.position
        );
        settle(&mut h, "the elbow's swing");
        let app = h.state();
        assert!(
            app.stats.converged,
            "pose mode {pose_mode}: {:?}",
            app.stats
        );
        let w = app.doc.world();
        assert!(
            (w[hand].translation - target).length() < 1e-3,
            "pose mode {pose_mode}: the hand left its goal by {}",
            (w[hand].translation - target).length()
        );
        let elbow_after = off(w, w[elbow].translation);
        assert!(
            elbow_after.angle_between(elbow_before) > 0.3,
            "pose mode {pose_mode}: the elbow hardly turned ({} rad)",
            elbow_after.angle_between(elbow_before)
        );
        assert!(
            elbow_after.angle_between(off(w, moved)) < 0.1,
            "pose mode {pose_mode}: the elbow is {} rad off the pole's side",
            elbow_after.angle_between(off(w, moved))
        );
    }
}

/// A hand (the only limb with a goal enabled) held short of its goal by a goal on the chest is
/// marked unreachable; removing the
/// chest's goal with the panel's "remove" button restarts the chase, which clears the mark
/// and reaches the hand's goal.
#[test]
fn removing_a_goal_restarts_the_chase() {
    let mut h = harness();
    let rig = h.state().doc.rig().clone();
    let (hand, chest, spine) = (
        rig.find("hand_l").expect("hand_l"),
        rig.find("spine3").expect("spine3"),
        rig.find("spine1").expect("spine1"),
    );
    let k = goal_with_role(h.state(), Role::HandLeft);
    // a target reached only by bending the spine: lean it, arm as it is
    let mut q = h.state().doc.q.clone();
    let r = rig.dof_range(spine);
    assert_eq!(r.len(), 3, "spine1 is a ball");
    q[r.start + 2] = -0.5;
    let mut w = Vec::new();
    forward_kinematics(&rig, &q, &mut w);
    let target = w[hand].translation;
    let w0 = h.state().doc.world().to_vec();
    let reach: f64 = body::chain_movers(&rig, hand, h.state().doc.goals[k].root)
        .windows(2)
        .map(|p| (w0[p[0]].translation - w0[p[1]].translation).length())
        .sum::<f64>()
        + (w0[hand].translation - w0[rig.joint(hand).parent.expect("parent")].translation).length();
    let top = *body::chain_movers(&rig, hand, h.state().doc.goals[k].root)
        .last()
        .expect("a chain");
    assert!(
        (target - w0[top].translation).length() > reach,
        "the test's target must be out of the arm's reach"
    );
    // the other limbs' goals off: they would hold their hands and feet against the lean
    for o in 0..h.state().doc.goals.len() {
        if o != k {
            h.state_mut().apply(Command::SetGoalEnabled {
                goal: o,
                enabled: false,
            });
        }
    }
    h.state_mut().apply(Command::SetGoalChain {
        goal: k,
        root: None,
    });
    h.state_mut().apply(Command::AddGoal { effector: chest });
    let c = h.state().doc.goals.len() - 1;
    h.state_mut().apply(Command::MoveGoal {
        goal: k,
        position: target,
    });
    h.run_steps(150);
    assert!(
        h.state().chase.is_unreachable(k),
        "held by the chest, the hand's goal should be marked unreachable: {:?}",
        h.state().stats
    );
    // the chest's goal selected: its row shows its details
    h.state_mut().apply(Command::Select(Selection::Goal(c)));
    h.run_steps(2);
    h.query_all_by_label("remove")
        .next()
        .expect("the selected goal's remove button")
        .click();
    h.run_steps(2);
    assert_eq!(h.state().doc.goals.len(), c);
    assert!(
        !h.state().chase.is_unreachable(k),
        "the mark outlives the removal"
    );
    h.run_steps(120);
    let app = h.state();
    let got = app.doc.world()[hand].translation;
    assert!(
        (got - target).length() < 1e-4 && app.stats.converged,
        "the hand did not reach its goal after the chest's goal went: {got} vs {target}, {:?}",
        app.stats
    );
}

/// On every built-in rig a goal dragged far out of reach is declared unreachable within 120
/// frames at the default iterations per frame — the 120-joint tentacle included — and not while
/// the pose still moves visibly (more than half a pixel a frame).
#[test]
fn out_of_reach_is_declared_within_120_frames_on_every_builtin_rig() {
    let mut h = harness();
    for b in ik_playground::io::builtin::BUILTINS {
        let name = b.name;
        open_builtin(&mut h, name);
        let app = h.state();
        assert!(!app.doc.goals.is_empty(), "{name}: no goals");
        let g = app.doc.goals[0];
        let root = app.doc.world()[0].translation;
        let far = root + (g.position - root).normalize_or(DVec3::X) * 10.0 * extent(app).max(0.1);
        h.state_mut().apply(Command::MoveGoal {
            goal: 0,
            position: far,
        });
        let mut last: Vec<DVec3> = h
            .state()
            .doc
            .world()
            .iter()
            .map(|w| w.translation)
            .collect();
        let mut declared = None;
        for frame in 1..=120 {
            h.step();
            let app = h.state();
            let now: Vec<DVec3> = app.doc.world().iter().map(|w| w.translation).collect();
            let motion = now
                .iter()
                .zip(&last)
                .map(|(a, b)| (*a - *b).length())
                .fold(0.0, f64::max);
            last = now;
            if app.chase.is_unreachable(0) {
                let visible = 0.5 * app.viewport.world_per_pixel();
                assert!(
                    motion < visible,
                    "{name}: declared unreachable while moving {motion} a frame (half a pixel \
                     is {visible})"
                );
                declared = Some(frame);
                break;
            }
        }
        assert!(
            declared.is_some(),
            "{name}: still solving 120 frames after the goal went out of reach: {:?}",
            h.state().stats
        );
    }
}

/// Switching a bent elbow from pin to ball keeps its rotation (nothing below it moves), and
/// undo brings back the pin and the pose exactly.
#[test]
fn a_kind_change_keeps_the_rotation_and_undo_restores_it_exactly() {
    let mut h = harness();
    let rig = h.state().doc.rig().clone();
    let elbow = rig.find("elbow_l").expect("elbow_l");
    let hand = rig.find("hand_l").expect("hand_l");
    assert!(matches!(rig.joint(elbow).kind, JointKind::Revolute { .. }));
    // 105° at the elbow (within its limits), all goals off so nothing else moves
    for k in 0..h.state().doc.goals.len() {
        h.state_mut().apply(Command::SetGoalEnabled {
            goal: k,
            enabled: false,
        });
    }
    let dof = rig.dof_range(elbow).start;
    let value = if rig.joint(elbow).kind.limits().is_some_and(|l| l.hi < 1.0) {
        -105f64.to_radians()
    } else {
        105f64.to_radians()
    };
    h.state_mut().apply(Command::SetDof { dof, value });
    h.run_steps(2);
    let before_q = h.state().doc.q.clone();
    let before_hand = h.state().doc.world()[hand];
    h.state_mut().apply(Command::SetJointKind {
        joint: elbow,
        kind: JointKind::Ball {
            limits: ik_playground::kinematics::BallLimits::default(),
        },
    });
    h.run_steps(2);
    let app = h.state();
    assert!(matches!(
        app.doc.rig().joint(elbow).kind,
        JointKind::Ball { .. }
    ));
    let after_hand = app.doc.world()[hand];
    assert!(
        (after_hand.translation - before_hand.translation).length() < 1e-9
            && after_hand.matrix3.abs_diff_eq(before_hand.matrix3, 1e-9),
        "the hand moved when the elbow became a ball: {} -> {}",
        before_hand.translation,
        after_hand.translation
    );
    h.state_mut().apply(Command::Undo);
    h.run_steps(2);
    let app = h.state();
    assert!(matches!(
        app.doc.rig().joint(elbow).kind,
        JointKind::Revolute { .. }
    ));
    assert_eq!(app.doc.q, before_q, "undo did not restore the pose exactly");
}

/// planar2's goal: a free drag stays in the arm's plane (plane lock, on by default) and is
/// reached; with Ctrl held the goal lands on the grid and the status bar says so.
#[test]
fn planar_drags_stay_in_the_plane_and_ctrl_snaps_to_the_grid() {
    let mut h = harness();
    open_builtin(&mut h, "planar2");
    let app = h.state();
    assert!(app.edit.plane_lock, "plane lock is on by default");
    let start = app.doc.goals[0].position;
    let from = screen(&h, start);
    drag(&mut h, from, from + egui::vec2(-60.0, 45.0), 12, true);
    h.run_steps(40);
    let app = h.state();
    let g = app.doc.goals[0];
    assert!(
        (g.position - start).length() > 0.05,
        "the goal did not move"
    );
    let rig = app.doc.rig();
    let first = *body::chain_movers(rig, g.effector, g.root)
        .last()
        .expect("a chain");
    let axis = match rig.joint(first).kind {
        JointKind::Revolute { axis, .. } => app.doc.frames()[first] * axis,
        ref k => panic!("planar2's first moving joint is {k:?}"),
    }
    .normalize();
    assert!(
        (g.position - start).dot(axis).abs() < 1e-6,
        "the drag left the arm's plane"
    );
    assert!(
        !app.chase.is_unreachable(0) && app.stats.converged,
        "a drag in the plane should be reachable: {:?}",
        app.stats
    );

    // Ctrl: onto the grid
    let step = app.edit.snap_step;
    let start = g.position;
    let from = screen(&h, start);
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::COMMAND));
    drag(&mut h, from, from + egui::vec2(37.0, -23.0), 10, false);
    let status: Vec<String> = h
        .query_all_by_label_contains("snapping to a")
        .map(|n| n.accesskit_node().label().unwrap_or_default())
        .collect();
    assert!(!status.is_empty(), "the status bar does not show the grid");
    h.drop_at(from + egui::vec2(37.0, -23.0));
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    h.run_steps(5);
    let p = h.state().doc.goals[0].position;
    assert!((p - start).length() > 1e-3, "the snapped goal did not move");
    // its coordinates along the plane's axes are whole steps (the one across it is the plane's)
    for (i, c) in [p.x, p.y, p.z].into_iter().enumerate() {
        if axis[i].abs() < 1e-9 {
            let r = c / step;
            assert!((r - r.round()).abs() < 1e-4, "{p} is off the {step} grid");
        }
    }
}

/// planar2 opens with its tip and goal inside the viewport (not under a panel).
#[test]
fn planar2_is_framed_inside_the_viewport() {
    let mut h = harness();
    open_builtin(&mut h, "planar2");
    h.run_steps(10);
    let app = h.state();
    let rect = app.viewport.rect();
    let tip = app.doc.rig().find("tip").expect("tip");
    for p in [
        app.doc.world()[tip].translation,
        app.doc.goals[0].position,
        app.doc.world()[0].translation,
    ] {
        let s = screen(&h, p);
        assert!(
            rect.shrink(10.0).contains(s),
            "{p} is drawn at {s:?}, outside the viewport {rect:?}"
        );
    }
}

/// F1 opens the help overlay listing the controls; F1 again closes it; `?` opens it too.
#[test]
fn f1_and_question_mark_open_the_help() {
    let mut h = harness();
    assert!(!h.state().panels.help_open);
    h.key_press(egui::Key::F1);
    h.run_steps(2);
    assert!(h.state().panels.help_open);
    assert!(h.query_by_label_contains("orbit the view").is_some());
    h.key_press(egui::Key::F1);
    h.run_steps(2);
    assert!(!h.state().panels.help_open);
    h.event(egui::Event::Text("?".into()));
    h.run_steps(2);
    assert!(h.state().panels.help_open, "? does not open the help");
}

/// With a bent left arm, the hand goal's "mirror" button poses the right arm as its mirror
/// image (the humanoid is symmetric about x = 0); with "mirror drag" on, dragging the left hand's
/// goal moves the right hand's mirrored.
#[test]
fn mirror_copies_a_limb_and_mirror_drag_moves_both_hands() {
    let mut h = harness();
    let rig = h.state().doc.rig().clone();
    let left = ["shoulder_l", "elbow_l", "wrist_l", "hand_l"].map(|n| rig.find(n).expect(n));
    let right = ["shoulder_r", "elbow_r", "wrist_r", "hand_r"].map(|n| rig.find(n).expect(n));
    let k = goal_with_role(h.state(), Role::HandLeft);
    let kr = goal_with_role(h.state(), Role::HandRight);
    h.state_mut().nudge_goal(k, DVec3::new(-0.2, -0.25, 0.2));
    h.run_steps(60);
    h.query_all_by_label("mirror")
        .nth(k)
        .expect("a mirror button per goal")
        .click();
    h.run_steps(3);
    let app = h.state();
    let w = app.doc.world();
    let m = |p: DVec3| DVec3::new(-p.x, p.y, p.z);
    for (l, r) in left.iter().zip(&right) {
        let (pl, pr) = (w[*l].translation, w[*r].translation);
        assert!(
            (m(pl) - pr).length() < 1e-6,
            "{} is not the mirror of {}: {pr} vs {pl}",
            rig.joint(*r).name,
            rig.joint(*l).name
        );
    }
    // the right hand's goal followed its hand
    let gr = app.doc.goals[kr];
    assert!((gr.position - w[right[3]].translation).length() < 1e-6);

    h.query_by_label("mirror drag")
        .expect("the mirror drag toggle")
        .click();
    h.run_steps(2);
    assert!(h.state().edit.mirror_drag);
    let (gl, gr) = (
        h.state().doc.goals[k].position,
        h.state().doc.goals[kr].position,
    );
    let from = screen(&h, gl);
    drag(&mut h, from, from + egui::vec2(30.0, 30.0), 8, true);
    let app = h.state();
    let (nl, nr) = (app.doc.goals[k].position, app.doc.goals[kr].position);
    assert!((nl - gl).length() > 0.02, "the left goal did not move");
    assert!(
        (m(nl - gl) - (nr - gr)).length() < 1e-6,
        "the right goal did not move mirrored: {} vs {}",
        nl - gl,
        nr - gr
    );
}

/// A pose goal shows rotation rings: dragging a ring turns the goal's orientation about that
/// ring's axis, Shift turns in 15° steps, and the effector's frame follows.
#[test]
fn rotation_rings_turn_a_pose_goal() {
    let mut h = harness();
    let k = goal_with_role(h.state(), Role::HandLeft);
    h.state_mut().apply(Command::SetGoalMode {
        goal: k,
        mode: GoalMode::Pose,
    });
    h.state_mut().apply(Command::Select(Selection::Goal(k)));
    h.run_steps(5);
    let g = h.state().doc.goals[k];
    let centre = screen(&h, g.position);
    // find a pixel on a ring (not the view ring) around the goal
    let mut on_ring = None;
    'search: for r in (6..120).step_by(2) {
        for a in 0..72 {
            let t = a as f32 * std::f32::consts::TAU / 72.0;
            let p = centre + egui::vec2(t.cos(), t.sin()) * r as f32;
            if let Some(PickTarget::GoalRing {
                axis: Some(axis), ..
            }) = h.state().viewport.pick_at(p)
            {
                on_ring = Some((p, axis));
                break 'search;
            }
        }
    }
    let (p, axis) = on_ring.expect("no axis ring around the pose goal");
    // drag along the ring's tangent on screen (perpendicular to the radius)
    let radial = (p - centre).normalized();
    let tangent = egui::vec2(-radial.y, radial.x);
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::SHIFT));
    drag(&mut h, p, p + tangent * 40.0, 10, true);
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    h.run_steps(60);
    let app = h.state();
    let o = app.doc.goals[k].orientation;
    let turn = o * g.orientation.inverse();
    let (ax, angle) = turn.to_axis_angle();
    assert!(angle > 0.1, "the ring did not turn the goal ({angle} rad)");
    let steps = angle.to_degrees() / 15.0;
    assert!(
        (steps - steps.round()).abs() < 1e-6,
        "Shift: {}° is not a multiple of 15°",
        angle.to_degrees()
    );
    let world_axis = g.orientation * axis.unit().as_dvec3();
    assert!(
        ax.cross(world_axis).length() < 1e-6,
        "turned about {ax}, not the ring's axis {world_axis}"
    );
    // the hand's frame follows the orientation
    let rig = app.doc.rig();
    let e = ik_playground::ik::Goal::pose(g.effector, g.position, o)
        .with_point(g.point)
        .error(rig, app.doc.world());
    assert!(
        e.orientation.map_or(1.0, DVec3::length) < 1e-3,
        "the hand did not turn with its goal: {e:?}"
    );
}

fn scratch(name: &str) -> PathBuf {
    crate::common::scratch(&format!("ui_posing-{name}"))
}

/// File → Open… without a desktop dialog service opens the in-window browser in the current
/// rig's folder; picking a rig there and pressing Open loads it. Save As… writes through the
/// same browser, and asks before replacing a file that exists.
#[test]
fn without_a_portal_the_in_window_browser_opens_and_saves() {
    let mut h = crate::common::harness_in_window_dialogs();
    let dir = scratch("browser");
    for name in ["planar2", "lecture4"] {
        std::fs::write(
            dir.join(format!("{name}.gltf")),
            ik_playground::io::builtin::generate_gltf(name).expect("generator"),
        )
        .expect("write rig");
    }
    open(&mut h, &dir.join("planar2.gltf"));
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label("Open…").click();
    h.run_steps(4);
    assert!(h.state().files.dialogs.is_open(), "no in-window browser");
    assert!(h.query_by_label_contains("Open a rig").is_some());
    h.get_by_label_contains("lecture4.gltf").click();
    h.run_steps(2);
    h.get_by_role_and_label(egui::accesskit::Role::Button, "Open")
        .click();
    h.run_steps(2);
    h.state_mut().wait_for_load();
    h.run_steps(3);
    assert_eq!(h.state().doc.name, "lecture4.gltf");
    assert!(!h.state().files.dialogs.is_open());

    // Save As: a new name is written at once
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label("Save As…").click();
    h.run_steps(4);
    assert!(h.query_by_label_contains("Save the posed rig as").is_some());
    let out = dir.join("posed.glb");
    let name_field = h
        .query_all_by_role(egui::accesskit::Role::TextInput)
        .last()
        .expect("a file name field")
        .rect();
    h.hover_at(name_field.center());
    h.drag_at(name_field.center());
    h.drop_at(name_field.center());
    h.run_steps(2);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.event(egui::Event::Text("posed.glb".into()));
    h.run_steps(2);
    h.get_by_role_and_label(egui::accesskit::Role::Button, "Save")
        .click();
    h.run_steps(4);
    assert!(out.is_file(), "Save As did not write {}", out.display());
    let first = std::fs::read(&out).expect("read");

    // again onto the same name: asked first; Cancel keeps the file
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label("Save As…").click();
    h.run_steps(4);
    h.get_all_by_label_contains("posed.glb")
        .last()
        .expect("posed.glb listed")
        .click();
    h.run_steps(2);
    h.get_by_role_and_label(egui::accesskit::Role::Button, "Save")
        .click();
    h.run_steps(3);
    assert!(
        h.query_by_label_contains("Replace the file?").is_some(),
        "no question before replacing"
    );
    h.get_by_role_and_label(egui::accesskit::Role::Button, "Cancel")
        .click();
    h.run_steps(3);
    assert_eq!(std::fs::read(&out).expect("read"), first);
    assert!(!h.state().files.dialogs.is_open());
}

/// The lab's windows open inside the 3D view, never over the panels.
#[test]
fn lab_windows_open_inside_the_viewport() {
    let mut h = harness();
    {
        let app = h.state_mut();
        app.lab.windows.residual = true;
        app.lab.windows.race = true;
        app.lab.windows.jacobian = true;
    }
    // they wait for the view to settle to its size (a few frames after the rig opens)
    h.run_steps(16);
    let view = h.state().viewport.rect();
    for title in ["Residual", "Race", "Jacobian"] {
        let r = h
            .query_by_role_and_label(egui::accesskit::Role::Window, title)
            .unwrap_or_else(|| panic!("no {title} window"))
            .rect();
        assert!(
            view.expand(1.0).contains(r.min),
            "the {title} window starts at {:?}, outside the viewport {view:?}",
            r.min
        );
        assert!(
            r.min.x >= view.min.x - 1.0 && r.max.x <= view.max.x + 1.0,
            "the {title} window {r:?} covers a side panel (viewport {view:?})"
        );
    }
}

/// The outliner's search field narrows the tree to the matching joints, and every row tells
/// the joint's full name and path on hover.
#[test]
fn the_outliner_searches_and_shows_full_names_on_hover() {
    let Some(file) = shared_or_skip("gltf/RobotExpressive/RobotExpressive.glb") else {
        return;
    };
    let mut h = harness();
    open(&mut h, &file);
    let field = h.get_by_role(egui::accesskit::Role::TextInput).rect();
    h.hover_at(field.center());
    h.drag_at(field.center());
    h.drop_at(field.center());
    h.run_steps(2);
    h.event(egui::Event::Text("lowerarm".into()));
    h.run_steps(3);
    let outliner = field.x_range();
    let rows: Vec<String> = h
        .query_all_by_role(egui::accesskit::Role::Button)
        .filter(|n| outliner.contains(n.rect().center().x))
        .filter_map(|n| n.accesskit_node().label())
        .filter(|l| l.contains("Arm") || l.contains("Palm") || l.contains("Head"))
        .collect();
    assert!(
        rows.iter().any(|l| l == "LowerArm.L") && rows.iter().any(|l| l == "LowerArm.R"),
        "{rows:?}"
    );
    assert!(
        !rows
            .iter()
            .any(|l| l.contains("Palm") || l.contains("Head") || l == "UpperArm.L"),
        "the search kept other joints: {rows:?}"
    );
    // hover a row: its full name and path
    let row = h.get_by_label("LowerArm.L").rect();
    h.hover_at(row.center());
    h.run_steps(40);
    assert!(
        h.query_by_label_contains("Shoulder.L / UpperArm.L / LowerArm.L")
            .is_some(),
        "no path on hover"
    );
}

/// A rotation slider turns at most 1° per pixel dragged, and a tenth of that with Shift.
#[test]
fn rotation_sliders_turn_at_most_a_degree_per_pixel() {
    let mut h = harness();
    h.get_by_label("elbow_l").click();
    h.run_steps(3);
    let elbow = h.state().doc.rig().find("elbow_l").expect("elbow_l");
    let dof = h.state().doc.rig().dof_range(elbow).start;
    for (modifiers, per_pixel) in [
        (egui::Modifiers::NONE, 1.0f64),
        (egui::Modifiers::SHIFT, 0.1),
    ] {
        let before = h.state().doc.q[dof];
        let slider = h
            .get_by_role_and_label(egui::accesskit::Role::Slider, "elbow_l value")
            .rect();
        let from = egui::pos2(slider.center().x - 20.0, slider.center().y);
        h.event(egui::Event::ModifiersChanged(modifiers));
        drag(&mut h, from, from + egui::vec2(37.0, 0.0), 10, true);
        h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
        h.run_steps(2);
        let turned = (h.state().doc.q[dof] - before).abs().to_degrees();
        assert!(
            turned > 0.2 * 37.0 * per_pixel && turned <= 37.0 * per_pixel + 1e-6,
            "a 37-pixel drag ({modifiers:?}) turned {turned}°"
        );
    }
}

/// Clicking a bone in the viewport selects the joint that turns it — a leg bone its hip or
/// knee, never the root or the armature node above the skeleton.
#[test]
fn clicking_a_leg_bone_selects_the_leg_not_the_root() {
    let Some(file) = shared_or_skip("gltf/CesiumMan/CesiumMan.glb") else {
        return;
    };
    let mut h = harness();
    open(&mut h, &file);
    let rig = h.state().doc.rig().clone();
    let foot = h.state().doc.goals[goal_with_role(h.state(), Role::FootLeft)].effector;
    let path = rig.path_to_root(foot);
    // a bone half-way up the leg: from the knee's joint to the next one down
    let leg: Vec<usize> = path
        .iter()
        .copied()
        .filter(|&j| !rig.dof_range(j).is_empty())
        .collect();
    assert!(leg.len() >= 3, "{leg:?}");
    let n = leg.len();
    let (upper, lower) = (leg[n - 2], leg[n - 1]);
    let w = h.state().doc.world().to_vec();
    let mid = (w[upper].translation + w[lower].translation) * 0.5;
    let at = screen(&h, mid);
    h.hover_at(at);
    h.run_steps(1);
    h.drag_at(at);
    h.drop_at(at);
    h.run_steps(3);
    match h.state().doc.selection {
        Selection::Joint(j) => {
            let name = &rig.joint(j).name;
            assert!(
                leg.contains(&j) && j != leg[0],
                "the click selected {name}, not a leg joint"
            );
        }
        other => panic!("the click selected {other:?}"),
    }
}

/// A model whose texture is missing loads, draws untextured, and says so in the message bar
/// (not only inside a menu).
#[test]
fn a_missing_texture_is_reported_in_the_message_bar() {
    let dir = scratch("missing-texture");
    let file = dir.join("textured.gltf");
    // one triangle with texture coordinates, skinned to a two-bone arm; its image is absent
    let positions: [f32; 9] = [0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.5, 0.0];
    let uvs: [f32; 6] = [0.0, 0.0, 1.0, 0.0, 0.0, 1.0];
    let mut bin: Vec<u8> = Vec::new();
    for v in positions.iter().chain(&uvs) {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    use base64::Engine as _;
    let data = base64::engine::general_purpose::STANDARD.encode(&bin);
    let gltf = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0, 2]}],
        "nodes": [
            {"name": "upper", "children": [1]},
            {"name": "lower", "translation": [0.0, 0.5, 0.0]},
            {"name": "body", "mesh": 0}
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0}],
        "images": [{"uri": "missing.png"}],
        "buffers": [{"byteLength": bin.len(), "uri": format!("data:application/octet-stream;base64,{data}")}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 24}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": [0.1, 0.5, 0.0]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}
        ]
    });
    std::fs::write(&file, serde_json::to_vec_pretty(&gltf).expect("json")).expect("write");
    let mut h = harness();
    open(&mut h, &file);
    let warning = h
        .state()
        .messages
        .warning
        .clone()
        .expect("no warning about the missing image");
    assert!(
        warning.contains("missing.png") || warning.contains("image"),
        "{warning}"
    );
    let shown = h.query_all_by_label_contains("untextured").count()
        + h.query_all_by_label_contains("missing.png").count();
    assert!(shown > 0, "the message bar does not show: {warning}");
}

/// The goals panel's chain length: one joint fewer moves the hand's goal from the arm's top
/// down by one joint; "whole body" gives it every joint above the hand. A position typed into
/// the goal's x field moves the goal there.
#[test]
fn the_chain_length_whole_body_and_typed_positions_edit_a_goal() {
    let mut h = harness();
    let k = goal_with_role(h.state(), Role::HandLeft);
    let rig = h.state().doc.rig().clone();
    let g = h.state().doc.goals[k];
    let before = body::chain_movers(&rig, g.effector, g.root);
    // the chain length field: one less
    let field = h
        .query_all_by(|n| {
            n.role() == egui::accesskit::Role::SpinButton
                && n.numeric_value() == Some(before.len() as f64)
        })
        .next()
        .expect("the chain length field")
        .rect();
    h.hover_at(field.center());
    h.drag_at(field.center());
    h.drop_at(field.center());
    h.run_steps(2);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.event(egui::Event::Text(format!("{}", before.len() - 1)));
    h.key_press(egui::Key::Enter);
    h.run_steps(3);
    let g = h.state().doc.goals[k];
    let after = body::chain_movers(&rig, g.effector, g.root);
    assert_eq!(after.len(), before.len() - 1, "{before:?} -> {after:?}");
    assert_eq!(after[..], before[..before.len() - 1]);

    h.query_all_by_label("whole body")
        .nth(k)
        .expect("a whole body toggle per goal")
        .click();
    h.run_steps(3);
    assert_eq!(h.state().doc.goals[k].root, None);

    // type a position: x a little further in
    let x = h.state().doc.goals[k].position.x;
    let field = h
        .query_all_by(|n| {
            n.role() == egui::accesskit::Role::SpinButton
                && n.numeric_value().is_some_and(|v| (v - x).abs() < 1e-3)
        })
        .next()
        .expect("the goal's x field")
        .rect();
    h.hover_at(field.center());
    h.drag_at(field.center());
    h.drop_at(field.center());
    h.run_steps(2);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.event(egui::Event::Text("0.55".into()));
    h.key_press(egui::Key::Enter);
    h.run_steps(120);
    let app = h.state();
    let g = app.doc.goals[k];
    assert!(
        (g.position.x - 0.55).abs() < 1e-9,
        "typed x gave {}",
        g.position.x
    );
    let tip = app.doc.world()[g.effector].transform_point3(g.point);
    assert!(
        (tip - g.position).length() < 1e-4,
        "the hand did not follow: tip {tip:?}, goal {:?}, from x {x}",
        g.position
    );
}

/// The DOFs whose values differ between two poses by more than `eps`.
fn changed(before: &[f64], after: &[f64], eps: f64) -> Vec<usize> {
    (0..before.len())
        .filter(|&d| (before[d] - after[d]).abs() > eps)
        .collect()
}

/// Only the left hand is dragged, far out of reach: the other goals no one moved stay met and
/// unmarked, and every joint off the left arm's chain keeps its value exactly — the stall's
/// perturbations and rescue vary only the chain of the goal that is short.
#[test]
fn untouched_limbs_stay_put_when_one_hand_is_dragged_out_of_reach() {
    let out = [
        DVec3::new(0.9, 0.4, 0.5),
        DVec3::new(0.3, -0.2, 0.1),
        DVec3::new(-0.2, 0.8, 0.0),
        DVec3::new(0.1, -0.9, 0.6),
        DVec3::new(-0.9, -0.3, -0.4),
    ]
    .into_iter()
    .filter(|&far| one_hand_out_of_reach(far))
    .count();
    assert!(out >= 3, "only {out} of the drags went out of reach");
}

/// Drags the left hand by `offset` (mirrored to its side) and checks the other limbs; whether
/// the hand went out of reach.
fn one_hand_out_of_reach(offset: DVec3) -> bool {
    let mut h = harness();
    let k = goal_with_role(h.state(), Role::HandLeft);
    let rig = h.state().doc.rig().clone();
    let q0 = h.state().doc.q.clone();
    let chain_root = h.state().doc.goals[k].root.expect("a limb chain");
    let effector = h.state().doc.goals[k].effector;
    let start = h.state().doc.goals[k].position;
    let far = start + offset * DVec3::new(start.x.signum(), 1.0, 1.0);
    let (a, b) = (screen(&h, start), screen(&h, far));
    drag(&mut h, a, b, 12, true);
    settle(&mut h, "the drag out of reach");
    let app = h.state();
    if !app.chase.is_unreachable(k) {
        return false;
    }
    for (i, g) in app.doc.goals.iter().enumerate() {
        if i == k || g.pole {
            continue;
        }
        let e = (app.doc.world()[g.effector].transform_point3(g.point) - g.position).length();
        assert!(
            !app.chase.is_unreachable(i),
            "{offset}: goal {i} was marked unreachable"
        );
        assert!(
            e < 1e-6,
            "{offset}: goal {i} drifted {e} m from where it was"
        );
    }
    let arm: Vec<usize> = (0..rig.len())
        .filter(|&j| rig.is_ancestor_or_self(chain_root, j) && rig.is_ancestor_or_self(j, effector))
        .flat_map(|j| rig.dof_range(j))
        .collect();
    let moved = changed(&q0, &app.doc.q, 0.0);
    let off_chain: Vec<&str> = moved
        .iter()
        .filter(|d| !arm.contains(d))
        .filter_map(|&d| rig.joint_of_dof(d).map(|j| rig.joint(j).name.as_str()))
        .collect();
    assert!(
        off_chain.is_empty(),
        "{offset}: joints off the arm moved: {off_chain:?}"
    );
    true
}

/// The hand settled out of its arm's reach; ticking *whole body* lets the body lean to reach
/// it, and the limbs whose goals held keep their poses: the legs follow the pelvis no more than
/// the feet's goals need (no restart randomises them), and every goal is met.
#[test]
fn whole_body_reaches_without_scrambling_the_limbs_whose_goals_hold() {
    let mut h = harness();
    let k = goal_with_role(h.state(), Role::HandLeft);
    let rig = h.state().doc.rig().clone();
    let start = h.state().doc.goals[k].position;
    // the other hand let go (a straight arm's goal would hold the spine upright)
    let right = goal_with_role(h.state(), Role::HandRight);
    h.state_mut().apply(Command::SetGoalEnabled {
        goal: right,
        enabled: false,
    });
    let far = start + DVec3::new(0.12, -0.05, 0.05) * DVec3::new(start.x.signum(), 1.0, 1.0);
    let (a, b) = (screen(&h, start), screen(&h, far));
    drag(&mut h, a, b, 12, true);
    settle(&mut h, "the drag out of the arm's reach");
    assert!(h.state().chase.is_unreachable(k), "out of the arm's reach");
    let q_before = h.state().doc.q.clone();
    h.state_mut().apply(Command::SetGoalChain {
        goal: k,
        root: None,
    });
    settle(&mut h, "whole body");
    let app = h.state();
    assert!(
        app.stats.converged,
        "the whole body reaches it: {:?}",
        app.stats
    );
    let hand = app.doc.goals[k].effector;
    let on_hand_chain: Vec<usize> = (0..rig.len())
        .filter(|&j| rig.is_ancestor_or_self(j, hand))
        .flat_map(|j| rig.dof_range(j))
        .collect();
    let moved = changed(&q_before, &app.doc.q, 1e-9);
    let others: Vec<&str> = moved
        .iter()
        .filter(|d| !on_hand_chain.contains(d))
        .filter_map(|&d| rig.joint_of_dof(d).map(|j| rig.joint(j).name.as_str()))
        .collect();
    assert!(
        others.is_empty(),
        "joints off the hand's chain moved: {others:?}"
    );
    // the other hand's and the feet's goals hold: their limbs may follow the spine and the
    // pelvis, but no more than that takes
    for (i, g) in app.doc.goals.iter().enumerate().filter(|(_, g)| g.enabled) {
        let e = (app.doc.world()[g.effector].transform_point3(g.point) - g.position).length();
        assert!(e < 1e-4, "goal {i} is {e} m off");
    }
    assert!(
        moved.len() <= on_hand_chain.len() + 12,
        "{} DOFs changed for one hand (its chain has {})",
        moved.len(),
        on_hand_chain.len()
    );
}

/// A serial arm of revolute joints with alternating axes (z, y, y, z, y, z, …), `n` of them.
fn serial_arm(dir: &std::path::Path, n: usize) -> PathBuf {
    let axes = [
        "0 0 1", "0 1 0", "0 1 0", "0 0 1", "0 1 0", "0 0 1", "0 1 0",
    ];
    let mut s = String::from("<robot name=\"arm\"><link name=\"l0\"/>");
    for i in 1..=n {
        s.push_str(&format!(
            "<link name=\"l{i}\"/><joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{}\"/><child link=\"l{i}\"/><origin xyz=\"0 {} 0.3\"/><axis xyz=\"{}\"/><limit lower=\"-3\" upper=\"3\" effort=\"1\" velocity=\"1\"/></joint>",
            i - 1,
            if i % 2 == 0 { 0.05 } else { -0.05 },
            axes[(i - 1) % axes.len()]
        ));
    }
    s.push_str(&format!(
        "<link name=\"tool\"/><joint name=\"tool_joint\" type=\"fixed\"><parent link=\"l{n}\"/><child link=\"tool\"/><origin xyz=\"0 0 0.1\"/></joint></robot>"
    ));
    let p = dir.join(format!("arm{n}.urdf"));
    std::fs::write(&p, s).expect("writes");
    p
}

/// A pole is offered where the goal leaves its chain room to move a joint above the effector:
/// a 7-DOF arm with a pose goal (its elbow swings), the Panda included; not a 6-DOF arm with a
/// pose goal (no null space), though it has room with a position goal; the humanoid's limbs.
#[test]
fn a_pole_is_offered_where_the_chain_is_redundant_around_the_goal() {
    use ik_playground::app::Document;
    let dir = scratch("pole-room");
    let offered = |path: &std::path::Path, effector: &str, mode: GoalMode| {
        let mut doc = Document::open(path, &[]).expect("opens");
        let e = doc.rig().find(effector).expect("effector");
        let k = match doc.goals.iter().position(|g| g.effector == e && !g.pole) {
            Some(k) => k,
            None => {
                let g = ik_playground::app::GoalEntry::at(e, DVec3::ZERO, &doc.world()[e]);
                doc.goals.push(g);
                doc.goals.len() - 1
            }
        };
        doc.goals[k].mode = mode;
        doc.goals[k].root = None;
        doc.pole_for(k)
            .map(|(j, _)| doc.rig().joint(j).name.clone())
    };
    let six = serial_arm(&dir, 6);
    let seven = serial_arm(&dir, 7);
    assert_eq!(
        offered(&six, "tool", GoalMode::Pose),
        None,
        "6 DOFs, a pose goal"
    );
    assert!(
        offered(&six, "tool", GoalMode::Position).is_some(),
        "6 DOFs, a position"
    );
    assert!(
        offered(&seven, "tool", GoalMode::Pose).is_some(),
        "7 DOFs, a pose goal"
    );
    let panda =
        crate::common::shared("urdf/example-robot-data/robots/panda_description/urdf/panda.urdf");
    if panda.is_file() {
        let j = offered(&panda, "panda_hand_tcp", GoalMode::Pose);
        // the elbow: joint 3 and 4 sit 8 cm apart there, both swung by the self-motion
        assert!(
            matches!(j.as_deref(), Some("panda_joint3" | "panda_joint4")),
            "the Panda's elbow, not {j:?}"
        );
    } else {
        eprintln!("skipped: {} is absent", panda.display());
    }
    let humanoid = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/humanoid.gltf");
    assert_eq!(
        offered(&humanoid, "hand_l", GoalMode::Position).as_deref(),
        Some("elbow_l")
    );
    assert_eq!(
        offered(&humanoid, "foot_r", GoalMode::Pose).as_deref(),
        Some("knee_r")
    );
}

/// A pose-mode hand given a typed rotation (ry = 60°, −71°, 120° in the row's XYZ Euler
/// fields): the hand is never thrown far from where the user left it — the orientation eases
/// toward the new target over frames, as a ring drag would, and where position and orientation
/// cannot both be met the position wins and the limit in the way is named — and a reachable one
/// (−71°) converges.
#[test]
fn a_typed_rotation_keeps_the_hand_where_it_was() {
    use glam::EulerRot;
    let mut converged = 0;
    for ry in [60.0f64, -71.0, 120.0] {
        let mut h = harness();
        let k = goal_with_role(h.state(), Role::HandLeft);
        // bend the arm first, so that the wrist has room both ways
        let start = h.state().doc.goals[k].position;
        let bent = start + DVec3::new(-0.2, -0.1, 0.15) * DVec3::new(start.x.signum(), 1.0, 1.0);
        let (a, b) = (screen(&h, start), screen(&h, bent));
        drag(&mut h, a, b, 10, true);
        settle(&mut h, "the drag");
        h.state_mut().apply(Command::SetGoalMode {
            goal: k,
            mode: GoalMode::Pose,
        });
        settle(&mut h, "pose mode");
        let g = h.state().doc.goals[k];
        let (x, _, z) = g.orientation.to_euler(EulerRot::XYZ);
        let typed = DQuat::from_euler(EulerRot::XYZ, x, ry.to_radians(), z);
        h.state_mut().apply(Command::SetGoalOrientation {
            goal: k,
            orientation: typed,
        });
        settle(&mut h, "the typed rotation");
        let app = h.state();
        let e = ik_playground::ik::Goal::pose(g.effector, g.position, typed)
            .with_point(g.point)
            .error(app.doc.rig(), app.doc.world());
        let dp = e.position.length();
        assert!(
            dp < 1e-3,
            "ry {ry}: the hand went {:.0} mm from its goal",
            dp * 1e3
        );
        if app.stats.converged {
            converged += 1;
            assert!(
                e.orientation.map_or(1.0, DVec3::length) < 1e-3,
                "ry {ry}: {e:?}"
            );
        } else {
            // out of reach with that position: the panel says which limit stops it
            let said = app.chase.limited_by(k).join(", ");
            assert!(
                ["clavicle_l", "shoulder_l", "elbow_l", "wrist_l"]
                    .iter()
                    .any(|j| said.contains(&format!("{j}'s"))),
                "ry {ry}: limited by '{said}'"
            );
        }
        // −71° is reachable (dragging the ring there converges)
        assert!(
            ry != -71.0 || app.stats.converged,
            "ry −71° did not converge"
        );
    }
    assert!(converged >= 1, "none of the typed rotations converged");
}

/// The Goals panel's *drag in* choice: dragging the left foot's goal straight up the screen
/// from the default oblique camera lifts it in the view plane, keeps its height in the ground
/// plane, and moves it only within the foot's own axes' plane in *bone axes*.
#[test]
fn goals_drag_in_the_view_the_ground_or_the_bones_plane() {
    use ik_playground::app::DragPlane;
    for plane in DragPlane::ALL {
        let mut h = harness();
        h.state_mut().apply(Command::SetDragPlane(plane));
        let k = goal_with_role(h.state(), Role::FootLeft);
        let g = h.state().doc.goals[k];
        let frame = h.state().doc.world()[g.effector].matrix3;
        let from = screen(&h, g.position);
        drag(&mut h, from, from + egui::vec2(0.0, -60.0), 12, true);
        let moved = h.state().doc.goals[k].position - g.position;
        assert!(
            moved.length() > 0.02,
            "{plane:?}: the goal did not move ({moved})"
        );
        match plane {
            DragPlane::View => assert!(moved.y > 0.02, "view: not lifted ({moved})"),
            DragPlane::Ground => assert!(moved.y.abs() < 1e-6, "ground: height changed ({moved})"),
            DragPlane::Bone => {
                // the foot's frame where the drag began (the plane is taken there)
                let m = frame;
                let off_plane = [m.x_axis, m.y_axis, m.z_axis]
                    .iter()
                    .map(|a| moved.normalize().dot(a.normalize()).abs())
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    off_plane < 1e-3,
                    "bone: the move leaves the bone's planes ({moved})"
                );
            }
        }
    }
}

/// The head's goal starts off. A hand reaching with the whole body leans the spine (the head
/// goes with it); the head's goal switched on then holds the head where it is now: nothing
/// jumps back to the rest pose, and the other goals stay met.
#[test]
fn the_head_goal_switched_on_holds_the_head_where_it_is() {
    let mut h = harness();
    h.run_steps(3);
    let k = goal_with_role(h.state(), Role::Head);
    assert!(
        !h.state().doc.goals[k].enabled,
        "the head's goal starts off"
    );
    let hand = goal_with_role(h.state(), Role::HandLeft);
    let other = goal_with_role(h.state(), Role::HandRight);
    h.state_mut().apply(Command::SetGoalEnabled {
        goal: other,
        enabled: false,
    });
    h.state_mut().apply(Command::SetGoalChain {
        goal: hand,
        root: None,
    });
    let to = h.state().doc.goals[hand].position + DVec3::new(0.15, -0.1, 0.1);
    h.state_mut().apply(Command::MoveGoal {
        goal: hand,
        position: to,
    });
    h.run_steps(150);
    assert!(h.state().stats.converged, "{:?}", h.state().stats);
    let app = h.state();
    let g = app.doc.goals[k];
    let head_then = app.doc.world()[g.effector].transform_point3(g.point);
    let q_then = app.doc.q.clone();
    assert!(
        (head_then - g.position).length() > 0.01,
        "the spine moved the head away from the goal it had at rest"
    );
    h.state_mut().apply(Command::SetGoalEnabled {
        goal: k,
        enabled: true,
    });
    h.run_steps(60);
    let app = h.state();
    let g = app.doc.goals[k];
    assert!(g.enabled);
    assert!((g.position - head_then).length() < 1e-9, "{:?}", g.position);
    let moved = app
        .doc
        .q
        .iter()
        .zip(&q_then)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(moved < 1e-6, "the pose moved by {moved} rad");
    assert!(app.stats.converged, "{:?}", app.stats);
}

/// A character whose nodes have no names (as BrainStem's), one hand with fingers and the other
/// without: its hands' goals still mirror — the limbs pair by the skeleton's shape — and
/// *mirror* copies the bent left arm onto the right, reflected across the mid-plane.
#[test]
fn a_nameless_character_mirrors_by_the_limbs_shape() {
    let v = crate::common::nameless_lopsided_humanoid();
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("nameless.gltf");
    std::fs::write(&path, v.to_string()).expect("writes");
    let mut h = harness();
    open(&mut h, &path);
    let (l, r) = (
        goal_with_role(h.state(), Role::HandLeft),
        goal_with_role(h.state(), Role::HandRight),
    );
    let app = h.state();
    let (hl, hr) = (app.doc.goals[l].effector, app.doc.goals[r].effector);
    assert_eq!(app.doc.mirror_goal(l), Some(r), "the hands' goals pair");
    let pairs = app.doc.mirror_pairs(hl);
    assert!(pairs.contains(&(hl, hr)), "{pairs:?}");
    // bend the left arm at its second moving joint from the hand (the elbow), then mirror it
    let rig = app.doc.rig().clone();
    let movers = body::chain_movers(&rig, hl, app.doc.goals[l].root);
    let elbow = movers[1];
    let dof = rig.dof_range(elbow).start;
    h.state_mut().apply(Command::SetDof { dof, value: 0.6 });
    h.run_steps(3);
    h.state_mut().apply(Command::MirrorPose { joint: hl });
    h.run_steps(10);
    let app = h.state();
    assert!(app.messages.error.is_none(), "{:?}", app.messages.error);
    let w = app.doc.world();
    let (pl, pr) = (w[hl].translation, w[hr].translation);
    let root = rig.roots()[0];
    let mid = w[root].translation.x;
    let reflected = DVec3::new(2.0 * mid - pl.x, pl.y, pl.z);
    assert!(
        (pr - reflected).length() < 1e-6,
        "right hand {pr} is not the left {pl} reflected ({reflected})"
    );
    let rest = rig.rest_pose();
    let mut w0 = Vec::new();
    forward_kinematics(&rig, &rest, &mut w0);
    assert!(
        (pl - w0[hl].translation).length() > 0.05,
        "the elbow did not bend the arm"
    );
}
