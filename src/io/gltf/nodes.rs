//! Nodes, their hierarchy and the scenes: each node's references and rest transform (TRS, or a
//! matrix decomposed into TRS), parents and cycles found without recursion, scene roots.

use glam::{DMat3, DQuat, DVec3};
use serde_json::Value;

use super::error::{bad, R};
use super::json::{check_name, Obj};
use super::parsed::Parsed;
use crate::io::numbers::{short, short_all};
use crate::kinematics::Trs;

/// A node: its references, its children and its rest transform.
pub(super) struct NodeInfo<'v> {
    pub(super) name: Option<&'v str>,
    pub(super) children: Vec<usize>,
    pub(super) rest: Trs,
    pub(super) mesh: Option<usize>,
    pub(super) skin: Option<usize>,
    pub(super) extras: Option<&'v Value>,
}

const UNIT_TOLERANCE: f64 = 1e-5;

impl<'v> Parsed<'v> {
    pub(super) fn parse_nodes(
        &mut self,
        objs: &[Obj<'v>],
        skin_count: usize,
        camera_count: usize,
    ) -> R<()> {
        let n = objs.len();
        for (i, o) in objs.iter().enumerate() {
            let name = o.string("name")?;
            let what = &o.what;
            let children = o.index_list("children", n, "node")?.unwrap_or_default();
            if children.contains(&i) {
                return Err(bad(format!("{what}: lists itself as a child")));
            }
            let mesh = o.index("mesh", self.meshes.len(), "mesh")?;
            let skin = o.index("skin", skin_count, "skin")?;
            o.index("camera", camera_count, "camera")?;
            let weights = match o.array("weights")? {
                None => None,
                Some(w) => {
                    if w.iter().any(|x| !x.is_number()) {
                        return Err(bad(format!("{what}: weights must be numbers")));
                    }
                    Some(w.len())
                }
            };
            if skin.is_some() && mesh.is_none() {
                return Err(bad(format!("{what}: has a skin but no mesh")));
            }
            if weights.is_some() && mesh.is_none() {
                return Err(bad(format!("{what}: has morph weights but no mesh")));
            }
            if let Some(m) = mesh {
                let mi = &self.meshes[m];
                if let Some(w) = weights {
                    if w != mi.targets {
                        return Err(bad(format!(
                            "{what}: has {w} morph weights, but mesh {m} has {} morph targets",
                            mi.targets
                        )));
                    }
                }
                if let Some(s) = skin {
                    if let Some(p) = mi
                        .prims
                        .iter()
                        .position(|p| !p.has("JOINTS_0") || !p.has("WEIGHTS_0"))
                    {
                        return Err(bad(format!(
                            "{what}: has skin {s}, but primitive {p} of mesh {m} has no JOINTS_0/WEIGHTS_0"
                        )));
                    }
                } else if mi.prims.iter().any(|p| p.has("JOINTS_0")) {
                    self.warnings
                        .push(format!("{what}: has a skinned mesh ({m}) but no skin"));
                }
            }
            let rest = node_transform(o)?;
            self.nodes.push(NodeInfo {
                name,
                children,
                rest,
                mesh,
                skin,
                extras: o.get("extras"),
            });
        }
        Ok(())
    }

    pub(super) fn build_hierarchy(&mut self) -> R<()> {
        let n = self.nodes.len();
        let mut parent: Vec<Option<usize>> = vec![None; n];
        for i in 0..n {
            for &c in &self.nodes[i].children {
                if let Some(p) = parent[c] {
                    return Err(bad(format!(
                        "{} is a child of both node {p} and node {i}",
                        self.node_label(c)
                    )));
                }
                parent[c] = Some(i);
            }
        }
        // Cycles: with at most one parent each, walk up from every node (marking as we go).
        let mut state = vec![0u8; n]; // 0 = new, 1 = on the current walk, 2 = done
        let mut root_of = vec![usize::MAX; n];
        let mut path = Vec::new();
        for start in 0..n {
            let mut i = start;
            path.clear();
            while state[i] == 0 {
                state[i] = 1;
                path.push(i);
                match parent[i] {
                    Some(p) => i = p,
                    None => break,
                }
            }
            if state[i] == 1 && parent[i].is_some() {
                return Err(bad(format!(
                    "{} is part of a cycle in the node hierarchy",
                    self.node_label(i)
                )));
            }
            let r = if state[i] == 2 { root_of[i] } else { i };
            for &k in &path {
                state[k] = 2;
                root_of[k] = r;
            }
        }
        // Pre/post numbering over the forest, iteratively.
        let mut tin = vec![0; n];
        let mut tout = vec![0; n];
        let mut clock = 0;
        let mut stack: Vec<(usize, usize)> = Vec::new();
        for r in (0..n).filter(|&i| parent[i].is_none()) {
            stack.push((r, 0));
            tin[r] = clock;
            clock += 1;
            while let Some(top) = stack.last_mut() {
                let (node, k) = *top;
                if let Some(&c) = self.nodes[node].children.get(k) {
                    top.1 += 1;
                    tin[c] = clock;
                    clock += 1;
                    stack.push((c, 0));
                } else {
                    tout[node] = clock;
                    clock += 1;
                    stack.pop();
                }
            }
        }
        self.parent = parent;
        self.root_of = root_of;
        self.tin = tin;
        self.tout = tout;
        Ok(())
    }

    pub(super) fn parse_scenes(&mut self, objs: &[Obj<'_>], root: &Obj<'_>) -> R<()> {
        let n = self.nodes.len();
        for s in objs {
            check_name(s)?;
            let nodes = s.index_list("nodes", n, "node")?.unwrap_or_default();
            for &k in &nodes {
                if let Some(p) = self.parent[k] {
                    return Err(bad(format!(
                        "{}: lists {}, which is a child of node {p} (scene nodes must be roots)",
                        s.what,
                        self.node_label(k)
                    )));
                }
            }
            self.scenes.push(nodes);
        }
        self.scene = root.index("scene", objs.len(), "scene")?;
        if self.scene.is_none() && !self.scenes.is_empty() {
            self.scene = Some(0);
        }
        Ok(())
    }

    /// Roots of the loaded scene (all root nodes when the file has no scenes).
    pub(super) fn scene_roots(&self) -> Vec<usize> {
        match self.scene {
            Some(s) => self.scenes[s].clone(),
            None => (0..self.nodes.len())
                .filter(|&i| self.parent[i].is_none())
                .collect(),
        }
    }
}
fn node_transform(o: &Obj<'_>) -> R<Trs> {
    let what = &o.what;
    let matrix = o.numbers::<16>("matrix")?;
    let t = o.numbers::<3>("translation")?;
    let r = o.numbers::<4>("rotation")?;
    let s = o.numbers::<3>("scale")?;
    if let Some(m) = matrix {
        if t.is_some() || r.is_some() || s.is_some() {
            return Err(bad(format!(
                "{what}: has both a matrix and translation/rotation/scale"
            )));
        }
        return decompose_matrix(&m).map_err(|e| bad(format!("{what}: matrix {e}")));
    }
    let rotation = match r {
        None => DQuat::IDENTITY,
        Some(q) => {
            let q = DQuat::from_xyzw(q[0], q[1], q[2], q[3]);
            let len = q.length();
            if (len - 1.0).abs() > UNIT_TOLERANCE {
                return Err(bad(format!(
                    "{what}: rotation is not a unit quaternion (length {})",
                    short(len)
                )));
            }
            q / len
        }
    };
    Ok(Trs {
        translation: t.map_or(DVec3::ZERO, DVec3::from_array),
        rotation,
        scale: s.map_or(DVec3::ONE, DVec3::from_array),
    })
}

/// Splits a column-major affine matrix into translation, rotation and (possibly negative)
/// scale; fails for projective matrices, zero axes and shear.
fn decompose_matrix(m: &[f64; 16]) -> Result<Trs, String> {
    if m[3].abs() > 1e-6 || m[7].abs() > 1e-6 || m[11].abs() > 1e-6 || (m[15] - 1.0).abs() > 1e-6 {
        return Err(format!(
            "is not affine (last row [{}])",
            short_all(&[m[3], m[7], m[11], m[15]], ", ")
        ));
    }
    let c = [
        DVec3::new(m[0], m[1], m[2]),
        DVec3::new(m[4], m[5], m[6]),
        DVec3::new(m[8], m[9], m[10]),
    ];
    let s = [c[0].length(), c[1].length(), c[2].length()];
    let smax = s[0].max(s[1]).max(s[2]);
    if s.iter()
        .any(|&x| x.is_nan() || x <= 1e-12 * smax.max(1e-300))
    {
        return Err("has a zero axis (zero scale) and cannot be decomposed into TRS".into());
    }
    let u = [c[0] / s[0], c[1] / s[1], c[2] / s[2]];
    let shear = u[0]
        .dot(u[1])
        .abs()
        .max(u[0].dot(u[2]).abs())
        .max(u[1].dot(u[2]).abs());
    if shear > 1e-4 {
        return Err(format!(
            "is not a TRS matrix: its axes are not orthogonal (largest cosine {shear:.2e})"
        ));
    }
    let mut rot = DMat3::from_cols(u[0], u[1], u[2]);
    let mut scale = DVec3::new(s[0], s[1], s[2]);
    if rot.determinant() < 0.0 {
        scale.x = -scale.x;
        rot = DMat3::from_cols(-u[0], u[1], u[2]);
    }
    Ok(Trs {
        translation: DVec3::new(m[12], m[13], m[14]),
        rotation: DQuat::from_mat3(&rot).normalize(),
        scale,
    })
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{err, load};
    use super::*;
    use crate::kinematics::forward_kinematics;

    #[test]
    fn matrix_nodes_are_decomposed() {
        let q = DQuat::from_rotation_z(0.7) * DQuat::from_rotation_x(-0.3);
        let m = glam::DMat4::from_scale_rotation_translation(
            DVec3::new(2.0, 0.5, 3.0),
            q,
            DVec3::new(1.0, -2.0, 0.25),
        );
        let trs = decompose_matrix(&m.to_cols_array()).expect("decomposes");
        assert!((trs.scale - DVec3::new(2.0, 0.5, 3.0)).abs().max_element() < 1e-12);
        assert!(trs.rotation.dot(q).abs() > 1.0 - 1e-12);
        assert!(
            (trs.translation - DVec3::new(1.0, -2.0, 0.25))
                .abs()
                .max_element()
                < 1e-12
        );
        // Mirrored: the product must still match.
        let mm = m * glam::DMat4::from_scale(DVec3::new(1.0, -1.0, 1.0));
        let t = decompose_matrix(&mm.to_cols_array()).expect("mirrored decomposes");
        let back = glam::DMat4::from_scale_rotation_translation(t.scale, t.rotation, t.translation);
        assert!(back.abs_diff_eq(mm, 1e-12));
        // Shear, projective and degenerate matrices are refused.
        let mut shear = glam::DMat4::IDENTITY.to_cols_array();
        shear[4] = 0.5;
        assert!(decompose_matrix(&shear)
            .unwrap_err()
            .contains("not orthogonal"));
        let mut proj = glam::DMat4::IDENTITY.to_cols_array();
        proj[3] = 0.5;
        assert!(decompose_matrix(&proj).unwrap_err().contains("not affine"));
        let mut zero = glam::DMat4::IDENTITY.to_cols_array();
        zero[5] = 0.0;
        assert!(decompose_matrix(&zero).unwrap_err().contains("zero axis"));

        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"nodes":[{{"name":"m","matrix":{:?}}}]}}"#,
            m.to_cols_array()
        );
        let rf = load(&json).expect("loads");
        let mut world = Vec::new();
        forward_kinematics(&rf.rig, &rf.rig.rest_pose(), &mut world);
        assert!(glam::DMat4::from(world[0]).abs_diff_eq(m, 1e-12));

        let e = err(
            r#"{"asset":{"version":"2.0"},"nodes":[{"name":"sheared","matrix":[1,0,0,0, 0.5,1,0,0, 0,0,1,0, 0,0,0,1]}]}"#,
        );
        assert!(
            e.contains("node 0 ('sheared'): matrix is not a TRS matrix"),
            "{e}"
        );
        let e = err(
            r#"{"asset":{"version":"2.0"},"nodes":[{"name":"both","translation":[1,0,0],"matrix":[1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]}]}"#,
        );
        assert!(e.contains("node 0 ('both'): has both a matrix"), "{e}");
    }

    #[test]
    fn deep_hierarchy_does_not_recurse() {
        let n = 20_000;
        let mut nodes = Vec::with_capacity(n);
        for i in 0..n {
            if i + 1 < n {
                nodes.push(format!(
                    r#"{{"children":[{}],"translation":[0,0.001,0]}}"#,
                    i + 1
                ));
            } else {
                nodes.push("{}".to_string());
            }
        }
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"nodes":[{}]}}"#,
            nodes.join(",")
        );
        let rf = load(&json).expect("loads");
        assert_eq!(rf.rig.len(), n);
    }
}
