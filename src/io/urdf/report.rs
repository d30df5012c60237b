//! What a URDF's conversion found beyond the rig: the robot's name, its meshes found and
//! missing, the SRDF its default goals came from, and per joint and link what the rig's kinds
//! do not say (the URDF type, velocity and effort limits, the node each link became).

use std::path::PathBuf;

use super::Converted;

/// What a URDF's conversion found, beyond the rig.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UrdfReport {
    pub robot: String,
    pub meshes_found: usize,
    pub meshes_missing: Vec<String>,
    pub srdf: Option<PathBuf>,
    /// Per URDF joint (and each node of a planar joint), what the rig's kind does not say.
    pub joints: Vec<UrdfJointInfo>,
    /// Per URDF link, the rig node it became (its own name, or `name#link` where a joint has
    /// that name).
    pub links: Vec<(String, String)>,
}

/// A URDF joint's metadata: its URDF type and its `limit` element's velocity and effort.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UrdfJointInfo {
    /// The rig node.
    pub node: String,
    /// `revolute`, `continuous`, `prismatic`, `fixed`, `floating` or `planar`.
    pub urdf_type: String,
    pub velocity: Option<f64>,
    pub effort: Option<f64>,
}

impl UrdfReport {
    /// The metadata of rig node `node`, if it is a URDF joint's.
    #[must_use]
    pub fn joint(&self, node: &str) -> Option<&UrdfJointInfo> {
        self.joints.iter().find(|j| j.node == node)
    }

    /// The report of a conversion: its counts, and the per-node metadata it wrote in the
    /// converted document's `extras.urdf`.
    #[must_use]
    pub fn of(c: &Converted) -> Self {
        let mut r = Self {
            robot: c.robot.clone(),
            meshes_found: c.meshes_found,
            meshes_missing: c.meshes_missing.clone(),
            srdf: c.srdf.clone(),
            ..Self::default()
        };
        r.fill_from(&c.json);
        r
    }

    /// Reads the per-node metadata from the converted document's `extras.urdf`.
    fn fill_from(&mut self, doc: &serde_json::Value) {
        let Some(nodes) = doc["nodes"].as_array() else {
            return;
        };
        for n in nodes {
            let name = n["name"].as_str().unwrap_or_default().to_string();
            let u = &n["extras"]["urdf"];
            match u["type"].as_str() {
                Some("link") => {
                    let link = u["link"].as_str().unwrap_or(&name).to_string();
                    self.links.push((link, name));
                }
                Some(t) => self.joints.push(UrdfJointInfo {
                    node: name,
                    urdf_type: t.to_string(),
                    velocity: u["velocity"].as_f64(),
                    effort: u["effort"].as_f64(),
                }),
                None => {}
            }
        }
    }
}
