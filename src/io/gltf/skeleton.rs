//! Building the rig from the parsed document: which nodes become joints and in what order,
//! their names and kinds, the skins in terms of joints, and a saved pose read back.

use std::collections::HashSet;
use std::path::PathBuf;

use glam::DMat4;

use super::error::{bad, quoted, LoadErrorKind, R};
use super::extras::{has_ik, parse_ik, parse_ik_body, parse_ik_mimic, parse_ik_rest, MimicSpec};
use super::parsed::Parsed;
use super::{RigFile, Skin};
use crate::ik::Hints;
use crate::io::numbers::short_all;
use crate::kinematics::{BallLimits, Joint, JointKind, Mimic, Motion, Rig, Trs};

impl Parsed<'_> {
    pub(super) fn inverse_bind_matrices(&self, k: usize) -> R<Vec<DMat4>> {
        let skin = &self.skins[k];
        let n = skin.joints.len();
        let Some(a) = skin.ibm else {
            return Ok(vec![DMat4::IDENTITY; n]);
        };
        let ctx = format!("{}: inverseBindMatrices accessor {a}", self.skin_label(k));
        let elems = self.read_elements(a, n, &ctx)?;
        let mut out = Vec::with_capacity(n);
        for (j, e) in elems.iter().enumerate() {
            let mut cols = [0.0; 16];
            cols.copy_from_slice(&e[..16]);
            if cols.iter().any(|v| !v.is_finite()) {
                return Err(bad(format!("{ctx}: matrix {j} has non-finite entries")));
            }
            let affine = cols[3].abs() <= 1e-5
                && cols[7].abs() <= 1e-5
                && cols[11].abs() <= 1e-5
                && (cols[15] - 1.0).abs() <= 1e-5;
            // An accessor without bufferView is all zeros, which glTF allows.
            let all_zero = cols.iter().all(|&v| v == 0.0);
            if !affine && !all_zero {
                return Err(bad(format!(
                    "{ctx}: matrix {j} is not affine (last row [{}])",
                    short_all(&[cols[3], cols[7], cols[11], cols[15]], ", ")
                )));
            }
            out.push(DMat4::from_cols_array(&cols));
        }
        Ok(out)
    }

    /// The rig file of the loaded scene, and every buffer's data (empty where unavailable).
    pub(super) fn into_rig_file(mut self, label: &str) -> R<(RigFile, Vec<Vec<u8>>)> {
        let sel = self.select();
        self.warn_ignored_extras(&sel.joint_of_node);
        let made = self.joints(&sel)?;
        let rig = rig_of(made.joints, &made.bone_axis)?;
        let pose = made
            .posed
            .iter()
            .any(Option::is_some)
            .then(|| pose_from_trs(&rig, &made.posed));
        let skins = self.rig_skins(&sel)?;
        let tips = self.bone_tips(&rig, &sel.joint_of_node)?;
        let buffers = self
            .buffers
            .into_iter()
            .map(|b| b.data.unwrap_or_default())
            .collect();
        Ok((
            RigFile {
                path: PathBuf::from(label),
                rig,
                skins,
                scene: self.scene,
                warnings: self.warnings,
                joint_of_node: sel.joint_of_node,
                pose,
                folders: self.folders,
                inputs: self.inputs,
                hints: Hints {
                    tips,
                    grabs: Vec::new(),
                    deforms: None,
                    named: Vec::new(),
                    goals: None,
                },
                z_up: false,
            },
            buffers,
        ))
    }

    /// Which nodes of the loaded scene become joints (see the module docs of [`super`]).
    fn select(&mut self) -> Selection {
        let n = self.nodes.len();
        let roots = self.scene_roots();
        if n > 0 && roots.is_empty() {
            self.warnings.push("the loaded scene has no nodes".into());
        }
        // Nodes of the loaded scene.
        let mut in_scene = vec![false; n];
        let mut stack = roots.clone();
        while let Some(i) = stack.pop() {
            in_scene[i] = true;
            stack.extend(self.nodes[i].children.iter().copied());
        }
        // Skins of the loaded scene.
        let mut used_skins = Vec::new();
        for k in 0..self.skins.len() {
            if in_scene[self.skins[k].joints[0]] {
                used_skins.push(k);
            } else {
                let msg = format!(
                    "{}: its joints are not in the loaded scene; skipped",
                    self.skin_label(k)
                );
                self.warnings.push(msg);
            }
        }
        let mut is_joint = vec![false; n];
        for &k in &used_skins {
            for &j in &self.skins[k].joints {
                is_joint[j] = true;
            }
        }
        let selected: Vec<bool> = if used_skins.is_empty() {
            if !self.skins.is_empty() {
                self.warnings
                    .push("no skin in the loaded scene; the rig is its node hierarchy".into());
            }
            in_scene
        } else {
            let mut sel = vec![false; n];
            for j in (0..n).filter(|&j| is_joint[j]) {
                let mut i = Some(j);
                while let Some(k) = i {
                    if sel[k] {
                        break;
                    }
                    sel[k] = true;
                    i = self.parent[k];
                }
            }
            sel
        };
        let order = self.joint_order(&roots, &selected);
        let mut joint_of_node: Vec<Option<usize>> = vec![None; n];
        for (j, &i) in order.iter().enumerate() {
            joint_of_node[i] = Some(j);
        }
        Selection {
            used_skins,
            is_joint,
            order,
            joint_of_node,
        }
    }

    /// The `selected` nodes in the order of the nodes array when it is parent-first, else in a
    /// depth-first pre-order from the `roots`.
    fn joint_order(&self, roots: &[usize], selected: &[bool]) -> Vec<usize> {
        let n = self.nodes.len();
        let parent_first = (0..n)
            .filter(|&i| selected[i])
            .all(|i| self.parent[i].is_none_or(|p| p < i));
        if parent_first {
            return (0..n).filter(|&i| selected[i]).collect();
        }
        let mut order = Vec::new();
        let mut stack: Vec<usize> = roots.iter().rev().copied().collect();
        while let Some(i) = stack.pop() {
            if !selected[i] {
                continue;
            }
            order.push(i);
            stack.extend(self.nodes[i].children.iter().rev().copied());
        }
        order
    }

    /// Warns about `extras.ik` on nodes that are not joints.
    fn warn_ignored_extras(&mut self, joint_of_node: &[Option<usize>]) {
        for (i, joint) in joint_of_node.iter().enumerate() {
            if joint.is_none() && has_ik(self.nodes[i].extras) {
                let msg = format!(
                    "{}: extras.ik ignored (the node is not part of the rig)",
                    self.node_label(i)
                );
                self.warnings.push(msg);
            }
        }
    }

    /// The joints of the selected nodes: names, kinds, parents, rest transforms.
    fn joints(&mut self, sel: &Selection) -> R<Joints> {
        let order = &sel.order;
        let mut taken: HashSet<String> = HashSet::with_capacity(order.len());
        let mut joints = Vec::with_capacity(order.len());
        let mut bone_axis = Vec::with_capacity(order.len());
        let mut posed: Vec<Option<Trs>> = Vec::with_capacity(order.len());
        let mut mimics: Vec<(usize, String, MimicSpec)> = Vec::new();
        for &i in order {
            let name = self.joint_name(i, &mut taken);
            let node = &self.nodes[i];
            let nl = self.node_label(i);
            let parsed = match node.extras {
                Some(e) => parse_ik(&nl, e).map_err(bad)?,
                None => None,
            };
            let (kind, needs_axis) = match parsed {
                Some(p) => p,
                None if sel.is_joint[i] => (
                    JointKind::Ball {
                        limits: BallLimits::FREE,
                    },
                    true,
                ),
                None => (JointKind::Fixed, false),
            };
            if node.rest.scale.abs().min_element() == 0.0 {
                return Err(LoadErrorKind::Rig(format!(
                    "{nl} has a zero scale, which a rig joint cannot have"
                )));
            }
            let parent = match self.parent[i] {
                None => None,
                Some(p) => Some(sel.joint_of_node[p].ok_or_else(|| {
                    LoadErrorKind::Internal(format!("parent of {nl} is not in the rig"))
                })?),
            };
            let spec = match node.extras {
                Some(e) => parse_ik_mimic(&nl, e).map_err(bad)?,
                None => None,
            };
            if let Some(spec) = spec {
                mimics.push((joints.len(), nl.clone(), spec));
            }
            let saved_rest = match node.extras {
                Some(e) => parse_ik_rest(&nl, e).map_err(bad)?,
                None => None,
            };
            let body = match node.extras {
                Some(e) => parse_ik_body(&nl, e).map_err(bad)?,
                None => None,
            };
            posed.push(saved_rest.map(|_| node.rest));
            joints.push(Joint {
                name,
                parent,
                rest: saved_rest.unwrap_or(node.rest),
                kind,
                source_node: Some(i),
                body: body.map(std::sync::Arc::new),
            });
            bone_axis.push(needs_axis);
        }
        resolve_mimics(&mut joints, mimics)?;
        Ok(Joints {
            joints,
            bone_axis,
            posed,
        })
    }

    /// Node `i`'s joint name: its own, else `node<i>`; one already `taken` becomes `name#<i>`
    /// (with more `#` until unique), with a warning.
    fn joint_name(&mut self, i: usize, taken: &mut HashSet<String>) -> String {
        let base = match self.nodes[i].name {
            Some(s) if !s.is_empty() => s.to_string(),
            _ => format!("node{i}"),
        };
        let mut name = base.clone();
        if taken.contains(&name) {
            name = format!("{base}#{i}");
            while taken.contains(&name) {
                name.push('#');
            }
            self.warnings.push(format!(
                "{}: name already used by another joint; renamed to {}",
                self.node_label(i),
                quoted(&name)
            ));
        }
        taken.insert(name.clone());
        name
    }

    /// The skins of the loaded scene in terms of rig joints.
    fn rig_skins(&self, sel: &Selection) -> R<Vec<Skin>> {
        let mut skins = Vec::with_capacity(sel.used_skins.len());
        for &k in &sel.used_skins {
            let s = &self.skins[k];
            let map = |node: usize| {
                sel.joint_of_node[node].ok_or_else(|| {
                    LoadErrorKind::Internal(format!("skin {k}: node {node} is not in the rig"))
                })
            };
            skins.push(Skin {
                name: s.name.clone().unwrap_or_else(|| format!("skin{k}")),
                source_skin: k,
                joints: s.joints.iter().map(|&j| map(j)).collect::<R<Vec<_>>>()?,
                inverse_bind_matrices: self.inverse_bind_matrices(k)?,
                skeleton: s.skeleton.map(map).transpose()?,
            });
        }
        Ok(skins)
    }
}

/// Which nodes become joints, and in what order.
struct Selection {
    /// The skins of the loaded scene.
    used_skins: Vec<usize>,
    /// Per node: a joint of one of those skins.
    is_joint: Vec<bool>,
    /// The joints' nodes, parents first.
    order: Vec<usize>,
    /// For each node, its joint (`None` for nodes not in the rig).
    joint_of_node: Vec<Option<usize>>,
}

/// The joints as their nodes give them, before the rig is made of them.
struct Joints {
    joints: Vec<Joint>,
    /// Per joint: a default ball, whose twist axis becomes the bone direction.
    bone_axis: Vec<bool>,
    /// For files saved posed: each joint's posed transform (its node's TRS).
    posed: Vec<Option<Trs>>,
}

/// Turns the joints with an `extras.ik.mimic` into followers of the joints their `joint` names
/// (`(joint index, node label, spec)` each), once every joint has its name.
fn resolve_mimics(joints: &mut [Joint], mimics: Vec<(usize, String, MimicSpec)>) -> R<()> {
    let mut follows = vec![false; joints.len()];
    for (i, _, _) in &mimics {
        follows[*i] = true;
    }
    for (i, nl, spec) in mimics {
        let e = |m: String| bad(format!("{nl}: extras.ik.mimic: {m}"));
        let leader = joints
            .iter()
            .position(|j| j.name == spec.joint)
            .ok_or_else(|| {
                e(format!(
                    "the leader {} is not a joint of the rig",
                    quoted(&spec.joint)
                ))
            })?;
        if leader == i {
            return Err(e("a joint cannot mimic itself".into()));
        }
        if follows[leader] {
            return Err(e(format!(
                "the leader {} itself mimics another joint (a leader must be a plain revolute \
                 or prismatic joint)",
                quoted(&spec.joint)
            )));
        }
        match joints[leader].kind {
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {}
            ref k => {
                return Err(e(format!(
                    "the leader {} is a {} joint, not revolute or prismatic",
                    quoted(&spec.joint),
                    k.name()
                )))
            }
        }
        let (motion, axis, limits) = match joints[i].kind {
            JointKind::Revolute { axis, limits } => (Motion::Revolute, axis, limits),
            JointKind::Prismatic { axis, limits } => (Motion::Prismatic, axis, limits),
            ref k => {
                return Err(LoadErrorKind::Internal(format!(
                    "{nl}: a mimic on a {} joint",
                    k.name()
                )))
            }
        };
        joints[i].kind = JointKind::Mimic {
            motion,
            axis,
            limits,
            mimic: Mimic {
                leader,
                multiplier: spec.multiplier,
                offset: spec.offset,
            },
        };
    }
    Ok(())
}

/// The rig of `joints`, default balls (`bone_axis`) twisting about their bone direction; a rig
/// whose rest pose has no finite world transforms is refused.
fn rig_of(mut joints: Vec<Joint>, bone_axis: &[bool]) -> R<Rig> {
    let rig_err = |e: crate::kinematics::KinematicsError| LoadErrorKind::Rig(e.to_string());
    let mut rig = Rig::new(joints.clone()).map_err(rig_err)?;
    if bone_axis.iter().any(|&b| b) {
        for (j, joint) in joints.iter_mut().enumerate() {
            if let (true, JointKind::Ball { limits }) = (bone_axis[j], &mut joint.kind) {
                limits.twist_axis = rig.bone_direction(j);
            }
        }
        rig = Rig::new(joints).map_err(rig_err)?;
    }
    // Every transform is a finite float32, yet their products can overflow (scales of 1e37
    // ten deep): a rig whose rest pose has no finite world transforms is no rig.
    let mut world = Vec::new();
    crate::kinematics::forward_kinematics(&rig, &rig.rest_pose(), &mut world);
    if let Some(j) = world.iter().position(|w| !w.is_finite()) {
        let joint = rig.joint(j);
        let node = joint
            .source_node
            .map_or_else(String::new, |n| format!("node {n} "));
        return Err(LoadErrorKind::Invalid(format!(
            "{node}('{}'): its world transform overflows (the product of the transforms above \
             it is not finite)",
            joint.name.escape_debug()
        )));
    }
    Ok(rig)
}

/// The pose whose local transforms are `posed` (per joint; `None`: at rest): each joint's value
/// read back from `L(q) = T·R·J(q)·S` — a pin's angle about its axis, a prism's travel, a ball's
/// rotation vector, a free joint's translation and rotation — then projected onto the limits.
pub(super) fn pose_from_trs(rig: &Rig, posed: &[Option<Trs>]) -> Vec<f64> {
    use crate::kinematics::so3;
    let mut q = rig.rest_pose();
    for (i, p) in posed.iter().enumerate() {
        let Some(p) = p else { continue };
        let j = rig.joint(i);
        let d = rig.dof_range(i).start;
        let rel = (j.rest.rotation.inverse() * p.rotation).normalize();
        let moved = j.rest.rotation.inverse() * (p.translation - j.rest.translation);
        match &j.kind {
            JointKind::Fixed => {}
            JointKind::Revolute { axis, .. } => {
                let v = so3::log(rel);
                q[d] = v.dot(*axis);
            }
            JointKind::Prismatic { axis, .. } => q[d] = moved.dot(*axis),
            JointKind::Ball { .. } => {
                q[d..d + 3].copy_from_slice(&so3::log(rel).to_array());
            }
            JointKind::Free => {
                q[d..d + 3].copy_from_slice(&moved.to_array());
                q[d + 3..d + 6].copy_from_slice(&so3::log(rel).to_array());
            }
            // a follower's value derives from its leader's
            JointKind::Mimic { .. } => {}
        }
    }
    crate::ik::limits::project(rig, &mut q);
    q
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{load, skin_json};
    use super::*;
    use glam::DVec3;

    #[test]
    fn chain_keeps_node_order_and_kinds() {
        let rf = load(
            r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[
            {"name":"j1","children":[1],"extras":{"ik":{"joint":"revolute","axis":[0,0,1],"limits":[-3,3]}}},
            {"name":"j2","translation":[0,0,1],"children":[2],"extras":{"ik":{"joint":"prismatic","axis":[0,0,1]}}},
            {"name":"j3","translation":[1,0,0],"children":[3],"extras":{"ik":{"joint":"ball"}}},
            {"name":"tip","translation":[1,0,0]}]}"#,
        )
        .expect("loads");
        let names: Vec<&str> = rf.rig.joints().iter().map(|j| j.name.as_str()).collect();
        assert_eq!(names, ["j1", "j2", "j3", "tip"]);
        assert_eq!(rf.rig.dof_names(), ["j1", "j2", "j3.x", "j3.y", "j3.z"]);
        assert_eq!(rf.rig.joint(3).kind, JointKind::Fixed);
        assert_eq!(rf.scene, Some(0));
        assert!(rf.skins.is_empty());
        assert_eq!(rf.joint_of_node, vec![Some(0), Some(1), Some(2), Some(3)]);
    }

    #[test]
    fn children_before_parents_are_reordered_depth_first() {
        let rf = load(
            r#"{"asset":{"version":"2.0"},"nodes":[
            {"name":"leaf"},{"name":"mid","children":[0]},{"name":"root","children":[3,1]},{"name":"side"}]}"#,
        )
        .expect("loads");
        let names: Vec<&str> = rf.rig.joints().iter().map(|j| j.name.as_str()).collect();
        assert_eq!(names, ["root", "side", "mid", "leaf"]);
        assert_eq!(rf.rig.joint(2).parent, Some(0));
        assert_eq!(rf.rig.joint(3).parent, Some(2));
        assert_eq!(rf.rig.joint(3).source_node, Some(0));
        assert_eq!(rf.scene, None);
    }

    #[test]
    fn unnamed_and_duplicate_names() {
        let rf = load(
            r#"{"asset":{"version":"2.0"},"nodes":[
            {"name":"a","children":[1,2,3,4]},{"name":"a"},{},{"name":"node2"},{"name":""}]}"#,
        )
        .expect("loads");
        let names: Vec<&str> = rf.rig.joints().iter().map(|j| j.name.as_str()).collect();
        assert_eq!(names, ["a", "a#1", "node2", "node2#3", "node4"]);
        assert_eq!(rf.warnings.len(), 2, "{:?}", rf.warnings);
    }

    #[test]
    fn small_skin_from_data_uri() {
        let rf = load(&skin_json(2)).expect("loads");
        let names: Vec<&str> = rf.rig.joints().iter().map(|j| j.name.as_str()).collect();
        // Armature is the hip's ancestor (kept, fixed); the mesh node is not a joint.
        assert_eq!(names, ["Armature", "hip", "knee"]);
        assert_eq!(rf.rig.joint(0).kind, JointKind::Fixed);
        assert_eq!(rf.skins.len(), 1);
        let s = &rf.skins[0];
        assert_eq!(s.name, "legs");
        assert_eq!(s.joints, vec![2, 1]);
        assert_eq!(s.skeleton, Some(1));
        assert_eq!(s.inverse_bind_matrices[1].w_axis.y, -1.0);
        // Default balls twist about the bone direction (+Y for the hip, leaf default for knee).
        match &rf.rig.joint(1).kind {
            JointKind::Ball { limits } => assert!((limits.twist_axis - DVec3::Y).length() < 1e-12),
            k => panic!("hip is {k:?}"),
        }
        assert_eq!(rf.rig.dof_count(), 6);
        assert_eq!(rf.joint_of_node[3], None);
    }

    #[test]
    fn skins_outside_the_loaded_scene_are_skipped() {
        let rf = load(
            r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]},{"nodes":[1,3]}],
            "nodes":[{"name":"prop"},{"name":"hip","children":[2]},{"name":"knee"},{"mesh":0,"skin":0}],
            "skins":[{"joints":[1,2]}],
            "meshes":[{"primitives":[{"attributes":{"POSITION":0,"JOINTS_0":1,"WEIGHTS_0":2}}]}],
            "accessors":[{"componentType":5126,"count":1,"type":"VEC3","min":[0,0,0],"max":[0,0,0]},
                         {"componentType":5121,"count":1,"type":"VEC4"},
                         {"componentType":5126,"count":1,"type":"VEC4"}]}"#,
        )
        .expect("loads");
        assert_eq!(rf.rig.len(), 1);
        assert_eq!(rf.rig.joint(0).name, "prop");
        assert!(rf.skins.is_empty());
        assert!(rf
            .warnings
            .iter()
            .any(|w| w.contains("skin 0") && w.contains("skipped")));
    }

    fn mimic_file(wrist: &str, finger2: &str) -> String {
        format!(
            r#"{{"asset":{{"version":"2.0"}},"nodes":[
            {{"name":"base","children":[1],"extras":{{"ik":{{"joint":"ball"}}}}}},
            {{"name":"wrist","children":[2,3],"extras":{{"ik":{wrist}}}}},
            {{"name":"finger1","extras":{{"ik":{{"joint":"prismatic","axis":[0,1,0]}}}}}},
            {{"name":"finger2","extras":{{"ik":{finger2}}}}}]}}"#
        )
    }

    #[test]
    fn mimic_leaders_resolve_by_name_in_any_order() {
        use crate::kinematics::{Mimic, Motion};
        // finger2 follows finger1 (a sibling); wrist follows finger2's leader... finger1 too,
        // though finger1 comes after it
        let rf = load(&mimic_file(
            r#"{"joint":"pin","axis":[0,0,1],"mimic":{"joint":"finger1","offset":0.5}}"#,
            r#"{"joint":"prismatic","axis":[0,1,0],"limits":[-1,1],"mimic":{"joint":"finger1","multiplier":-1}}"#,
        ))
        .expect("loads");
        assert_eq!(
            rf.rig.dof_names(),
            ["base.x", "base.y", "base.z", "finger1"]
        );
        assert_eq!(
            rf.rig.joint(1).kind,
            JointKind::Mimic {
                motion: Motion::Revolute,
                axis: DVec3::Z,
                limits: None,
                mimic: Mimic {
                    leader: 2,
                    multiplier: 1.0,
                    offset: 0.5
                }
            }
        );
        assert_eq!(rf.rig.followers(2), &[1, 3]);
    }

    #[test]
    fn bad_mimics_are_one_line_errors_naming_the_node() {
        use super::super::test_util::err;
        let plain = r#"{"joint":"revolute","axis":[0,0,1]}"#;
        let cases = [
            (
                r#"{"joint":"prismatic","axis":[0,1,0],"mimic":{"joint":"thumb"}}"#,
                "the leader 'thumb' is not a joint of the rig",
            ),
            (
                r#"{"joint":"prismatic","axis":[0,1,0],"mimic":{"joint":"base"}}"#,
                "the leader 'base' is a ball joint",
            ),
            (
                r#"{"joint":"prismatic","axis":[0,1,0],"mimic":{"joint":"finger2"}}"#,
                "cannot mimic itself",
            ),
            (
                r#"{"joint":"prismatic","axis":[0,1,0],"mimic":{"joint":"finger1","multiplier":"x"}}"#,
                "multiplier must be a finite number",
            ),
            (
                r#"{"joint":"prismatic","axis":[0,1,0],"mimic":{"joint":"finger1","gain":2}}"#,
                "unexpected key 'gain'",
            ),
            (
                r#"{"joint":"prismatic","axis":[0,1,0],"mimic":"finger1"}"#,
                "must be an object",
            ),
            (
                r#"{"joint":"prismatic","axis":[0,1,0],"mimic":{"multiplier":2}}"#,
                "is missing",
            ),
            (
                r#"{"joint":"ball","mimic":{"joint":"finger1"}}"#,
                "unexpected key 'mimic'",
            ),
        ];
        for (finger2, want) in cases {
            let e = err(&mimic_file(plain, finger2));
            assert!(
                e.starts_with("test.gltf: node 3 ('finger2'): extras.ik"),
                "{e}"
            );
            assert!(e.contains(want), "{e} should contain {want}");
            assert!(!e.contains('\n'), "{e}");
        }
        // a leader that itself mimics
        let e = err(&mimic_file(
            r#"{"joint":"revolute","axis":[0,0,1],"mimic":{"joint":"finger1"}}"#,
            r#"{"joint":"revolute","axis":[0,0,1],"mimic":{"joint":"wrist"}}"#,
        ));
        assert!(
            e.contains("node 3 ('finger2')") && e.contains("itself mimics"),
            "{e}"
        );
    }
}
