//! The checks on meshes and skins a rig depends on: primitives' joint and weight attributes,
//! skins' joints, skeletons and inverse bind matrices, and every skinned vertex's joint indices.

use std::collections::HashSet;

use super::accessors::read_comp;
use super::error::{bad, R};
use super::json::{check_name, Obj};
use super::parsed::Parsed;

/// A mesh primitive's attributes: name and accessor.
pub(super) struct PrimInfo {
    pub(super) attributes: Vec<(String, usize)>,
}

impl PrimInfo {
    pub(super) fn has(&self, name: &str) -> bool {
        self.attributes.iter().any(|(n, _)| n == name)
    }
}

/// A mesh: its primitives and its number of morph targets.
pub(super) struct MeshInfo {
    pub(super) prims: Vec<PrimInfo>,
    pub(super) targets: usize,
}

/// A skin: its joints' nodes, its inverse bind matrices' accessor and its skeleton node.
pub(super) struct SkinInfo {
    pub(super) name: Option<String>,
    pub(super) joints: Vec<usize>,
    pub(super) ibm: Option<usize>,
    pub(super) skeleton: Option<usize>,
}

impl Parsed<'_> {
    pub(super) fn parse_meshes(&mut self, objs: &[Obj<'_>]) -> R<()> {
        let n_acc = self.accessors.len();
        for m in objs {
            check_name(m)?;
            let prims = m
                .array("primitives")?
                .ok_or_else(|| bad(format!("{}: primitives is missing", m.what)))?;
            let mut infos = Vec::with_capacity(prims.len());
            let mut targets: Option<usize> = None;
            for (p, pv) in prims.iter().enumerate() {
                let pmap = pv
                    .as_object()
                    .ok_or_else(|| bad(format!("{}: primitive {p} must be an object", m.what)))?;
                let po = Obj {
                    map: pmap,
                    what: format!("{}, primitive {p}", m.what),
                };
                let attrs = po
                    .object("attributes")?
                    .ok_or_else(|| bad(format!("{}: attributes is missing", po.what)))?;
                let mut attributes = Vec::with_capacity(attrs.map.len());
                for key in attrs.map.keys() {
                    let i = attrs.req_index(key, n_acc, "accessor")?;
                    attributes.push((key.clone(), i));
                }
                po.index("indices", n_acc, "accessor")?;
                let t = match po.array("targets")? {
                    None => 0,
                    Some(ts) => {
                        for (k, tv) in ts.iter().enumerate() {
                            let tm = tv.as_object().ok_or_else(|| {
                                bad(format!("{}: target {k} must be an object", po.what))
                            })?;
                            let to = Obj {
                                map: tm,
                                what: format!("{}, target {k}", po.what),
                            };
                            for key in tm.keys() {
                                to.req_index(key, n_acc, "accessor")?;
                            }
                        }
                        ts.len()
                    }
                };
                match targets {
                    None => targets = Some(t),
                    Some(t0) if t0 != t => {
                        return Err(bad(format!(
                            "{}: primitives have different numbers of morph targets ({t0} and {t})",
                            m.what
                        )))
                    }
                    _ => {}
                }
                let info = PrimInfo { attributes };
                self.check_skin_attributes(&po.what, &info)?;
                infos.push(info);
            }
            let targets = targets.unwrap_or(0);
            if let Some(w) = m.array("weights")? {
                if w.len() != targets {
                    return Err(bad(format!(
                        "{}: has {} weights for {targets} morph targets",
                        m.what,
                        w.len()
                    )));
                }
            }
            self.meshes.push(MeshInfo {
                prims: infos,
                targets,
            });
        }
        Ok(())
    }

    pub(super) fn check_skin_attributes(&self, what: &str, p: &PrimInfo) -> R<()> {
        for (name, acc) in &p.attributes {
            let (partner, is_joints) = if let Some(set) = name.strip_prefix("JOINTS_") {
                (format!("WEIGHTS_{set}"), true)
            } else if let Some(set) = name.strip_prefix("WEIGHTS_") {
                (format!("JOINTS_{set}"), false)
            } else {
                continue;
            };
            if !p.has(&partner) {
                return Err(bad(format!("{what}: has {name} but no {partner}")));
            }
            let a = &self.accessors[*acc];
            let ok = match a.layout {
                Some(l) if l.rows == 4 && l.cols == 1 => {
                    if is_joints {
                        matches!(l.comp_type, 5121 | 5123) && !a.normalized
                    } else {
                        l.comp_type == 5126 || (matches!(l.comp_type, 5121 | 5123) && a.normalized)
                    }
                }
                _ => false,
            };
            if !ok {
                let want = if is_joints {
                    "VEC4 of unsigned byte or short"
                } else {
                    "VEC4 of float or normalized unsigned byte or short"
                };
                return Err(bad(format!(
                    "{what}: {name} accessor {acc} is {}, must be {want}",
                    a.type_desc
                )));
            }
        }
        Ok(())
    }

    pub(super) fn parse_skins(&mut self, objs: &[Obj<'_>]) -> R<()> {
        let n = self.nodes.len();
        for s in objs {
            let name = s.string("name")?.map(str::to_string);
            let what = &s.what;
            let joints = s
                .index_list("joints", n, "node")?
                .ok_or_else(|| bad(format!("{what}: joints is missing")))?;
            let skeleton = s.index("skeleton", n, "node")?;
            let ibm = s.index("inverseBindMatrices", self.accessors.len(), "accessor")?;
            let r0 = self.root_of[joints[0]];
            if let Some(&j) = joints.iter().find(|&&j| self.root_of[j] != r0) {
                return Err(bad(format!(
                    "{what}: joints have no common root ({} is under root node {r0}, {} under root node {})",
                    self.node_label(joints[0]),
                    self.node_label(j),
                    self.root_of[j]
                )));
            }
            if let Some(sk) = skeleton {
                if let Some(&j) = joints.iter().find(|&&j| !self.is_ancestor_or_self(sk, j)) {
                    return Err(bad(format!(
                        "{what}: skeleton {} is not an ancestor of joint {}",
                        self.node_label(sk),
                        self.node_label(j)
                    )));
                }
            }
            if let Some(a) = ibm {
                let acc = &self.accessors[a];
                let ok = matches!(acc.layout, Some(l) if l.rows == 4 && l.cols == 4 && l.comp_type == 5126)
                    && !acc.normalized;
                if !ok {
                    return Err(bad(format!(
                        "{what}: inverseBindMatrices accessor {a} is {}, must be MAT4/5126 (float)",
                        acc.type_desc
                    )));
                }
                if acc.count < joints.len() as u64 {
                    return Err(bad(format!(
                        "{what}: inverseBindMatrices accessor {a} has {} elements for {} joints",
                        acc.count,
                        joints.len()
                    )));
                }
                if acc.count > joints.len() as u64 {
                    self.warnings.push(format!(
                        "{what}: inverseBindMatrices accessor {a} has {} elements for {} joints; the extra ones are ignored",
                        acc.count,
                        joints.len()
                    ));
                }
                if let Some(v) = acc.view {
                    if self.views[v].stride.is_some() {
                        return Err(bad(format!(
                            "{what}: inverseBindMatrices accessor {a} uses bufferView {v}, which has a byteStride"
                        )));
                    }
                }
            }
            self.skins.push(SkinInfo {
                name,
                joints,
                ibm,
                skeleton,
            });
        }
        Ok(())
    }

    /// A skinned node in a scene needs the skin's joints in that scene too.
    pub(super) fn check_skin_scenes(&self) -> R<()> {
        let scene_sets: Vec<HashSet<usize>> = self
            .scenes
            .iter()
            .map(|s| s.iter().copied().collect())
            .collect();
        for (i, node) in self.nodes.iter().enumerate() {
            let Some(k) = node.skin else { continue };
            let jr = self.root_of[self.skins[k].joints[0]];
            for (s, set) in scene_sets.iter().enumerate() {
                if set.contains(&self.root_of[i]) && !set.contains(&jr) {
                    return Err(bad(format!(
                        "{} in scene {s} uses {}, whose joints are not in that scene",
                        self.node_label(i),
                        self.skin_label(k)
                    )));
                }
            }
        }
        Ok(())
    }

    /// Joint indices of every mesh instanced with a skin must lie inside that skin.
    pub(super) fn check_vertex_joints(&mut self) -> R<()> {
        let warnings = self.vertex_joint_problems()?;
        self.warnings.extend(warnings);
        Ok(())
    }

    pub(super) fn vertex_joint_problems(&self) -> R<Vec<String>> {
        let mut warnings = Vec::new();
        let mut done = HashSet::new();
        for i in 0..self.nodes.len() {
            let (Some(m), Some(k)) = (self.nodes[i].mesh, self.nodes[i].skin) else {
                continue;
            };
            if !done.insert((m, k)) {
                continue;
            }
            let joint_count = self.skins[k].joints.len() as f64;
            for (p, prim) in self.meshes[m].prims.iter().enumerate() {
                for (name, a) in &prim.attributes {
                    if !name.starts_with("JOINTS_") {
                        continue;
                    }
                    let ctx = format!(
                        "{} with {}: mesh {m} primitive {p} {name} (accessor {a})",
                        self.node_label(i),
                        self.skin_label(k)
                    );
                    let acc = &self.accessors[*a];
                    let avail = acc.view.is_none_or(|v| self.view_available(v))
                        && acc.sparse.as_ref().is_none_or(|s| {
                            self.view_available(s.idx_view) && self.view_available(s.val_view)
                        });
                    if !avail {
                        warnings.push(format!(
                            "{ctx}: data not available; joint indices not checked"
                        ));
                        continue;
                    }
                    let sparse = self.read_sparse(*a, &ctx)?;
                    for (idx, vals) in &sparse {
                        if let Some(v) = vals.iter().find(|&&v| v >= joint_count) {
                            return Err(bad(format!(
                                "{ctx}: vertex {idx} uses joint {v}, but the skin has {joint_count} joints"
                            )));
                        }
                    }
                    let Some(v) = acc.view else { continue };
                    let l = acc
                        .layout
                        .ok_or_else(|| bad(format!("{ctx}: unknown type")))?;
                    let (data, vbase) = self.buffer_data(v, &ctx)?;
                    let stride = self.views[v].stride.unwrap_or(l.elem_size());
                    let mut next_sparse = sparse.iter().map(|(i, _)| *i).peekable();
                    for e in 0..acc.count {
                        if next_sparse.peek() == Some(&e) {
                            next_sparse.next();
                            continue;
                        }
                        let ebase = vbase + acc.offset + e * stride;
                        for r in 0..l.rows {
                            let val = read_comp(data, ebase + r * l.comp_size, l.comp_type)
                                .ok_or_else(|| {
                                    bad(format!("{ctx}: vertex {e} lies outside its buffer"))
                                })?;
                            if val >= joint_count {
                                return Err(bad(format!(
                                    "{ctx}: vertex {e} uses joint {val}, but the skin has {joint_count} joints"
                                )));
                            }
                        }
                    }
                }
            }
        }
        Ok(warnings)
    }
}
#[cfg(test)]
mod tests {
    use super::super::test_util::{err, skin_json};

    #[test]
    fn skin_errors() {
        let e = err(&skin_json(1));
        assert!(
            e.contains(
                "skin 0 ('legs'): inverseBindMatrices accessor 0 has 1 elements for 2 joints"
            ),
            "{e}"
        );
        let j = skin_json(2).replace(r#""skeleton":1"#, r#""skeleton":2"#);
        let e = err(&j);
        assert!(
            e.contains("skeleton node 2 ('knee') is not an ancestor of joint node 1 ('hip')"),
            "{e}"
        );
        let j = skin_json(2).replace(r#""joints":[2,1]"#, r#""joints":[2,3]"#);
        let e = err(&j);
        assert!(e.contains("joints have no common root"), "{e}");
        let j = skin_json(2).replace(r#""joints":[2,1]"#, r#""joints":[]"#);
        assert!(err(&j).contains("joints is an empty array"));
    }
}
