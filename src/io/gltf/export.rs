//! Writing rigs as glTF 2.0 JSON: every joint a node with its rest TRS and its joint metadata in
//! `extras.ik` (the schema [`super::parse_ik_extras`] reads), so a written file
//! loads back as the same rig.

use serde_json::{json, Map, Value};

use crate::kinematics::{JointKind, Rig};

/// `extras.ik` for a joint kind.
#[must_use]
pub fn ik_extras(kind: &JointKind) -> Value {
    match kind {
        JointKind::Fixed => json!({"joint": "fixed"}),
        JointKind::Revolute { axis, limits } | JointKind::Prismatic { axis, limits } => {
            let mut m = Map::new();
            let name = if matches!(kind, JointKind::Revolute { .. }) {
                "revolute"
            } else {
                "prismatic"
            };
            m.insert("joint".into(), json!(name));
            m.insert("axis".into(), json!(axis.to_array()));
            if let Some(l) = limits {
                m.insert("limits".into(), json!([l.lo, l.hi]));
            }
            Value::Object(m)
        }
        JointKind::Ball { limits } => {
            let mut m = Map::new();
            m.insert("joint".into(), json!("ball"));
            if let Some(s) = limits.swing {
                m.insert("swing".into(), json!(s));
            }
            if let Some(t) = limits.twist {
                m.insert("twist".into(), json!([t.lo, t.hi]));
            }
            if limits.is_limited() {
                m.insert("twist_axis".into(), json!(limits.twist_axis.to_array()));
            }
            Value::Object(m)
        }
        JointKind::Free => json!({"joint": "free"}),
    }
}

/// The rig as a glTF document (nodes and one scene only), `generator` naming who wrote it.
#[must_use]
pub fn rig_to_gltf(rig: &Rig, generator: &str) -> Value {
    let nodes: Vec<Value> = rig
        .joints()
        .iter()
        .enumerate()
        .map(|(i, j)| {
            let mut n = Map::new();
            n.insert("name".into(), json!(j.name));
            n.insert("translation".into(), json!(j.rest.translation.to_array()));
            n.insert("rotation".into(), json!(j.rest.rotation.to_array()));
            n.insert("scale".into(), json!(j.rest.scale.to_array()));
            let children = rig.children(i);
            if !children.is_empty() {
                n.insert("children".into(), json!(children));
            }
            n.insert("extras".into(), json!({"ik": ik_extras(&j.kind)}));
            Value::Object(n)
        })
        .collect();
    json!({
        "asset": {"version": "2.0", "generator": generator},
        "scene": 0,
        "scenes": [{"nodes": rig.roots()}],
        "nodes": nodes,
    })
}
