//! Posing characters through the CLI (issue 15), on characters the code has not seen: small
//! glTF 2.0 characters are built here from parameters — Mixamo names, Blender `.L/.R` names with
//! IK-control bones, limbs whose last bone is childless, a four-legged creature with claws,
//! `_l/_r`, `LeftHand` and `Left wrist` names, a VRM humanoid, `extras.ik.tip` — skinned or not,
//! with or without a skinned mesh, with or without bone rolls and an armature scale. Each goes
//! through `info --json` (a goal per hand, foot and head, on the right joint, at the point it
//! grabs, with its limb's chain root; none crowding another) and `solve --json` (the hand or foot
//! turned 20° about its chain root is reached and only that limb's chain moves). Also the solve
//! flags (`--chain`, `--whole-body`, the restart flags, `--json`), `screenshot` (plain and
//! `--window`), and the shared characters of `../shared/gltf` (skipped when absent).
//!
//! This module builds the characters and holds the checks; the tests are by topic in
//! `posing_families`, `posing_solve`, `posing_shared` and `posing_screenshots`.
//!
//! Every expectation is derived from the geometry built here: where each bone's origin is, the
//! bone's tip continued from its parent, the extent of the mesh, the explicit tip.

use std::path::{Path, PathBuf};
use std::process::Output;

use base64::Engine as _;
use glam::{DAffine3, DMat4, DQuat, DVec3};
use serde_json::{json, Value};

/// The solver's default position tolerance (rig units), which `reached` is judged on.
pub(crate) const TOLERANCE: f64 = 1e-5;

use crate::common::{run, text};

/// stdout as JSON, after checking the command succeeded.
pub(crate) fn json_of(o: &Output, what: &str) -> Value {
    assert!(
        o.status.success(),
        "{what}: exit {:?}, stderr {}",
        o.status.code(),
        text(&o.stderr)
    );
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("{what}: stdout is not JSON ({e}): {}", text(&o.stdout)))
}

pub(crate) fn vec3(v: &Value) -> DVec3 {
    let a = v.as_array().unwrap_or_else(|| panic!("not an array: {v}"));
    assert_eq!(a.len(), 3, "{v}");
    let f = |k: usize| {
        let x = a[k].as_f64().unwrap_or_else(|| panic!("not a number: {v}"));
        assert!(x.is_finite(), "{v}");
        x
    };
    DVec3::new(f(0), f(1), f(2))
}

pub(crate) fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

pub(crate) fn info(path: &Path) -> Value {
    json_of(
        &run(&["info", s(path), "--json"]),
        &format!("info {}", path.display()),
    )
}

// ---------------------------------------------------------------------------------------------
// Characters

/// A bone of a character built here.
#[derive(Clone, Debug)]
pub(crate) struct Bone {
    pub(crate) name: String,
    pub(crate) parent: Option<usize>,
    /// Its origin, in the armature's frame.
    pub(crate) head: DVec3,
    /// Its orientation, in the armature's frame.
    pub(crate) rot: DQuat,
    /// `extras.ik`, when it has one (unskinned characters give every bone a ball).
    pub(crate) ik: Option<Value>,
    /// Whether the mesh has vertices on it (control bones have none).
    pub(crate) deform: bool,
    /// For a childless bone: where the mesh around it ends (armature frame).
    pub(crate) mesh_end: Option<DVec3>,
}

/// How a character is written.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Variant {
    /// A skin (the bones as its joints, with inverse bind matrices); else a node hierarchy
    /// whose bones carry `extras.ik` ball joints.
    pub(crate) skinned: bool,
    /// A mesh skinned to the bones (a box along each bone); needs `skinned`.
    pub(crate) mesh: bool,
    /// Each bone turned to point along itself and rolled about it, as exporters write them.
    pub(crate) roll: bool,
    /// A fixed `Armature` node above the bones with this uniform scale.
    pub(crate) armature: Option<f64>,
}

pub(crate) const PLAIN: Variant = Variant {
    skinned: false,
    mesh: false,
    roll: false,
    armature: None,
};

#[derive(Clone, Debug, Default)]
pub(crate) struct Character {
    pub(crate) bones: Vec<Bone>,
    pub(crate) armature: Option<f64>,
    pub(crate) skinned: bool,
    pub(crate) mesh: bool,
    /// VRM 0.x `humanBones`: (bone, bone name).
    pub(crate) vrm: Vec<(&'static str, String)>,
}

impl Character {
    pub(crate) fn add(&mut self, name: &str, parent: Option<&str>, head: DVec3) {
        assert!(
            self.bones.iter().all(|b| b.name != name),
            "two bones named {name}"
        );
        let parent = parent.map(|p| self.index(p));
        self.bones.push(Bone {
            name: name.to_string(),
            parent,
            head,
            rot: DQuat::IDENTITY,
            ik: None,
            deform: true,
            mesh_end: None,
        });
    }

    /// A control bone: no vertices on it.
    pub(crate) fn add_control(&mut self, name: &str, parent: Option<&str>, head: DVec3) {
        self.add(name, parent, head);
        self.bones.last_mut().expect("added").deform = false;
    }

    pub(crate) fn index(&self, name: &str) -> usize {
        self.bones
            .iter()
            .position(|b| b.name == name)
            .unwrap_or_else(|| panic!("no bone {name}"))
    }

    pub(crate) fn bone_mut(&mut self, name: &str) -> &mut Bone {
        let i = self.index(name);
        &mut self.bones[i]
    }

    pub(crate) fn children(&self, i: usize) -> Vec<usize> {
        (0..self.bones.len())
            .filter(|&k| self.bones[k].parent == Some(i))
            .collect()
    }

    pub(crate) fn scale(&self) -> f64 {
        self.armature.unwrap_or(1.0)
    }

    /// A bone's world transform at rest.
    pub(crate) fn world(&self, i: usize) -> DAffine3 {
        let b = &self.bones[i];
        DAffine3::from_scale(DVec3::splat(self.scale()))
            * DAffine3::from_rotation_translation(b.rot, b.head)
    }

    /// A bone's origin in the world.
    pub(crate) fn origin(&self, name: &str) -> DVec3 {
        self.world(self.index(name)).translation
    }

    /// A point of the armature's frame in the world.
    pub(crate) fn at(&self, p: DVec3) -> DVec3 {
        p * self.scale()
    }

    /// The bone into a childless bone continued by its own length (world).
    pub(crate) fn continued(&self, name: &str) -> DVec3 {
        let i = self.index(name);
        let p = self.bones[i].parent.expect("a bone with a parent");
        let b = &self.bones[i];
        self.at(b.head + (b.head - self.bones[p].head))
    }

    /// Where a goal on a childless bone should grab it (world): its explicit tip, else the end
    /// of its mesh, else its parent bone continued.
    pub(crate) fn tip(&self, name: &str) -> DVec3 {
        let i = self.index(name);
        assert!(self.children(i).is_empty(), "{name} has children");
        let b = &self.bones[i];
        if let Some(t) = b.ik.as_ref().and_then(|ik| ik.get("tip")) {
            return self.world(i).transform_point3(vec3(t));
        }
        match b.mesh_end {
            Some(e) if self.mesh => self.at(e),
            _ => self.continued(name),
        }
    }

    /// The names on the path from `top` down to `name`.
    pub(crate) fn chain(&self, top: &str, name: &str) -> Vec<String> {
        let top = self.index(top);
        let mut at = Some(self.index(name));
        let mut out = Vec::new();
        while let Some(i) = at {
            out.push(self.bones[i].name.clone());
            if i == top {
                return out;
            }
            at = self.bones[i].parent;
        }
        panic!("{} is not above {name}", self.bones[top].name);
    }

    /// The character's size: the largest side of the box of its joints' origins (the
    /// armature's origin included), which the 5 % spacing of goals is measured against.
    pub(crate) fn size(&self) -> f64 {
        let mut pts: Vec<DVec3> = (0..self.bones.len())
            .map(|i| self.world(i).translation)
            .collect();
        if self.armature.is_some() {
            pts.push(DVec3::ZERO);
        }
        box_size(&pts)
    }

    /// Applies a variant (rolls are computed from the finished skeleton).
    pub(crate) fn finish(mut self, v: Variant) -> Self {
        self.skinned = v.skinned;
        self.mesh = v.mesh && v.skinned;
        self.armature = v.armature;
        if v.roll {
            for i in 0..self.bones.len() {
                let b = &self.bones[i];
                let along = match (self.children(i).first(), b.parent) {
                    (Some(&c), _) => self.bones[c].head - b.head,
                    (None, Some(p)) => b.head - self.bones[p].head,
                    (None, None) => DVec3::Y,
                };
                let along = along.try_normalize().unwrap_or(DVec3::Y);
                self.bones[i].rot = DQuat::from_rotation_arc(DVec3::Y, along)
                    * DQuat::from_rotation_y(0.4 + 0.9 * i as f64);
            }
        }
        self
    }

    /// The skinned mesh: a box along each deforming bone (to its first child, or for a
    /// childless bone to its `mesh_end`), its vertices in the world, each moved by its bone.
    pub(crate) fn mesh_vertices(&self) -> Vec<(DVec3, u16)> {
        const TRIS: [[usize; 3]; 12] = [
            [0, 1, 3],
            [0, 3, 2],
            [4, 6, 7],
            [4, 7, 5],
            [0, 4, 5],
            [0, 5, 1],
            [2, 3, 7],
            [2, 7, 6],
            [0, 2, 6],
            [0, 6, 4],
            [1, 5, 7],
            [1, 7, 3],
        ];
        let mut out = Vec::new();
        for (i, b) in self.bones.iter().enumerate() {
            if !b.deform {
                continue;
            }
            let end = match self.children(i).first() {
                Some(&c) => self.bones[c].head,
                None => match b.mesh_end {
                    Some(e) => e,
                    None => continue,
                },
            };
            let d = end - b.head;
            if d.length() < 1e-9 {
                continue;
            }
            let u = d.normalize();
            let v = u.any_orthonormal_vector();
            let w = u.cross(v);
            let r = 0.2 * d.length();
            let corner = |k: usize| {
                let base = if k & 4 == 0 { b.head } else { end };
                let sv = if k & 1 == 0 { -r } else { r };
                let sw = if k & 2 == 0 { -r } else { r };
                self.at(base + v * sv + w * sw)
            };
            for t in TRIS {
                for k in t {
                    out.push((corner(k), u16::try_from(i).expect("few bones")));
                }
            }
        }
        out
    }

    pub(crate) fn gltf(&self) -> String {
        let n = self.bones.len();
        let off = usize::from(self.armature.is_some());
        let kids = |p: Option<usize>| -> Vec<usize> {
            (0..n)
                .filter(|&i| self.bones[i].parent == p)
                .map(|i| i + off)
                .collect()
        };
        let mut nodes = Vec::new();
        if let Some(sc) = self.armature {
            nodes.push(json!({"name": "Armature", "scale": [sc, sc, sc], "children": kids(None)}));
        }
        for (i, b) in self.bones.iter().enumerate() {
            let (pr, ph) = b.parent.map_or((DQuat::IDENTITY, DVec3::ZERO), |p| {
                (self.bones[p].rot, self.bones[p].head)
            });
            let lr = (pr.inverse() * b.rot).normalize();
            let lt = pr.inverse() * (b.head - ph);
            let mut node = json!({"name": b.name, "translation": lt.to_array()});
            if lr.angle_between(DQuat::IDENTITY) > 1e-12 {
                node["rotation"] = json!([lr.x, lr.y, lr.z, lr.w]);
            }
            let ch = kids(Some(i));
            if !ch.is_empty() {
                node["children"] = json!(ch);
            }
            let ik =
                b.ik.clone()
                    .or_else(|| (!self.skinned).then(|| json!({"joint": "ball"})));
            if let Some(ik) = ik {
                node["extras"] = json!({ "ik": ik });
            }
            nodes.push(node);
        }
        let mut scene: Vec<usize> = if self.armature.is_some() {
            vec![0]
        } else {
            kids(None)
        };
        let mut doc = json!({
            "asset": {"version": "2.0", "generator": "ik-playground tests/cli/posing.rs"},
            "scene": 0,
        });
        if self.skinned {
            let mut bin: Vec<u8> = Vec::new();
            for i in 0..n {
                let m = DMat4::from(self.world(i).inverse());
                for x in m.to_cols_array() {
                    bin.extend((x as f32).to_le_bytes());
                }
            }
            let mut views = vec![json!({"buffer": 0, "byteOffset": 0, "byteLength": bin.len()})];
            let mut accessors =
                vec![json!({"bufferView": 0, "componentType": 5126, "count": n, "type": "MAT4"})];
            if self.mesh {
                let verts = self.mesh_vertices();
                assert!(!verts.is_empty());
                let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
                let mut view = |bin: &mut Vec<u8>, bytes: Vec<u8>| {
                    views.push(
                        json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}),
                    );
                    bin.extend(bytes);
                    views.len() - 1
                };
                let mut pos = Vec::new();
                for (p, _) in &verts {
                    for (k, x) in p.to_array().into_iter().enumerate() {
                        let x = x as f32;
                        lo[k] = lo[k].min(x);
                        hi[k] = hi[k].max(x);
                        pos.extend(x.to_le_bytes());
                    }
                }
                let pv = view(&mut bin, pos);
                let jv = view(
                    &mut bin,
                    verts
                        .iter()
                        .flat_map(|&(_, j)| [j, 0, 0, 0])
                        .flat_map(u16::to_le_bytes)
                        .collect(),
                );
                let wv = view(
                    &mut bin,
                    verts
                        .iter()
                        .flat_map(|_| [1.0f32, 0.0, 0.0, 0.0])
                        .flat_map(f32::to_le_bytes)
                        .collect(),
                );
                let count = verts.len();
                accessors.push(json!({"bufferView": pv, "componentType": 5126, "count": count, "type": "VEC3", "min": lo, "max": hi}));
                accessors.push(json!({"bufferView": jv, "componentType": 5123, "count": count, "type": "VEC4"}));
                accessors.push(json!({"bufferView": wv, "componentType": 5126, "count": count, "type": "VEC4"}));
                doc["meshes"] = json!([{"name": "body", "primitives": [{"attributes": {"POSITION": 1, "JOINTS_0": 2, "WEIGHTS_0": 3}}]}]);
                nodes.push(json!({"name": "body", "mesh": 0, "skin": 0}));
                scene.push(nodes.len() - 1);
            }
            doc["skins"] = json!([{
                "name": "skin",
                "joints": (off..off + n).collect::<Vec<_>>(),
                "inverseBindMatrices": 0,
            }]);
            doc["accessors"] = json!(accessors);
            doc["bufferViews"] = json!(views);
            doc["buffers"] = json!([{
                "byteLength": bin.len(),
                "uri": format!(
                    "data:application/octet-stream;base64,{}",
                    base64::engine::general_purpose::STANDARD.encode(&bin)
                ),
            }]);
        }
        if !self.vrm.is_empty() {
            let bones: Vec<Value> = self
                .vrm
                .iter()
                .map(|(bone, name)| json!({"bone": bone, "node": self.index(name) + off}))
                .collect();
            doc["extensionsUsed"] = json!(["VRM"]);
            doc["extensions"] = json!({"VRM": {"humanoid": {"humanBones": bones}}});
        }
        doc["nodes"] = json!(nodes);
        doc["scenes"] = json!([{ "nodes": scene }]);
        serde_json::to_string_pretty(&doc).expect("JSON")
    }

    pub(crate) fn write(&self, dir: &Path, file: &str) -> PathBuf {
        let p = dir.join(file);
        std::fs::write(&p, self.gltf()).expect("character written");
        p
    }
}

pub(crate) fn box_size(pts: &[DVec3]) -> f64 {
    let lo = pts
        .iter()
        .fold(DVec3::splat(f64::INFINITY), |a, &b| a.min(b));
    let hi = pts
        .iter()
        .fold(DVec3::splat(f64::NEG_INFINITY), |a, &b| a.max(b));
    (hi - lo).max_element()
}

/// A name that says nothing (no side, no part): a hash of `s`.
pub(crate) fn opaque(s: &str) -> String {
    let mut h: u32 = 0x811c_9dc5;
    for b in s.bytes() {
        h ^= u32::from(b);
        h = h.wrapping_mul(0x0100_0193);
    }
    format!("J_{h:08x}")
}

// ---------------------------------------------------------------------------------------------
// A humanoid, named by a family's scheme

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Slot {
    Root,
    Hips,
    Spine(u8),
    Neck,
    Head,
    HeadEnd,
    Clavicle,
    UpperArm,
    Forearm,
    Hand,
    Finger(u8, u8),
    Thigh,
    Shin,
    Foot,
    Toe,
    ToeEnd,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Side {
    Mid,
    L,
    R,
}

/// The humanoid's proportions and pose.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Build {
    /// Its height (file units).
    pub(crate) height: f64,
    /// How far the arms hang below the horizontal (degrees; 0 is a T-pose).
    pub(crate) arm_down: f64,
    pub(crate) fingers: u8,
    pub(crate) finger_bones: u8,
    /// Facing −Z, its left at −X (VRM 0.x); else facing +Z, its left at +X.
    pub(crate) facing_back: bool,
}

pub(crate) const T_POSE: Build = Build {
    height: 1.8,
    arm_down: 0.0,
    fingers: 5,
    finger_bones: 3,
    facing_back: false,
};

pub(crate) type Names<'a> = &'a dyn Fn(Slot, Side) -> Option<String>;

/// A humanoid whose bones are named by `name` (a slot it does not name is left out, and its
/// children hang from the nearest bone above it).
pub(crate) fn humanoid(b: &Build, name: Names) -> Character {
    let h = b.height;
    let at = |v: DVec3| {
        let v = v * h;
        if b.facing_back {
            DVec3::new(-v.x, v.y, -v.z)
        } else {
            v
        }
    };
    let p = |x: f64, y: f64, z: f64| at(DVec3::new(x, y, z));
    let place =
        |c: &mut Character, slot: Slot, side: Side, parent: Option<String>, pos: DVec3| match name(
            slot, side,
        ) {
            Some(n) => {
                c.add(&n, parent.as_deref(), pos);
                Some(n)
            }
            None => parent,
        };
    let mut c = Character::default();
    let m = Side::Mid;
    let root = place(&mut c, Slot::Root, m, None, p(0.0, 0.0, 0.0));
    let hips = place(&mut c, Slot::Hips, m, root, p(0.0, 0.53, 0.0));
    let spine0 = place(&mut c, Slot::Spine(0), m, hips.clone(), p(0.0, 0.60, 0.0));
    let spine1 = place(&mut c, Slot::Spine(1), m, spine0, p(0.0, 0.67, 0.0));
    let chest = place(&mut c, Slot::Spine(2), m, spine1, p(0.0, 0.74, 0.0));
    let neck = place(&mut c, Slot::Neck, m, chest.clone(), p(0.0, 0.84, 0.0));
    let head = place(&mut c, Slot::Head, m, neck, p(0.0, 0.88, 0.01));
    place(&mut c, Slot::HeadEnd, m, head, p(0.0, 1.0, 0.01));
    for (side, sx) in [(Side::L, 1.0), (Side::R, -1.0)] {
        let a = b.arm_down.to_radians();
        let d = DVec3::new(sx * a.cos(), -a.sin(), 0.0);
        let shoulder = DVec3::new(0.10 * sx, 0.81, 0.0);
        let clav = place(
            &mut c,
            Slot::Clavicle,
            side,
            chest.clone(),
            p(0.02 * sx, 0.80, 0.0),
        );
        let upper = place(&mut c, Slot::UpperArm, side, clav, at(shoulder));
        let fore = place(&mut c, Slot::Forearm, side, upper, at(shoulder + d * 0.16));
        let wrist = shoulder + d * 0.30;
        let hand = place(&mut c, Slot::Hand, side, fore, at(wrist));
        for f in 0..b.fingers {
            let spread = f64::from(f) - f64::from(b.fingers - 1) / 2.0;
            let mut q = wrist + d * 0.035 + DVec3::Z * spread * 0.012;
            let mut up = hand.clone();
            for k in 0..b.finger_bones {
                up = place(&mut c, Slot::Finger(f, k), side, up, at(q));
                q += d * 0.015;
            }
        }
        let thigh = place(
            &mut c,
            Slot::Thigh,
            side,
            hips.clone(),
            p(0.06 * sx, 0.50, 0.0),
        );
        let shin = place(&mut c, Slot::Shin, side, thigh, p(0.06 * sx, 0.27, 0.005));
        let foot = place(&mut c, Slot::Foot, side, shin, p(0.06 * sx, 0.045, -0.01));
        let toe = place(&mut c, Slot::Toe, side, foot, p(0.06 * sx, 0.012, 0.06));
        place(&mut c, Slot::ToeEnd, side, toe, p(0.06 * sx, 0.012, 0.11));
    }
    c
}

pub(crate) const FINGERS: [&str; 5] = ["Thumb", "Index", "Middle", "Ring", "Pinky"];

pub(crate) fn mixamo(slot: Slot, side: Side) -> Option<String> {
    let sd = match side {
        Side::L => "Left",
        Side::R => "Right",
        Side::Mid => "",
    };
    let n = match slot {
        Slot::Root => return None,
        Slot::Hips => "Hips".into(),
        Slot::Spine(0) => "Spine".into(),
        Slot::Spine(k) => format!("Spine{k}"),
        Slot::Neck => "Neck".into(),
        Slot::Head => "Head".into(),
        Slot::HeadEnd => "HeadTop_End".into(),
        Slot::Clavicle => format!("{sd}Shoulder"),
        Slot::UpperArm => format!("{sd}Arm"),
        Slot::Forearm => format!("{sd}ForeArm"),
        Slot::Hand => format!("{sd}Hand"),
        Slot::Finger(f, k) => format!("{sd}Hand{}{}", FINGERS[usize::from(f)], k + 1),
        Slot::Thigh => format!("{sd}UpLeg"),
        Slot::Shin => format!("{sd}Leg"),
        Slot::Foot => format!("{sd}Foot"),
        Slot::Toe => format!("{sd}ToeBase"),
        Slot::ToeEnd => format!("{sd}Toe_End"),
    };
    Some(format!("mixamorig:{n}"))
}

/// Blender's names (a metarig's deform bones): `.L/.R` suffixes, no end bones.
pub(crate) fn blender(slot: Slot, side: Side) -> Option<String> {
    let sd = match side {
        Side::L => ".L",
        Side::R => ".R",
        Side::Mid => "",
    };
    let n = match slot {
        Slot::Root => "root".into(),
        Slot::Hips => "hips".into(),
        Slot::Spine(0) => "spine".into(),
        Slot::Spine(1) => "spine.001".into(),
        Slot::Spine(_) => "chest".into(),
        Slot::Neck => "neck".into(),
        Slot::Head => "head".into(),
        Slot::HeadEnd | Slot::ToeEnd => return None,
        Slot::Clavicle => "shoulder".into(),
        Slot::UpperArm => "upper_arm".into(),
        Slot::Forearm => "forearm".into(),
        Slot::Hand => "hand".into(),
        Slot::Finger(f, k) => {
            let f = ["thumb", "f_index", "f_middle", "f_ring", "f_pinky"][usize::from(f)];
            format!("{f}.0{}", k + 1)
        }
        Slot::Thigh => "thigh".into(),
        Slot::Shin => "shin".into(),
        Slot::Foot => "foot".into(),
        Slot::Toe => "toe".into(),
    };
    Some(format!("{n}{sd}"))
}

/// Unreal's mannequin names: `_l/_r`, a root bone at the floor.
pub(crate) fn unreal(slot: Slot, side: Side) -> Option<String> {
    let sd = match side {
        Side::L => "_l",
        Side::R => "_r",
        Side::Mid => "",
    };
    let n = match slot {
        Slot::Root => "root".into(),
        Slot::Hips => "pelvis".into(),
        Slot::Spine(k) => format!("spine_0{}", k + 1),
        Slot::Neck => "neck_01".into(),
        Slot::Head => "head".into(),
        Slot::HeadEnd | Slot::ToeEnd => return None,
        Slot::Clavicle => "clavicle".into(),
        Slot::UpperArm => "upperarm".into(),
        Slot::Forearm => "lowerarm".into(),
        Slot::Hand => "hand".into(),
        Slot::Finger(f, k) => format!("{}_0{}", FINGERS[usize::from(f)].to_lowercase(), k + 1),
        Slot::Thigh => "thigh".into(),
        Slot::Shin => "calf".into(),
        Slot::Foot => "foot".into(),
        Slot::Toe => "ball".into(),
    };
    Some(format!("{n}{sd}"))
}

/// Unity's humanoid names: `LeftHand`, `LeftUpperLeg`, …
pub(crate) fn unity(slot: Slot, side: Side) -> Option<String> {
    let sd = match side {
        Side::L => "Left",
        Side::R => "Right",
        Side::Mid => "",
    };
    let n = match slot {
        Slot::Root | Slot::HeadEnd | Slot::ToeEnd => return None,
        Slot::Hips => "Hips".into(),
        Slot::Spine(0) => "Spine".into(),
        Slot::Spine(1) => "Chest".into(),
        Slot::Spine(_) => "UpperChest".into(),
        Slot::Neck => "Neck".into(),
        Slot::Head => "Head".into(),
        Slot::Clavicle => format!("{sd}Shoulder"),
        Slot::UpperArm => format!("{sd}UpperArm"),
        Slot::Forearm => format!("{sd}LowerArm"),
        Slot::Hand => format!("{sd}Hand"),
        Slot::Finger(f, k) => {
            let f = ["Thumb", "Index", "Middle", "Ring", "Little"][usize::from(f)];
            let k = ["Proximal", "Intermediate", "Distal"][usize::from(k)];
            format!("{sd}{f}{k}")
        }
        Slot::Thigh => format!("{sd}UpperLeg"),
        Slot::Shin => format!("{sd}LowerLeg"),
        Slot::Foot => format!("{sd}Foot"),
        Slot::Toe => format!("{sd}Toes"),
    };
    Some(n)
}

/// Names in words: `Left wrist`, `Right ankle`, fingers `IndexFinger1_L`.
pub(crate) fn spaced(slot: Slot, side: Side) -> Option<String> {
    let (sd, suffix) = match side {
        Side::L => ("Left ", "_L"),
        Side::R => ("Right ", "_R"),
        Side::Mid => ("", ""),
    };
    let n = match slot {
        Slot::Root | Slot::Spine(1) | Slot::ToeEnd => return None,
        Slot::Hips => "Hips".into(),
        Slot::Spine(0) => "Spine".into(),
        Slot::Spine(_) => "Chest".into(),
        Slot::Neck => "Neck".into(),
        Slot::Head => "Head".into(),
        Slot::HeadEnd => "HeadTop".into(),
        Slot::Clavicle => format!("{sd}shoulder"),
        Slot::UpperArm => format!("{sd}arm"),
        Slot::Forearm => format!("{sd}elbow"),
        Slot::Hand => format!("{sd}wrist"),
        Slot::Finger(f, k) => format!("{}Finger{}{suffix}", FINGERS[usize::from(f)], k + 1),
        Slot::Thigh => format!("{sd}leg"),
        Slot::Shin => format!("{sd}knee"),
        Slot::Foot => format!("{sd}ankle"),
        Slot::Toe => format!("{sd}toe"),
    };
    Some(n)
}

/// Names that say nothing (for a VRM humanoid, whose file says which bone is which).
pub(crate) fn meaningless(slot: Slot, side: Side) -> Option<String> {
    (slot != Slot::Root).then(|| opaque(&format!("{slot:?}{side:?}")))
}

// ---------------------------------------------------------------------------------------------
// Checks

/// A default goal a character should get.
#[derive(Clone, Debug)]
pub(crate) struct Want {
    pub(crate) role: &'static str,
    pub(crate) effector: String,
    /// The grabbed point (world).
    pub(crate) point: DVec3,
    pub(crate) chain_root: String,
}

impl Want {
    /// A goal grabbing the effector's origin (a joint with a child).
    pub(crate) fn origin(
        c: &Character,
        role: &'static str,
        effector: &str,
        chain_root: &str,
    ) -> Self {
        Self {
            role,
            effector: effector.into(),
            point: c.origin(effector),
            chain_root: chain_root.into(),
        }
    }

    /// A goal grabbing a childless bone's tip.
    pub(crate) fn tip(c: &Character, role: &'static str, effector: &str, chain_root: &str) -> Self {
        Self {
            role,
            effector: effector.into(),
            point: c.tip(effector),
            chain_root: chain_root.into(),
        }
    }
}

pub(crate) fn goals_of(info: &Value) -> &Vec<Value> {
    info["goals"].as_array().expect("info --json lists goals")
}

pub(crate) fn names_of(goals: &[Value]) -> Vec<String> {
    goals
        .iter()
        .map(|g| format!("{}={}", g["role"], g["effector"]))
        .collect()
}

/// Every joint has a finite `origin`; every goal has `{effector, point, chain_root, role}`;
/// roles are the and not repeated (but `tip`); the chain root is above its effector and
/// its subtree holds no other goal's effector (an arm's chain stops below the chest); no two
/// goals are within 5 % of `size` of each other. Returns the joints' origins by name.
pub(crate) fn check_goal_shape(
    info: &Value,
    size: f64,
    what: &str,
) -> Vec<(String, DVec3, Option<usize>)> {
    let joints: Vec<(String, DVec3, Option<usize>)> = info["joints"]
        .as_array()
        .expect("joints")
        .iter()
        .map(|j| {
            (
                j["name"].as_str().expect("name").to_string(),
                vec3(&j["origin"]),
                j["parent"].as_u64().map(|p| p as usize),
            )
        })
        .collect();
    let find = |n: &str| {
        joints
            .iter()
            .position(|j| j.0 == n)
            .unwrap_or_else(|| panic!("{what}: no joint {n}"))
    };
    let above = |top: usize, mut j: usize| loop {
        if j == top {
            return true;
        }
        match joints[j].2 {
            Some(p) => j = p,
            None => return false,
        }
    };
    let goals = goals_of(info);
    let list = names_of(goals);
    let mut roles = Vec::new();
    for g in goals {
        let role = g["role"].as_str().expect("role");
        assert!(
            [
                "hand_left",
                "hand_right",
                "foot_left",
                "foot_right",
                "head",
                "tip"
            ]
            .contains(&role),
            "{what}: role {role}"
        );
        assert!(
            role == "tip" || !roles.contains(&role),
            "{what}: two {role} goals: {list:?}"
        );
        roles.push(role);
        let e = find(g["effector"].as_str().expect("effector"));
        let r = find(g["chain_root"].as_str().expect("chain_root"));
        vec3(&g["point"]);
        assert!(
            above(r, e),
            "{what}: chain root not above its effector: {g}"
        );
        for o in goals {
            let oe = find(o["effector"].as_str().expect("effector"));
            assert!(
                oe == e || !above(r, oe),
                "{what}: the chain of {} (from {}) holds another goal's effector {}",
                g["effector"],
                g["chain_root"],
                o["effector"]
            );
        }
    }
    for (i, a) in goals.iter().enumerate() {
        for b in &goals[i + 1..] {
            let d = vec3(&a["point"]).distance(vec3(&b["point"]));
            assert!(
                d > 0.05 * size,
                "{what}: {} and {} are {d} apart, within 5 % of {size}: {list:?}",
                a["effector"],
                b["effector"]
            );
        }
    }
    joints
}

/// `info --json` on a character built here: every bone at its origin; exactly the wanted goals,
/// each on its joint, at its grabbed point, with its chain root; none of `never` a goal.
pub(crate) fn check_goals(c: &Character, info: &Value, want: &[Want], never: &[&str], what: &str) {
    let size = c.size();
    let joints = check_goal_shape(info, size, what);
    for b in &c.bones {
        let j = joints
            .iter()
            .find(|j| j.0 == b.name)
            .unwrap_or_else(|| panic!("{what}: no joint {}", b.name));
        let o = c.origin(&b.name);
        assert!(
            j.1.distance(o) < 1e-7 * size,
            "{what}: {} at {}, built at {o}",
            b.name,
            j.1
        );
    }
    let goals = goals_of(info);
    let list = names_of(goals);
    assert_eq!(goals.len(), want.len(), "{what}: {list:?}");
    // the skinned mesh's figures are f32
    let tol = if c.mesh { 1e-5 } else { 1e-8 } * size;
    for w in want {
        let g = goals
            .iter()
            .find(|g| g["role"] == w.role)
            .unwrap_or_else(|| panic!("{what}: no {} goal: {list:?}", w.role));
        assert_eq!(g["effector"], w.effector.as_str(), "{what}: {}", w.role);
        assert_eq!(g["chain_root"], w.chain_root.as_str(), "{what}: {}", w.role);
        let p = vec3(&g["point"]);
        assert!(
            p.distance(w.point) < tol,
            "{what}: the {} goal grabs {p}, the point built is {}",
            w.role,
            w.point
        );
    }
    for n in never {
        assert!(
            goals.iter().all(|g| g["effector"] != *n),
            "{what}: {n} is a goal: {list:?}"
        );
    }
}

/// `p` turned by `deg` degrees about the line through `pivot` along `axis`.
pub(crate) fn turned(p: DVec3, pivot: DVec3, axis: DVec3, deg: f64) -> DVec3 {
    pivot + DQuat::from_axis_angle(axis.normalize(), deg.to_radians()) * (p - pivot)
}

/// An axis square to `v` (about which turning `v` moves it most).
pub(crate) fn square_to(v: DVec3) -> DVec3 {
    v.cross(DVec3::Z)
        .try_normalize()
        .unwrap_or_else(|| v.cross(DVec3::X).normalize())
}

pub(crate) fn solve_json(file: &Path, out: &Path, extra: &[&str]) -> Value {
    let mut args = vec!["solve", s(file), "--json", "--out", s(out)];
    args.extend_from_slice(extra);
    json_of(&run(&args), &format!("solve {args:?}"))
}

pub(crate) fn moved_of(doc: &Value) -> Vec<String> {
    doc["moved"]
        .as_array()
        .expect("moved")
        .iter()
        .map(|m| m.as_str().expect("a name").to_string())
        .collect()
}

/// `solve --json` towards the wanted goal's point turned 20° about its chain root: reached,
/// its error below the tolerance, only joints of its chain moved; the written file, read back,
/// has the goal's point there.
pub(crate) fn check_reach(c: &Character, file: &Path, dir: &Path, w: &Want) {
    let pivot = c.origin(&w.chain_root);
    let target = turned(w.point, pivot, square_to(w.point - pivot), 20.0);
    assert!(target.distance(w.point) > 0.01 * c.size(), "a real move");
    let out = dir.join(format!("posed-{}.gltf", opaque(&w.effector)));
    let goal = format!("{}={},{},{}", w.effector, target.x, target.y, target.z);
    let doc = solve_json(file, &out, &["--goal", &goal]);
    let what = format!("{} {goal}", file.display());
    assert_eq!(doc["reached"], true, "{what}: {doc}");
    let g = &doc["goals"][0];
    assert_eq!(g["effector"], w.effector.as_str(), "{what}");
    assert_eq!(g["chain_root"], w.chain_root.as_str(), "{what}");
    assert!(vec3(&g["target"]).distance(target) < 1e-12, "{what}: {g}");
    let error = g["error"].as_f64().expect("error");
    assert!(error < TOLERANCE, "{what}: error {error}");
    assert!(
        vec3(&g["point"]).distance(target) < TOLERANCE,
        "{what}: {g}"
    );
    let chain = c.chain(&w.chain_root, &w.effector);
    let moved = moved_of(&doc);
    assert!(!moved.is_empty(), "{what}: nothing moved");
    for m in &moved {
        assert!(
            chain.contains(m),
            "{what}: {m} moved, outside the chain {chain:?} (moved {moved:?})"
        );
    }
    // the posed file: the goal's point is where it was taken
    let back = info(&out);
    let p = goals_of(&back)
        .iter()
        .find(|b| b["effector"] == w.effector.as_str())
        .map(|b| vec3(&b["point"]))
        .unwrap_or_else(|| panic!("{what}: no {} goal in the posed file", w.effector));
    assert!(
        p.distance(target) < 1e-5 * c.size() + TOLERANCE,
        "{what}: the posed file has the point at {p}, not {target}"
    );
}

pub(crate) fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

pub(crate) fn mixamo_t_pose(dir: &Path) -> (Character, PathBuf) {
    let c = humanoid(&T_POSE, &mixamo).finish(Variant {
        skinned: true,
        ..PLAIN
    });
    let path = c.write(dir, "mixamo.gltf");
    (c, path)
}

pub(crate) fn goal_arg(effector: &str, p: DVec3) -> String {
    format!("{effector}={},{},{}", p.x, p.y, p.z)
}
