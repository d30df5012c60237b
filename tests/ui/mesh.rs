//! Skinned meshes in the real window (egui_kittest, wgpu on whatever adapter is present — a CPU
//! one in CI): every humanoid of `../shared/gltf` (the corpus beside the project, read-only)
//! opens with its mesh uploaded and skinned on the GPU, and dragging a hand's goal with the
//! mouse deforms the mesh: the vertices bound to the hand follow it, and the GPU draws them
//! where they went.
#![cfg(feature = "gui")]

use egui_kittest::Harness;
use glam::{DVec3, Vec3};
use ik_playground::app::{Command, PlaygroundApp};
use ik_playground::render::ViewMode;

/// (file under ../shared/gltf, a joint of the left hand: the wrist, or a finger where the hand is
/// skinned to the forearm)
const HUMANOIDS: &[(&str, &str)] = &[
    ("CesiumMan/CesiumMan.glb", "Skeleton_arm_joint_L__2_"),
    ("RiggedFigure/RiggedFigure.glb", "arm_joint_L_3"),
    ("Cryptovoxels_VRM/cryptovoxels.vrm", "Left wrist"),
    ("RobotExpressive/RobotExpressive.glb", "Middle2.L"),
    ("RobotExpressive_raylib/robot.glb", "Middle2.L"),
];

fn harness() -> Harness<'static, PlaygroundApp> {
    let mut h = crate::common::harness(1280.0, 720.0);
    h.run_steps(2);
    h
}

fn pixel_difference(a: &image::RgbaImage, b: &image::RgbaImage, centre: egui::Pos2, r: f32) -> f64 {
    let mut sum = 0.0;
    let mut n = 0usize;
    let (x0, x1) = ((centre.x - r).max(0.0) as u32, (centre.x + r) as u32);
    let (y0, y1) = ((centre.y - r).max(0.0) as u32, (centre.y + r) as u32);
    for y in y0..y1.min(a.height()) {
        for x in x0..x1.min(a.width()) {
            let (p, q) = (a.get_pixel(x, y), b.get_pixel(x, y));
            sum += (0..3)
                .map(|c| (f64::from(p[c]) - f64::from(q[c])).abs())
                .sum::<f64>();
            n += 1;
        }
    }
    sum / (3.0 * n.max(1) as f64)
}

#[test]
fn dragging_a_hand_deforms_each_humanoids_mesh() {
    let Some(root) = crate::common::shared_or_skip("gltf") else {
        return;
    };
    let mut h = harness();
    assert_eq!(
        h.state().viewport.gpu_skinning(),
        Some(true),
        "the test adapter must run the skinning shader"
    );
    for &(file, hand_name) in HUMANOIDS {
        let path = root.join(file);
        h.state_mut().apply(Command::Open(path.clone()));
        h.state_mut().wait_for_load();
        h.run_steps(3);
        let app = h.state();
        assert!(
            app.messages.error.is_none(),
            "{file}: {:?}",
            app.messages.error
        );
        let model = app.doc.model.clone().unwrap_or_else(|| {
            panic!("{file}: no mesh ({:?})", app.doc.model_note);
        });
        assert_eq!(app.viewport.uploaded_model(), Some(model.id), "{file}");
        assert_eq!(
            app.viewport.scene().skin_palette.len(),
            model.palette_len(),
            "{file}"
        );
        let hand = app.doc.rig().find(hand_name).expect("hand joint");
        let bound: Vec<usize> = (0..model.vertices.len())
            .filter(|&v| model.joint_weight(v, hand) > 0.9)
            .collect();
        assert!(!bound.is_empty(), "{file}: no vertex bound to {hand_name}");

        // A goal on the hand, dragged with the mouse towards the body and down.
        // Only the hand's goal (the default goals on neighbouring fingers overlap on screen).
        while let Some(other) = h.state().doc.goals.iter().position(|g| g.effector != hand) {
            h.state_mut().apply(Command::RemoveGoal(other));
        }
        h.run_steps(2);
        let k = match h.state().doc.goals.iter().position(|g| g.effector == hand) {
            Some(k) => k,
            None => {
                h.state_mut().apply(Command::AddGoal { effector: hand });
                h.run_steps(3);
                h.state().doc.goals.len() - 1
            }
        };
        let start = h.state().doc.goals[k].position;
        let hand_before = h.state().doc.world()[hand].translation;
        let before_mesh = model.skin_cpu(&h.state().viewport.scene().skin_palette);
        let screen = |h: &Harness<'_, PlaygroundApp>, p: DVec3| {
            let s = h.state().viewport.screen_position(p).expect("on screen");
            egui::pos2(s[0], s[1])
        };
        let from = screen(&h, start);
        let to = from + egui::vec2(-60.0, 70.0);
        h.drag_at(from);
        h.run_steps(2);
        for i in 1..=12 {
            h.hover_at(from + (to - from) * (i as f32 / 12.0));
            h.run_steps(1);
        }
        h.drop_at(to);
        h.run_steps(40);

        let app = h.state();
        let goal = app.doc.goals[k].position;
        assert!(
            (goal - start).length() > 1e-3,
            "{file}: the goal did not move"
        );
        let moved = app.doc.world()[hand].translation - hand_before;
        assert!(
            moved.length() > 0.5 * (goal - start).length(),
            "{file}: the hand barely followed ({} of {})",
            moved.length(),
            (goal - start).length()
        );
        let after_mesh = model.skin_cpu(&app.viewport.scene().skin_palette);
        let mean: Vec3 = bound
            .iter()
            .map(|&v| after_mesh[v] - before_mesh[v])
            .sum::<Vec3>()
            / bound.len() as f32;
        assert!(
            f64::from(mean.length()) > 0.5 * moved.length(),
            "{file}: the hand's vertices moved {} for a hand move of {}",
            mean.length(),
            moved.length()
        );
        // On screen: a vertex of the hand or forearm (away from the goal handle) is drawn where
        // it went —
        // the mesh view differs from the skeleton view there.
        let to_screen = |h: &Harness<'_, PlaygroundApp>, p: Vec3| screen(h, p.as_dvec3());
        let goal_px = screen(&h, goal);
        let forearm = h.state().doc.rig().joint(hand).parent;
        let arm: Vec<usize> = (0..model.vertices.len())
            .filter(|&v| {
                model.joint_weight(v, hand) + forearm.map_or(0.0, |p| model.joint_weight(v, p))
                    > 0.9
            })
            .collect();
        let Some(&v) = arm
            .iter()
            .filter(|&&v| to_screen(&h, after_mesh[v]).distance(goal_px) > 14.0)
            .max_by(|&&a, &&b| {
                let da = to_screen(&h, after_mesh[a]).distance(goal_px);
                let db = to_screen(&h, after_mesh[b]).distance(goal_px);
                da.total_cmp(&db)
            })
        else {
            panic!("{file}: every hand and forearm vertex is under the goal handle");
        };
        let at = to_screen(&h, after_mesh[v]);
        h.state_mut().viewport.view = ViewMode::Mesh;
        h.run_steps(1);
        let mesh_image = h.render().expect("render");
        h.state_mut().viewport.view = ViewMode::Skeleton;
        h.run_steps(1);
        let skeleton_image = h.render().expect("render");
        h.state_mut().viewport.view = ViewMode::XRay;
        let ppp = h.ctx.pixels_per_point();
        let diff = pixel_difference(
            &mesh_image,
            &skeleton_image,
            egui::pos2(at.x * ppp, at.y * ppp),
            2.0 * ppp,
        );
        assert!(
            diff > 6.0,
            "{file}: no mesh drawn where the hand's vertex {v} went ({diff:.1})"
        );
    }
}

/// The View menu switches between x-ray, both, mesh and skeleton; the scene follows (no bones
/// in mesh view, bones in the overlay layer in x-ray), and a rig without a mesh greys the modes
/// out and shows its skeleton.
#[test]
fn the_view_menu_switches_mesh_and_skeleton() {
    use egui_kittest::kittest::Queryable;
    use ik_playground::render::{MeshKind, FLAG_OVERLAY};
    let Some(root) = crate::common::shared_or_skip("gltf") else {
        return;
    };
    let mut h = harness();
    h.state_mut().apply(Command::Open(root.join("Fox/Fox.glb")));
    h.state_mut().wait_for_load();
    h.run_steps(3);
    let bones = |h: &Harness<'_, PlaygroundApp>| {
        h.state().viewport.scene().meshes[MeshKind::Bone.index()].clone()
    };
    assert_eq!(h.state().viewport.view, ViewMode::XRay);
    assert!(!bones(&h).is_empty());
    assert!(bones(&h).iter().all(|b| b.flags & FLAG_OVERLAY != 0));
    for (label, mode) in [
        ("Show: mesh", ViewMode::Mesh),
        ("Show: both", ViewMode::Both),
        ("Show: skeleton", ViewMode::Skeleton),
        ("Show: x-ray", ViewMode::XRay),
    ] {
        h.get_by_label("View").click();
        h.run_steps(2);
        h.get_by_label(label).click();
        h.run_steps(2);
        assert_eq!(h.state().viewport.view, mode, "{label}");
        let scene = h.state().viewport.scene();
        assert_eq!(bones(&h).is_empty(), mode == ViewMode::Mesh, "{label}");
        assert_eq!(
            scene.skin_palette.is_empty(),
            mode == ViewMode::Skeleton,
            "{label}"
        );
        if mode == ViewMode::Both {
            assert!(bones(&h).iter().all(|b| b.flags & FLAG_OVERLAY == 0));
        }
        // close the menu
        h.key_press(egui::Key::Escape);
        h.run_steps(1);
    }
    // a built-in rig has no mesh: its skeleton is drawn whatever the mode
    h.state_mut().viewport.view = ViewMode::Mesh;
    h.state_mut().apply(Command::OpenBuiltin("humanoid".into()));
    h.run_steps(3);
    assert!(h.state().doc.model.is_none());
    assert!(!bones(&h).is_empty());
    assert!(h.state().viewport.scene().skin_palette.is_empty());
}
