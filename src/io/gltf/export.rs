//! Writing rigs as glTF 2.0 JSON: every joint a node with its rest TRS and its joint metadata in
//! `extras.ik` (the schema [`super::parse_ik_extras`] reads), so a written file
//! loads back as the same rig.

use serde_json::{json, Map, Value};

use crate::kinematics::{JointKind, Mimic, Rig};

/// `extras.ik` for joint `i` of `rig` (a mimic follower's `mimic` names its leader), with its
/// body's shapes and mass ([`super::extras::body_json`]).
#[must_use]
pub fn ik_extras(rig: &Rig, i: usize) -> Value {
    let mut v = kind_extras(rig, i);
    if let Some(b) = rig.body(i).and_then(super::extras::body_json) {
        v["body"] = b;
    }
    v
}

fn kind_extras(rig: &Rig, i: usize) -> Value {
    let kind = &rig.joint(i).kind;
    match kind {
        JointKind::Fixed => json!({"joint": "fixed"}),
        JointKind::Mimic {
            motion,
            axis,
            limits,
            mimic,
        } => {
            let mut m = Map::new();
            m.insert("joint".into(), json!(motion.name()));
            m.insert("axis".into(), json!(axis.to_array()));
            if let Some(l) = limits {
                m.insert("limits".into(), json!([l.lo, l.hi]));
            }
            m.insert("mimic".into(), mimic_json(rig, mimic));
            Value::Object(m)
        }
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

/// `{"joint": leader name, "multiplier": m, "offset": o}`: the `mimic` of `extras.ik` and of the
/// pose JSON.
#[must_use]
pub fn mimic_json(rig: &Rig, mimic: &Mimic) -> Value {
    json!({
        "joint": rig.joints().get(mimic.leader).map_or("", |j| j.name.as_str()),
        "multiplier": mimic.multiplier,
        "offset": mimic.offset,
    })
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
            n.insert("extras".into(), json!({"ik": ik_extras(rig, i)}));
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
