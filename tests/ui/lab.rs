//! The solver lab's views driven through egui_kittest (headless, real wgpu rendering): the live
//! residual plot, the race, the Jacobian view with its 3D ellipsoid and arrows, the reachable
//! workspace cloud and the two-bone ghosts. Opened by clicking the Lab menu, checked against
//! the app's state and against independent computations (FK, `kinematics::jacobian`, nalgebra).
#![cfg(feature = "gui")]

use egui::accesskit::Role;
use egui_kittest::kittest::{NodeT, Queryable};
use egui_kittest::Harness;
use glam::{DMat3, DVec3, Vec3};
use ik_playground::app::lab::{CLOUD_SAMPLES, GHOST_COLOURS};
use ik_playground::app::panels::jacobian_view::format_condition;
use ik_playground::app::{Command, GoalMode, PlaygroundApp, Selection};
use ik_playground::ik::{self, Method, Problem};
use ik_playground::kinematics::{forward_kinematics, jacobian, EffectorRows, JacobianSpace};
use ik_playground::render::{MeshKind, SceneView, FLAG_OVERLAY};
use nalgebra::DMatrix;

fn harness() -> Harness<'static, PlaygroundApp> {
    crate::common::harness(1280.0, 800.0)
}

/// Clicks Lab → `item` (a checkbox in the menu).
fn lab_menu(h: &mut Harness<'static, PlaygroundApp>, item: &str) {
    h.get_by_label("Lab").click();
    h.run_steps(2);
    h.get_by_role_and_label(Role::CheckBox, item).click();
    h.run_steps(2);
    // close the menu
    h.key_press(egui::Key::Escape);
    h.run_steps(2);
}

/// Singular values of `m`, descending (nalgebra's SVD, sorted here independently).
fn singular_values(m: &DMatrix<f64>) -> Vec<f64> {
    let mut s: Vec<f64> = m
        .clone()
        .svd(false, false)
        .singular_values
        .iter()
        .copied()
        .collect();
    s.sort_by(|a, b| b.total_cmp(a));
    s
}

/// The Jacobian of the app's enabled goals at its pose, computed from scratch.
fn independent_jacobian(app: &PlaygroundApp, space: JacobianSpace) -> DMatrix<f64> {
    let rig = app.doc.rig();
    let mut world = Vec::new();
    forward_kinematics(rig, &app.doc.q, &mut world);
    let rows: Vec<EffectorRows> = app
        .doc
        .goals
        .iter()
        .filter(|g| g.enabled)
        .map(|g| EffectorRows {
            joint: g.effector,
            point: g.point,
            orientation: g.mode == GoalMode::Pose,
        })
        .collect();
    jacobian(rig, &app.doc.q, &world, &rows, space)
}

fn count_non_overlay(scene: &SceneView, kind: MeshKind) -> usize {
    scene.meshes[kind.index()]
        .iter()
        .filter(|m| m.flags & FLAG_OVERLAY == 0)
        .count()
}

#[test]
fn the_residual_plot_records_every_iteration_of_the_chase() {
    let mut h = harness();
    h.run_steps(3);
    lab_menu(&mut h, "Residual plot");
    assert!(h.state().lab.windows.residual);
    let before = h.state().lab.history.total_iterations();
    h.state_mut().nudge_goal(0, DVec3::new(-0.12, -0.1, 0.08));
    let mut counted = 0;
    for _ in 0..40 {
        h.run_steps(1);
        counted += h.state().stats.iterations;
    }
    let app = h.state();
    assert!(counted > 0, "the solver did not run");
    assert_eq!(
        app.lab.history.total_iterations() - before,
        counted as u64,
        "one history point per iteration"
    );
    let last = app.lab.history.last().expect("points");
    assert!((last - app.stats.residual_mm).abs() < 1e-9);
    // the window shows the plot's summary line
    let _ = h.get_by_label_contains("max position error, last");
}

#[test]
fn the_race_runs_every_method_on_copies_and_tabulates_them() {
    let mut h = harness();
    h.run_steps(3);
    // hold the pose still, then move a goal: the race starts from this pose
    h.state_mut().apply(Command::SetPlaying(false));
    h.state_mut().nudge_goal(0, DVec3::new(-0.2, -0.15, 0.1));
    h.run_steps(2);
    let start = h.state().doc.q.clone();
    lab_menu(&mut h, "Race");
    h.get_by_label("Run race").click();
    for _ in 0..600 {
        h.run_steps(1);
        if h.state().lab.race.results.is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    h.run_steps(3);
    let app = h.state();
    let results = app.lab.race.results.clone().expect("the race finished");
    assert_eq!(
        app.doc.q, start,
        "the race must not move the document's pose"
    );
    assert_eq!(results.entries.len(), Method::ALL.len());

    let goals = app.doc.solver_goals();
    let problem = Problem {
        rig: app.doc.rig(),
        goals: &goals,
        locked: &app.doc.locked,
        tolerance: ik::Tolerance {
            position: app.settings.tolerance_mm * 1e-3,
            orientation: 1e-4,
        },
    };
    let start_mm = ik::evaluate(&problem, &start, 1.0).position * 1e3;
    let mut ran = 0;
    for (entry, method) in results.entries.iter().zip(Method::ALL) {
        assert_eq!(entry.method, method);
        let name = method.name();
        // a table row for every method, supported or not
        let row = h.get_by_role_and_label(Role::Label, name);
        match entry.run() {
            Some(run) => {
                ran += 1;
                // its curve is in the plot: the legend has an entry for it
                let _ = h.get_by_role_and_label(Role::CheckBox, name);
                assert!(run.curve.len() >= 2, "{name}: {:?}", run.curve);
                assert!(run.curve.len() <= results.iterations + 1);
                assert!(
                    (run.curve[0] - start_mm).abs() < 1e-9,
                    "{name} starts elsewhere"
                );
                assert!(run.curve.iter().all(|v| v.is_finite()));
                if run.converged {
                    assert!(run.final_mm <= results.tolerance_mm + 1e-12);
                    assert_eq!(run.iterations, Some(run.curve.len() - 1));
                    // converged within K: the timed solve converged too, and was timed
                    assert!(run.solve_converged, "{name}");
                    assert!(run.solve_us.is_some_and(|us| us > 0.0));
                }
                assert!(
                    row.is_enabled_or_default(),
                    "{name} should not be greyed out"
                );
            }
            None => {
                // greyed out, and no curve
                assert!(!row.is_enabled_or_default(), "{name} should be greyed out");
                assert!(h.query_by_role_and_label(Role::CheckBox, name).is_none());
            }
        }
    }
    assert!(ran >= 4, "the Jacobian methods all handle the humanoid");
    // the default method converges on this reachable goal
    assert!(results.entries[0].run().is_some_and(|r| r.converged));
}

/// Whether a node is enabled (kittest exposes `is_disabled`).
trait EnabledExt {
    fn is_enabled_or_default(&self) -> bool;
}

impl EnabledExt for egui_kittest::Node<'_> {
    fn is_enabled_or_default(&self) -> bool {
        !self.accesskit_node().is_disabled()
    }
}

#[test]
fn the_jacobian_view_shows_the_singular_values_and_condition_number_of_j() {
    let mut h = harness();
    h.run_steps(3);
    // a bent pose: move the hand goal and let IK get there
    h.state_mut().nudge_goal(0, DVec3::new(-0.15, -0.1, 0.12));
    h.run_steps(40);
    lab_menu(&mut h, "Jacobian");
    for (space, radio) in [
        (JacobianSpace::Coordinates, "coordinates"),
        (JacobianSpace::Tangent, "tangent"),
    ] {
        h.get_by_role_and_label(Role::RadioButton, radio).click();
        h.run_steps(3);
        let app = h.state();
        let a = app
            .lab
            .jacobian
            .analysis
            .clone()
            .expect("the view analyses the goals");
        assert_eq!(a.space, space);
        let j = independent_jacobian(app, space);
        let expected = singular_values(&j);
        assert_eq!(a.singular_values.len(), expected.len(), "{space:?}");
        for (k, (got, want)) in a.singular_values.iter().zip(&expected).enumerate() {
            assert!(
                (got - want).abs() <= 1e-9,
                "{space:?} σ{}: {got} vs {want}",
                k + 1
            );
        }
        let (max, min) = (expected[0], expected[expected.len() - 1]);
        let cond = max / min;
        assert!(
            ((a.condition - cond) / cond).abs() < 1e-9,
            "{} vs {cond}",
            a.condition
        );
        // as shown
        let _ = h.get_by_label(&format!(
            "condition number σmax/σmin = {}",
            format_condition(cond)
        ));
        // the heat map's matrix is J's active columns
        assert_eq!(a.matrix.nrows(), j.nrows());
        for (c, &dof) in a.dofs.iter().enumerate() {
            for r in 0..j.nrows() {
                assert_eq!(a.matrix[(r, c)], j[(r, dof)]);
            }
        }
        assert_eq!(a.row_labels[0], "hand_l x");
    }
}

#[test]
fn a_stretched_arm_is_rank_deficient() {
    let mut h = harness();
    h.run_steps(2);
    h.state_mut()
        .apply(Command::OpenBuiltin("planar2".to_string()));
    h.run_steps(3);
    lab_menu(&mut h, "Jacobian");
    h.run_steps(2);
    let app = h.state();
    let a = app.lab.jacobian.analysis.clone().expect("analysis");
    // at rest the two links are in line: both columns point the same way
    let expected = singular_values(&independent_jacobian(app, JacobianSpace::Coordinates));
    assert!(expected[expected.len() - 1] < 1e-12 * expected[0]);
    assert!(a.condition.is_infinite());
    let _ = h.get_by_label("condition number σmax/σmin = ∞ (rank-deficient)");
}

#[test]
fn ellipsoid_and_column_arrows_add_their_instances_to_the_viewport() {
    let mut h = harness();
    h.run_steps(3);
    h.state_mut().nudge_goal(0, DVec3::new(-0.15, -0.1, 0.12));
    h.run_steps(40);
    h.state_mut().apply(Command::SetPlaying(false));
    h.run_steps(2);
    let (tris0, lines0, cones0) = {
        let s = h.state().viewport.scene();
        (
            s.tris.len(),
            s.lines.len(),
            count_non_overlay(s, MeshKind::Cone),
        )
    };
    assert_eq!(cones0, 0);

    lab_menu(&mut h, "Manipulability ellipsoid");
    let app = h.state();
    let s = app.viewport.scene();
    assert_eq!(s.tris.len() - tris0, 3 * SceneView::ELLIPSOID_TRIANGLES);
    assert_eq!(s.lines.len() - lines0, SceneView::ELLIPSOID_LINES);

    // the surface is { x : xᵀ (s² J_p J_pᵀ)⁻¹ x = 1 } around the effector, J_p the hand's
    // position rows (an independent Jacobian, unlocked DOFs only: nothing is locked here)
    let hand = app.doc.goals[0].effector;
    let scale = app.lab.jacobian.scale;
    let j = independent_jacobian(app, JacobianSpace::Coordinates);
    let jp = j.rows(0, 3).into_owned();
    let m = &jp * jp.transpose() * (scale * scale);
    let m = DMat3::from_cols_array(&[
        m[(0, 0)],
        m[(1, 0)],
        m[(2, 0)],
        m[(0, 1)],
        m[(1, 1)],
        m[(2, 1)],
        m[(0, 2)],
        m[(1, 2)],
        m[(2, 2)],
    ]);
    let inv = m.inverse();
    let centre = app.doc.world()[hand].translation;
    for v in &s.tris[tris0..] {
        let x = Vec3::from(v.position).as_dvec3() - centre;
        let q = x.dot(inv * x);
        assert!((q - 1.0).abs() < 2e-3, "vertex off the ellipsoid: {q}");
    }

    lab_menu(&mut h, "Jacobian columns as arrows");
    let app = h.state();
    let s = app.viewport.scene();
    let scale = app.lab.jacobian.arrow_scale;
    let columns: Vec<DVec3> = (0..jp.ncols())
        .map(|c| DVec3::new(jp[(0, c)], jp[(1, c)], jp[(2, c)]))
        .filter(|c| c.length() > 1e-9)
        .collect();
    let cones: Vec<_> = s.meshes[MeshKind::Cone.index()]
        .iter()
        .filter(|m| m.flags & FLAG_OVERLAY == 0)
        .collect();
    assert_eq!(cones.len(), columns.len(), "one arrow per moving column");
    // each arrow ends at effector + column × scale
    for c in &columns {
        let tip = centre + *c * scale;
        assert!(
            cones.iter().any(|m| {
                let t = m.world_from_mesh().transform_point3(Vec3::Y).as_dvec3();
                t.distance(tip) < 1e-4
            }),
            "no arrow ends at {tip}"
        );
    }
    // and both go away again
    lab_menu(&mut h, "Manipulability ellipsoid");
    lab_menu(&mut h, "Jacobian columns as arrows");
    let s = h.state().viewport.scene();
    assert_eq!(s.tris.len(), tris0);
    assert_eq!(count_non_overlay(s, MeshKind::Cone), 0);
}

#[test]
fn the_reachable_workspace_is_sampled_once_per_rig_effector_and_lock_change() {
    let mut h = harness();
    h.run_steps(3);
    let lines0 = h.state().viewport.scene().lines.len();
    lab_menu(&mut h, "Reachable workspace");
    h.run_steps(5);
    let app = h.state();
    assert_eq!(app.lab.cloud.computed, 1);
    assert_eq!(app.lab.cloud.points.len(), CLOUD_SAMPLES);
    let hand = app.doc.goals[0].effector;
    assert_eq!(app.lab.cloud.effector, Some(hand));
    assert!(app.viewport.scene().lines.len() >= lines0 + CLOUD_SAMPLES);
    // every point is within the chain's reach of the chain's root
    let rig = app.doc.rig();
    let path = rig.path_to_root(hand);
    let root = path[0];
    let reach: f64 = path
        .iter()
        .filter(|&&j| j != root)
        .map(|&j| rig.joint(j).rest.translation.length())
        .sum();
    let root_at = app.doc.world()[root].translation.as_vec3();
    let far = app
        .lab
        .cloud
        .points
        .iter()
        .map(|p| f64::from(p.distance(root_at)))
        .fold(0.0, f64::max);
    assert!(far <= reach + 1e-4, "{far} > {reach}");
    // a chase moves the pose but not what the cloud depends on
    h.state_mut().nudge_goal(0, DVec3::new(-0.05, -0.05, 0.05));
    h.run_steps(20);
    assert_eq!(h.state().lab.cloud.computed, 1);
    // locking a joint on the chain samples again
    let elbow = h.state().doc.rig().find("elbow_l").expect("elbow_l");
    h.state_mut().apply(Command::SetLocked {
        joint: elbow,
        locked: true,
    });
    h.run_steps(3);
    assert_eq!(h.state().lab.cloud.computed, 2);
    // so does another effector's goal (the last that is on)
    let k = (0..h.state().doc.goals.len())
        .rev()
        .find(|&k| h.state().doc.goals[k].enabled)
        .expect("a goal that is on");
    h.state_mut().apply(Command::Select(Selection::Goal(k)));
    h.run_steps(3);
    let app = h.state();
    assert_eq!(app.lab.cloud.computed, 3);
    assert_eq!(app.lab.cloud.effector, Some(app.doc.goals[k].effector));
}

#[test]
fn two_bone_ghosts_show_both_elbow_solutions() {
    let mut h = harness();
    h.run_steps(2);
    h.state_mut()
        .apply(Command::OpenBuiltin("planar2".to_string()));
    h.run_steps(3);
    // a reachable goal off the stretched line: two elbow solutions
    h.state_mut().nudge_goal(0, DVec3::new(-0.3, -0.25, 0.0));
    h.run_steps(30);
    lab_menu(&mut h, "Two-bone ghosts");
    h.run_steps(2);
    let app = h.state();
    let ghost_tris = |s: &SceneView, c: [u8; 4]| s.tris.iter().filter(|v| v.colour == c).count();
    let rig = app.doc.rig();
    let bones = (0..rig.len())
        .filter(|&j| rig.joint(j).parent.is_some())
        .count();
    let status = app.lab.ghosts.status.clone().expect("a status");
    let shown = status.expect("planar2's chain is a two-bone chain");
    let goal = app.doc.goals[0];
    let goals = app.doc.solver_goals();
    let problem = Problem::new(rig, &goals);
    let solutions = ik::TwoBoneSolver::default()
        .solutions(&problem, &app.doc.q)
        .expect("solutions");
    for (k, colour) in GHOST_COLOURS.iter().enumerate() {
        assert_eq!(shown[k], solutions[k].is_some());
        // one translucent octahedron (8 triangles) per bone per ghost
        let expected = if shown[k] { 3 * 8 * bones } else { 0 };
        assert_eq!(
            ghost_tris(app.viewport.scene(), *colour),
            expected,
            "ghost {k}"
        );
        if let Some(q) = &solutions[k] {
            // each ghost reaches the goal
            let mut world = Vec::new();
            forward_kinematics(rig, q, &mut world);
            assert!(world[goal.effector].translation.distance(goal.position) < 1e-6);
        }
    }
    assert!(shown.iter().any(|&s| s));

    // with the humanoid's four goals there is no single two-bone chain: it says why
    h.state_mut()
        .apply(Command::OpenBuiltin("humanoid".to_string()));
    h.run_steps(3);
    let app = h.state();
    assert!(matches!(app.lab.ghosts.status, Some(Err(_))));
    assert!(GHOST_COLOURS
        .iter()
        .all(|c| ghost_tris(app.viewport.scene(), *c) == 0));
    assert!(app
        .viewport
        .lab
        .note
        .as_deref()
        .is_some_and(|n| n.starts_with("two-bone ghosts:")));
}

/// The lab's windows open beside the rig as the view shows it, not over it: in a 1800×1000
/// window the Jacobian and the residual plot (left) and the race (right) each fit in the strip
/// of the 3D view beside the humanoid's joints, and none covers another.
#[test]
fn lab_windows_open_beside_the_rig() {
    let mut h = crate::common::harness(1800.0, 1000.0);
    h.run_steps(3);
    for item in ["Jacobian", "Race", "Residual plot"] {
        lab_menu(&mut h, item);
    }
    h.run_steps(3);
    let app = h.state();
    let mut rig: Option<egui::Rect> = None;
    for w in app.doc.world() {
        let [x, y] = app
            .viewport
            .screen_position(w.translation)
            .expect("in front of the camera");
        let p = egui::Rect::from_min_max(egui::pos2(x, y), egui::pos2(x, y));
        rig = Some(rig.map_or(p, |r| r.union(p)));
    }
    let rig = rig.expect("joints");
    let view = app.viewport.rect();
    let mut areas: Vec<(&str, egui::Rect)> = Vec::new();
    for title in ["Jacobian", "Race", "Residual"] {
        let area = h
            .query_all_by_label(title)
            .find(|n| n.accesskit_node().role() == Role::Window)
            .unwrap_or_else(|| panic!("no {title} window"))
            .rect();
        assert!(
            !area.intersects(rig),
            "{title} {area:?} covers the rig {rig:?}"
        );
        assert!(
            view.expand(1.0).contains_rect(area),
            "{title} {area:?} outside the view {view:?}"
        );
        for (other, seen) in &areas {
            assert!(
                !area.intersects(*seen),
                "{title} {area:?} covers {other} {seen:?}"
            );
        }
        areas.push((title, area));
    }
}
