//! What a file says about its joints beyond their kinds: bone tips (`extras.ik.tip`, end
//! nodes) and the joints a VRM humanoid names.

use glam::DVec3;
use serde_json::Value;

use super::error::{bad, R};
use super::extras::parse_ik_tip;
use super::parsed::Parsed;
use crate::ik::Role;
use crate::kinematics::Rig;

impl Parsed<'_> {
    /// Each joint's bone tip: `extras.ik.tip`, else (for a joint with no child in the rig) an
    /// end node the rig leaves out.
    pub(super) fn bone_tips(
        &self,
        rig: &Rig,
        joint_of_node: &[Option<usize>],
    ) -> R<Vec<Option<DVec3>>> {
        let mut tips: Vec<Option<DVec3>> = vec![None; rig.len()];
        for (j, tip) in tips.iter_mut().enumerate() {
            let Some(i) = rig.joint(j).source_node else {
                continue;
            };
            let nl = self.node_label(i);
            *tip = match self.nodes[i].extras {
                Some(e) => parse_ik_tip(&nl, e).map_err(bad)?,
                None => None,
            };
            if tip.is_none() && rig.children(j).is_empty() {
                *tip = self.nodes[i]
                    .children
                    .iter()
                    .filter(|&&c| joint_of_node[c].is_none())
                    .map(|&c| self.nodes[c].rest.translation)
                    .find(|t| t.length() > 0.0 && t.is_finite());
            }
        }
        Ok(tips)
    }
}

/// The joints a VRM humanoid names for the default goals' roles (VRM 0.x:
/// `extensions.VRM.humanoid.humanBones[] {bone, node}`; VRM 1.0:
/// `extensions.VRMC_vrm.humanoid.humanBones {bone: {node}}`). Anything malformed is ignored.
pub(super) fn vrm_roles(root: &Value, joint_of_node: &[Option<usize>]) -> Vec<(Role, usize)> {
    let role = |bone: &str| match bone {
        "leftHand" => Some(Role::HandLeft),
        "rightHand" => Some(Role::HandRight),
        "leftFoot" => Some(Role::FootLeft),
        "rightFoot" => Some(Role::FootRight),
        "head" => Some(Role::Head),
        _ => None,
    };
    let joint = |node: Option<&Value>| {
        node.and_then(Value::as_u64)
            .and_then(|n| usize::try_from(n).ok())
            .and_then(|n| joint_of_node.get(n).copied().flatten())
    };
    let ext = root.get("extensions");
    let mut out = Vec::new();
    if let Some(Value::Array(bones)) = ext
        .and_then(|e| e.get("VRM"))
        .and_then(|v| v.get("humanoid"))
        .and_then(|h| h.get("humanBones"))
    {
        for b in bones {
            if let (Some(r), Some(j)) = (
                b.get("bone").and_then(Value::as_str).and_then(role),
                joint(b.get("node")),
            ) {
                out.push((r, j));
            }
        }
    }
    if let Some(Value::Object(bones)) = ext
        .and_then(|e| e.get("VRMC_vrm"))
        .and_then(|v| v.get("humanoid"))
        .and_then(|h| h.get("humanBones"))
    {
        for (name, b) in bones {
            if let (Some(r), Some(j)) = (role(name), joint(b.get("node"))) {
                out.push((r, j));
            }
        }
    }
    out
}

/// What `asset.extras.ik` (written by the URDF conversion) says about the whole file.
#[derive(Debug, Default)]
pub(super) struct AssetIk {
    /// `"up": "z"`.
    pub z_up: bool,
    /// `"default_goals": [{"effector": name, "chain_root": name}]`, as joint indices.
    pub goals: Option<Vec<(usize, usize)>>,
    /// `"pose": {"state": name, "values": {joint: value}}` (an SRDF's opening state): the rest
    /// pose with those pin and prism joints set (clamped into their limits).
    pub pose: Option<Vec<f64>>,
}

/// Reads `asset.extras.ik`; entries naming no joint, and anything malformed, are ignored.
pub(super) fn asset_ik(root: &Value, rig: &crate::kinematics::Rig) -> AssetIk {
    let Some(ik) = root
        .get("asset")
        .and_then(|a| a.get("extras"))
        .and_then(|e| e.get("ik"))
    else {
        return AssetIk::default();
    };
    let pose = ik
        .get("pose")
        .and_then(|p| p.get("values"))
        .and_then(Value::as_object)
        .map(|values| {
            let mut q = rig.rest_pose();
            for (name, v) in values {
                let (Some(j), Some(v)) = (rig.find(name), v.as_f64()) else {
                    continue;
                };
                if rig.joint(j).kind.mimic().is_some() {
                    // a follower's value comes from its leader's
                    continue;
                }
                if let (Some(d), Some(l)) = (rig.value_dof(j), rig.joint(j).kind.dof_limits()) {
                    q[d] = l.clamp(v);
                } else if let Some(d) = rig.value_dof(j) {
                    q[d] = v;
                }
            }
            q
        });
    let z_up = ik.get("up").and_then(Value::as_str) == Some("z");
    let goals = ik.get("default_goals").and_then(Value::as_array).map(|a| {
        a.iter()
            .filter_map(|g| {
                let e = rig.find(g.get("effector")?.as_str()?)?;
                let r = rig.find(g.get("chain_root")?.as_str()?)?;
                Some((e, r))
            })
            .collect()
    });
    AssetIk { z_up, goals, pose }
}
