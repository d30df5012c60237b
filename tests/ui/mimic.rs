//! A rig with mimic joints in the app: a follower's value slider shows its derived value and
//! is disabled, labelled with its coupling; kind edits that would break a coupling are refused.
#![cfg(feature = "gui")]

use egui_kittest::kittest::{NodeT, Queryable};
use ik_playground::app::{Command, Selection};
use ik_playground::kinematics::JointKind;

/// An elbow, and a gripper whose finger2 mimics finger1 (×−1 + 0.01).
const GRIPPER: &str = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[
  {"name":"elbow","children":[1],"extras":{"ik":{"joint":"revolute","axis":[0,0,1],"limits":[-2,2]}}},
  {"name":"hand","translation":[0.5,0,0],"children":[2,3]},
  {"name":"finger1","translation":[0.1,0.02,0],"extras":{"ik":{"joint":"prismatic","axis":[0,1,0],"limits":[-0.04,0.04]}}},
  {"name":"finger2","translation":[0.1,-0.02,0],"extras":{"ik":{"joint":"prismatic","axis":[0,1,0],
    "limits":[-0.05,0.05],"mimic":{"joint":"finger1","multiplier":-1,"offset":0.01}}}}]}"#;

#[test]
fn a_follower_shows_its_value_read_only_and_keeps_its_coupling() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("gripper.gltf");
    std::fs::write(&path, GRIPPER).expect("write");
    let mut h = crate::common::harness(1280.0, 720.0);
    h.run_steps(3);
    h.state_mut().apply(Command::Open(path));
    h.state_mut().wait_for_load();
    h.run_steps(3);
    assert!(
        h.state().messages.error.is_none(),
        "{:?}",
        h.state().messages.error
    );
    let rig = h.state().doc.rig().clone();
    let (f1, f2) = (rig.find("finger1").unwrap(), rig.find("finger2").unwrap());
    let dof = rig.dof_range(f1).start;
    h.state_mut().apply(Command::SetDof { dof, value: 0.03 });
    h.state_mut().apply(Command::Select(Selection::Joint(f2)));
    h.run_steps(3);
    let _ = h.get_by_label_contains("mimics finger1 (×-1 + 0.01)");
    let slider = h.get_by_role_and_label(egui::accesskit::Role::Slider, "finger2 value");
    assert!(
        slider.accesskit_node().is_disabled(),
        "the slider is read-only"
    );
    let shown = slider.accesskit_node().numeric_value().expect("a value");
    assert!((shown - (-0.03 + 0.01)).abs() < 1e-9, "{shown}");

    // the follower's kind, and the leader's to one a follower cannot follow, stay as they are
    let before = h.state().doc.rig().joint(f2).kind.clone();
    h.state_mut().apply(Command::SetJointKind {
        joint: f2,
        kind: JointKind::Fixed,
    });
    let msg = h.state().messages.error.clone().unwrap_or_default();
    assert!(msg.contains("'finger2' mimics 'finger1'"), "{msg}");
    assert_eq!(h.state().doc.rig().joint(f2).kind, before);
    h.state_mut().messages.error = None;
    h.state_mut().apply(Command::SetJointKind {
        joint: f1,
        kind: JointKind::Free,
    });
    let msg = h.state().messages.error.clone().unwrap_or_default();
    assert!(msg.contains("'finger1' leads 1 mimic follower"), "{msg}");
    assert!(h.state().doc.rig().joint(f1).kind.motion().is_some());
    // the leader may change its axis, the coupling kept
    h.state_mut().messages.error = None;
    h.state_mut().apply(Command::SetJointKind {
        joint: f1,
        kind: JointKind::Prismatic {
            axis: glam::DVec3::X,
            limits: None,
        },
    });
    assert!(h.state().messages.error.is_none());
    assert_eq!(h.state().doc.rig().followers(f1), &[f2]);
    h.run_steps(2);
}
