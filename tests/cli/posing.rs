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
//! Every expectation is derived from the geometry built here: where each bone's origin is, the
//! bone's tip continued from its parent, the extent of the mesh, the explicit tip.

use std::path::{Path, PathBuf};
use std::process::Output;

use base64::Engine as _;
use glam::{DAffine3, DMat4, DQuat, DVec3};
use serde_json::{json, Value};

/// The solver's default position tolerance (rig units), which `reached` is judged on.
const TOLERANCE: f64 = 1e-5;

use crate::common::{run, text};

use crate::common::shared;

/// stdout as JSON, after checking the command succeeded.
fn json_of(o: &Output, what: &str) -> Value {
    assert!(
        o.status.success(),
        "{what}: exit {:?}, stderr {}",
        o.status.code(),
        text(&o.stderr)
    );
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("{what}: stdout is not JSON ({e}): {}", text(&o.stdout)))
}

fn vec3(v: &Value) -> DVec3 {
    let a = v.as_array().unwrap_or_else(|| panic!("not an array: {v}"));
    assert_eq!(a.len(), 3, "{v}");
    let f = |k: usize| {
        let x = a[k].as_f64().unwrap_or_else(|| panic!("not a number: {v}"));
        assert!(x.is_finite(), "{v}");
        x
    };
    DVec3::new(f(0), f(1), f(2))
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn info(path: &Path) -> Value {
    json_of(
        &run(&["info", s(path), "--json"]),
        &format!("info {}", path.display()),
    )
}

// ---------------------------------------------------------------------------------------------
// Characters

/// A bone of a character built here.
#[derive(Clone, Debug)]
struct Bone {
    name: String,
    parent: Option<usize>,
    /// Its origin, in the armature's frame.
    head: DVec3,
    /// Its orientation, in the armature's frame.
    rot: DQuat,
    /// `extras.ik`, when it has one (unskinned characters give every bone a ball).
    ik: Option<Value>,
    /// Whether the mesh has vertices on it (control bones have none).
    deform: bool,
    /// For a childless bone: where the mesh around it ends (armature frame).
    mesh_end: Option<DVec3>,
}

/// How a character is written.
#[derive(Clone, Copy, Debug)]
struct Variant {
    /// A skin (the bones as its joints, with inverse bind matrices); else a node hierarchy
    /// whose bones carry `extras.ik` ball joints.
    skinned: bool,
    /// A mesh skinned to the bones (a box along each bone); needs `skinned`.
    mesh: bool,
    /// Each bone turned to point along itself and rolled about it, as exporters write them.
    roll: bool,
    /// A fixed `Armature` node above the bones with this uniform scale.
    armature: Option<f64>,
}

const PLAIN: Variant = Variant {
    skinned: false,
    mesh: false,
    roll: false,
    armature: None,
};

#[derive(Clone, Debug, Default)]
struct Character {
    bones: Vec<Bone>,
    armature: Option<f64>,
    skinned: bool,
    mesh: bool,
    /// VRM 0.x `humanBones`: (bone, bone name).
    vrm: Vec<(&'static str, String)>,
}

impl Character {
    fn add(&mut self, name: &str, parent: Option<&str>, head: DVec3) {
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
    fn add_control(&mut self, name: &str, parent: Option<&str>, head: DVec3) {
        self.add(name, parent, head);
        self.bones.last_mut().expect("added").deform = false;
    }

    fn index(&self, name: &str) -> usize {
        self.bones
            .iter()
            .position(|b| b.name == name)
            .unwrap_or_else(|| panic!("no bone {name}"))
    }

    fn bone_mut(&mut self, name: &str) -> &mut Bone {
        let i = self.index(name);
        &mut self.bones[i]
    }

    fn children(&self, i: usize) -> Vec<usize> {
        (0..self.bones.len())
            .filter(|&k| self.bones[k].parent == Some(i))
            .collect()
    }

    fn scale(&self) -> f64 {
        self.armature.unwrap_or(1.0)
    }

    /// A bone's world transform at rest.
    fn world(&self, i: usize) -> DAffine3 {
        let b = &self.bones[i];
        DAffine3::from_scale(DVec3::splat(self.scale()))
            * DAffine3::from_rotation_translation(b.rot, b.head)
    }

    /// A bone's origin in the world.
    fn origin(&self, name: &str) -> DVec3 {
        self.world(self.index(name)).translation
    }

    /// A point of the armature's frame in the world.
    fn at(&self, p: DVec3) -> DVec3 {
        p * self.scale()
    }

    /// The bone into a childless bone continued by its own length (world).
    fn continued(&self, name: &str) -> DVec3 {
        let i = self.index(name);
        let p = self.bones[i].parent.expect("a bone with a parent");
        let b = &self.bones[i];
        self.at(b.head + (b.head - self.bones[p].head))
    }

    /// Where a goal on a childless bone should grab it (world): its explicit tip, else the end
    /// of its mesh, else its parent bone continued.
    fn tip(&self, name: &str) -> DVec3 {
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
    fn chain(&self, top: &str, name: &str) -> Vec<String> {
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
    fn size(&self) -> f64 {
        let mut pts: Vec<DVec3> = (0..self.bones.len())
            .map(|i| self.world(i).translation)
            .collect();
        if self.armature.is_some() {
            pts.push(DVec3::ZERO);
        }
        box_size(&pts)
    }

    /// Applies a variant (rolls are computed from the finished skeleton).
    fn finish(mut self, v: Variant) -> Self {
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
    fn mesh_vertices(&self) -> Vec<(DVec3, u16)> {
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

    fn gltf(&self) -> String {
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

    fn write(&self, dir: &Path, file: &str) -> PathBuf {
        let p = dir.join(file);
        std::fs::write(&p, self.gltf()).expect("character written");
        p
    }
}

fn box_size(pts: &[DVec3]) -> f64 {
    let lo = pts
        .iter()
        .fold(DVec3::splat(f64::INFINITY), |a, &b| a.min(b));
    let hi = pts
        .iter()
        .fold(DVec3::splat(f64::NEG_INFINITY), |a, &b| a.max(b));
    (hi - lo).max_element()
}

/// A name that says nothing (no side, no part): a hash of `s`.
fn opaque(s: &str) -> String {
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
enum Slot {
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
enum Side {
    Mid,
    L,
    R,
}

/// The humanoid's proportions and pose.
#[derive(Clone, Copy, Debug)]
struct Build {
    /// Its height (file units).
    height: f64,
    /// How far the arms hang below the horizontal (degrees; 0 is a T-pose).
    arm_down: f64,
    fingers: u8,
    finger_bones: u8,
    /// Facing −Z, its left at −X (VRM 0.x); else facing +Z, its left at +X.
    facing_back: bool,
}

const T_POSE: Build = Build {
    height: 1.8,
    arm_down: 0.0,
    fingers: 5,
    finger_bones: 3,
    facing_back: false,
};

type Names<'a> = &'a dyn Fn(Slot, Side) -> Option<String>;

/// A humanoid whose bones are named by `name` (a slot it does not name is left out, and its
/// children hang from the nearest bone above it).
fn humanoid(b: &Build, name: Names) -> Character {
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

const FINGERS: [&str; 5] = ["Thumb", "Index", "Middle", "Ring", "Pinky"];

fn mixamo(slot: Slot, side: Side) -> Option<String> {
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
fn blender(slot: Slot, side: Side) -> Option<String> {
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
fn unreal(slot: Slot, side: Side) -> Option<String> {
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
fn unity(slot: Slot, side: Side) -> Option<String> {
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
fn spaced(slot: Slot, side: Side) -> Option<String> {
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
fn meaningless(slot: Slot, side: Side) -> Option<String> {
    (slot != Slot::Root).then(|| opaque(&format!("{slot:?}{side:?}")))
}

// ---------------------------------------------------------------------------------------------
// Checks

/// A default goal a character should get.
#[derive(Clone, Debug)]
struct Want {
    role: &'static str,
    effector: String,
    /// The grabbed point (world).
    point: DVec3,
    chain_root: String,
}

impl Want {
    /// A goal grabbing the effector's origin (a joint with a child).
    fn origin(c: &Character, role: &'static str, effector: &str, chain_root: &str) -> Self {
        Self {
            role,
            effector: effector.into(),
            point: c.origin(effector),
            chain_root: chain_root.into(),
        }
    }

    /// A goal grabbing a childless bone's tip.
    fn tip(c: &Character, role: &'static str, effector: &str, chain_root: &str) -> Self {
        Self {
            role,
            effector: effector.into(),
            point: c.tip(effector),
            chain_root: chain_root.into(),
        }
    }
}

fn goals_of(info: &Value) -> &Vec<Value> {
    info["goals"].as_array().expect("info --json lists goals")
}

fn names_of(goals: &[Value]) -> Vec<String> {
    goals
        .iter()
        .map(|g| format!("{}={}", g["role"], g["effector"]))
        .collect()
}

/// Every joint has a finite `origin`; every goal has `{effector, point, chain_root, role}`;
/// roles are the and not repeated (but `tip`); the chain root is above its effector and
/// its subtree holds no other goal's effector (an arm's chain stops below the chest); no two
/// goals are within 5 % of `size` of each other. Returns the joints' origins by name.
fn check_goal_shape(info: &Value, size: f64, what: &str) -> Vec<(String, DVec3, Option<usize>)> {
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
fn check_goals(c: &Character, info: &Value, want: &[Want], never: &[&str], what: &str) {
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
fn turned(p: DVec3, pivot: DVec3, axis: DVec3, deg: f64) -> DVec3 {
    pivot + DQuat::from_axis_angle(axis.normalize(), deg.to_radians()) * (p - pivot)
}

/// An axis square to `v` (about which turning `v` moves it most).
fn square_to(v: DVec3) -> DVec3 {
    v.cross(DVec3::Z)
        .try_normalize()
        .unwrap_or_else(|| v.cross(DVec3::X).normalize())
}

fn solve_json(file: &Path, out: &Path, extra: &[&str]) -> Value {
    let mut args = vec!["solve", s(file), "--json", "--out", s(out)];
    args.extend_from_slice(extra);
    json_of(&run(&args), &format!("solve {args:?}"))
}

fn moved_of(doc: &Value) -> Vec<String> {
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
fn check_reach(c: &Character, file: &Path, dir: &Path, w: &Want) {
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

fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

// ---------------------------------------------------------------------------------------------
// Families

#[test]
fn mixamo_characters_pose_by_hands_feet_and_head() {
    let dir = tempdir();
    let cm = Build {
        height: 172.0,
        arm_down: 40.0,
        fingers: 5,
        finger_bones: 4,
        ..T_POSE
    };
    let small = Build {
        height: 1.2,
        arm_down: 15.0,
        fingers: 3,
        finger_bones: 4,
        ..T_POSE
    };
    let tall = Build {
        finger_bones: 4,
        ..T_POSE
    };
    let cases = [
        (
            tall,
            Variant {
                skinned: true,
                ..PLAIN
            },
        ),
        // Mixamo's own files: centimetres under an Armature scaled by 0.01, with a mesh
        (
            cm,
            Variant {
                skinned: true,
                mesh: true,
                roll: true,
                armature: Some(0.01),
            },
        ),
        (
            small,
            Variant {
                roll: true,
                ..PLAIN
            },
        ),
    ];
    let m = |s: &str| format!("mixamorig:{s}");
    for (k, (b, v)) in cases.iter().enumerate() {
        let c = humanoid(b, &mixamo).finish(*v);
        let path = c.write(dir.path(), &format!("mixamo{k}.gltf"));
        let want = [
            Want::origin(&c, "hand_left", &m("LeftHand"), &m("LeftShoulder")),
            Want::origin(&c, "hand_right", &m("RightHand"), &m("RightShoulder")),
            Want::origin(&c, "foot_left", &m("LeftFoot"), &m("LeftUpLeg")),
            Want::origin(&c, "foot_right", &m("RightFoot"), &m("RightUpLeg")),
            Want::origin(&c, "head", &m("Head"), &m("Neck")),
        ];
        let what = format!("mixamo {k} {b:?} {v:?}");
        check_goals(
            &c,
            &info(&path),
            &want,
            &[
                &m("LeftHandMiddle4"),
                &m("LeftToe_End"),
                &m("LeftToeBase"),
                &m("HeadTop_End"),
            ],
            &what,
        );
        check_reach(&c, &path, dir.path(), &want[0]);
        check_reach(&c, &path, dir.path(), &want[3]);
    }
}

/// Blender's IK controls: `foot_ik.L`, `knee_target.L`, `hand_ik.R`, … hang from the root bone
/// (or the armature) beside the body.
fn add_blender_controls(c: &mut Character, parent: Option<&str>) {
    for (name, near, lift) in [
        ("foot_ik.L", "foot.L", DVec3::ZERO),
        ("foot_ik.R", "foot.R", DVec3::ZERO),
        ("knee_target.L", "shin.L", DVec3::new(0.0, 0.0, 0.5)),
        ("knee_target.R", "shin.R", DVec3::new(0.0, 0.0, 0.5)),
        ("hand_ik.R", "hand.R", DVec3::ZERO),
    ] {
        let at = c.bones[c.index(near)].head + lift;
        c.add_control(name, parent, at);
    }
}

#[test]
fn blender_characters_never_pick_ik_controls() {
    let dir = tempdir();
    let controls = [
        "foot_ik.L",
        "foot_ik.R",
        "knee_target.L",
        "knee_target.R",
        "hand_ik.R",
    ];
    for (k, (b, v, root_bone)) in [
        (
            T_POSE,
            Variant {
                roll: true,
                ..PLAIN
            },
            true,
        ),
        (
            Build {
                height: 2.3,
                arm_down: 30.0,
                ..T_POSE
            },
            Variant {
                skinned: true,
                mesh: true,
                roll: true,
                armature: Some(1.0),
            },
            false,
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let names = |slot: Slot, side: Side| {
            if slot == Slot::Root && !root_bone {
                None
            } else {
                blender(slot, side)
            }
        };
        let mut c = humanoid(&b, &names);
        add_blender_controls(&mut c, root_bone.then_some("root"));
        let c = c.finish(v);
        let path = c.write(dir.path(), &format!("blender{k}.gltf"));
        let want = [
            Want::origin(&c, "hand_left", "hand.L", "shoulder.L"),
            Want::origin(&c, "hand_right", "hand.R", "shoulder.R"),
            Want::origin(&c, "foot_left", "foot.L", "thigh.L"),
            Want::origin(&c, "foot_right", "foot.R", "thigh.R"),
            // the head is a childless bone: its tip
            Want::tip(&c, "head", "head", "neck"),
        ];
        let what = format!("blender {k} {b:?} {v:?}");
        check_goals(&c, &info(&path), &want, &controls, &what);
        check_reach(&c, &path, dir.path(), &want[1]);
        check_reach(&c, &path, dir.path(), &want[2]);
    }
}

#[test]
fn childless_limb_bones_are_grabbed_at_their_tips() {
    let dir = tempdir();
    // Blender's names without hands, fingers, feet and toes: the forearm and the shin are
    // the limbs' last bones; two root-level controls are named plainly like feet
    let names = |slot: Slot, side: Side| match slot {
        Slot::Root | Slot::Hand | Slot::Finger(..) | Slot::Foot | Slot::Toe => None,
        _ => blender(slot, side),
    };
    let ends = ["forearm.L", "forearm.R", "shin.L", "shin.R", "head"];
    for (k, (b, v)) in [
        (T_POSE, PLAIN),
        (
            Build {
                height: 0.9,
                arm_down: 45.0,
                ..T_POSE
            },
            Variant {
                skinned: true,
                mesh: true,
                roll: true,
                armature: Some(1.0),
            },
        ),
        (
            Build {
                height: 3.0,
                arm_down: 10.0,
                ..T_POSE
            },
            Variant {
                skinned: true,
                mesh: false,
                roll: true,
                armature: Some(0.5),
            },
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let mut c = humanoid(&b, &names);
        for (ctrl, near) in [("foot.L", "shin.L"), ("foot.R", "shin.R")] {
            let at = c.bones[c.index(near)].head * DVec3::new(1.0, 0.1, 1.0);
            c.add_control(ctrl, None, at);
        }
        // the mesh around each last bone ends at 0.6 of the bone before it
        for e in ends {
            let i = c.index(e);
            let p = c.bones[i].parent.expect("parent");
            let (head, before) = (c.bones[i].head, c.bones[p].head);
            c.bones[i].mesh_end = Some(head + (head - before) * 0.6);
        }
        let c = c.finish(Variant {
            armature: v.armature.or(Some(1.0)),
            ..v
        });
        let path = c.write(dir.path(), &format!("leaves{k}.gltf"));
        let want = [
            Want::tip(&c, "hand_left", "forearm.L", "shoulder.L"),
            Want::tip(&c, "hand_right", "forearm.R", "shoulder.R"),
            Want::tip(&c, "foot_left", "shin.L", "thigh.L"),
            Want::tip(&c, "foot_right", "shin.R", "thigh.R"),
            Want::tip(&c, "head", "head", "neck"),
        ];
        for w in &want[..4] {
            // not the pivot: the tip of a limb is a good part of a bone's length away
            assert!(w.point.distance(c.origin(&w.effector)) > 0.05 * c.size());
        }
        let what = format!("leaves {k} {b:?} {v:?}");
        check_goals(&c, &info(&path), &want, &["foot.L", "foot.R"], &what);
        check_reach(&c, &path, dir.path(), &want[0]);
        check_reach(&c, &path, dir.path(), &want[3]);
    }
}

/// A four-legged creature (+Z forward) with a head and a claw of three toes on each foot, their
/// tips within 4 cm of each other; `size` scales the body, not the claws.
fn creature(size: f64, named: bool) -> Character {
    let n = |s: &str| if named { s.to_string() } else { opaque(s) };
    let p = |x: f64, y: f64, z: f64| DVec3::new(x, y, z) * size;
    let mut c = Character::default();
    c.add(&n("b_Hip"), None, p(0.0, 0.50, -0.30));
    c.add(&n("b_Spine01"), Some(&n("b_Hip")), p(0.0, 0.52, -0.10));
    c.add(&n("b_Spine02"), Some(&n("b_Spine01")), p(0.0, 0.52, 0.15));
    c.add(&n("b_Neck"), Some(&n("b_Spine02")), p(0.0, 0.58, 0.30));
    c.add(&n("b_Head"), Some(&n("b_Neck")), p(0.0, 0.68, 0.42));
    c.add(&n("b_Jaw"), Some(&n("b_Head")), p(0.0, 0.62, 0.58));
    for (side, sx) in [("Left", 1.0), ("Right", -1.0)] {
        let legs = [
            (
                "b_Spine02",
                [
                    format!("b_{side}UpperArm"),
                    format!("b_{side}ForeArm"),
                    format!("b_{side}Hand"),
                ],
                "Finger",
                [
                    p(0.10 * sx, 0.46, 0.18),
                    p(0.10 * sx, 0.27, 0.20),
                    p(0.10 * sx, 0.07, 0.19),
                ],
            ),
            (
                "b_Hip",
                [
                    format!("b_{side}Leg01"),
                    format!("b_{side}Leg02"),
                    format!("b_{side}Foot"),
                ],
                "Toe",
                [
                    p(0.10 * sx, 0.45, -0.32),
                    p(0.10 * sx, 0.26, -0.36),
                    p(0.10 * sx, 0.07, -0.30),
                ],
            ),
        ];
        for (from, bones, toe, at) in legs {
            let mut up = n(from);
            for (b, a) in bones.iter().zip(at) {
                c.add(&n(b), Some(&up), a);
                up = n(b);
            }
            for k in 0..3 {
                let dx = 0.012 * (f64::from(k) - 1.0);
                let t1 = at[2] + DVec3::new(dx, -0.025, 0.012);
                let t2 = t1 + DVec3::new(0.3 * dx, -0.01, 0.015);
                let a = n(&format!("b_{side}{toe}{k}a"));
                c.add(&a, Some(&up), t1);
                c.add(&n(&format!("b_{side}{toe}{k}b")), Some(&a), t2);
            }
        }
    }
    c
}

#[test]
fn a_creature_keeps_all_four_feet_and_its_head() {
    let dir = tempdir();
    for (k, (size, named, v)) in [
        (
            1.0,
            true,
            Variant {
                skinned: true,
                mesh: true,
                ..PLAIN
            },
        ),
        (
            0.6,
            false,
            Variant {
                skinned: true,
                roll: true,
                ..PLAIN
            },
        ),
        (1.4, false, PLAIN),
    ]
    .into_iter()
    .enumerate()
    {
        let c = creature(size, named).finish(v);
        let n = |s: &str| if named { s.to_string() } else { opaque(s) };
        // the claws really are within 4 cm
        for foot in ["Left", "Right"] {
            for toe in ["Finger", "Toe"] {
                let tips: Vec<DVec3> = (0..3)
                    .map(|t| c.origin(&n(&format!("b_{foot}{toe}{t}b"))))
                    .collect();
                assert!(tips[0].distance(tips[2]) < 0.04, "{tips:?}");
            }
        }
        let path = c.write(dir.path(), &format!("creature{k}.gltf"));
        let what = format!("creature {k} size {size} named {named} {v:?}");
        let doc = info(&path);
        let feet = [
            ("hand_left", "b_LeftHand", "b_LeftUpperArm"),
            ("hand_right", "b_RightHand", "b_RightUpperArm"),
            ("foot_left", "b_LeftFoot", "b_LeftLeg01"),
            ("foot_right", "b_RightFoot", "b_RightLeg01"),
        ];
        if named {
            let mut want: Vec<Want> = feet
                .iter()
                .map(|(r, e, root)| Want::origin(&c, r, e, root))
                .collect();
            want.push(Want::origin(&c, "head", "b_Head", "b_Neck"));
            check_goals(&c, &doc, &want, &[], &what);
            check_reach(&c, &path, dir.path(), &want[0]);
            check_reach(&c, &path, dir.path(), &want[3]);
            continue;
        }
        // without names: a goal on each ankle (above its claw) and one on the head, whatever
        // their roles, a side's role on that side
        check_goal_shape(&doc, c.size(), &what);
        let goals = goals_of(&doc);
        let list = names_of(goals);
        assert_eq!(goals.len(), 5, "{what}: {list:?}");
        for (_, e, root) in feet {
            let g = goals
                .iter()
                .find(|g| g["effector"] == n(e).as_str())
                .unwrap_or_else(|| panic!("{what}: no goal on {e}: {list:?}"));
            assert_eq!(g["chain_root"], n(root).as_str(), "{what}: {e}");
            assert!(vec3(&g["point"]).distance(c.origin(&n(e))) < 1e-5 * c.size());
        }
        let head = [n("b_Head"), n("b_Jaw")];
        assert!(
            goals
                .iter()
                .any(|g| head.iter().any(|h| g["effector"] == h.as_str())),
            "{what}: no goal on the head: {list:?}"
        );
        for g in goals {
            let x = vec3(&g["point"]).x;
            match g["role"].as_str() {
                Some("hand_left" | "foot_left") => assert!(x > 0.0, "{what}: {g}"),
                Some("hand_right" | "foot_right") => assert!(x < 0.0, "{what}: {g}"),
                _ => {}
            }
        }
        let w = Want::origin(&c, "tip", &n("b_RightFoot"), &n("b_RightLeg01"));
        check_reach(&c, &path, dir.path(), &w);
    }
}

#[test]
fn side_suffixes_and_words_name_the_limbs() {
    let dir = tempdir();
    // Unreal's IK bones hang from its root bone
    let mut ue = humanoid(
        &Build {
            arm_down: 45.0,
            ..T_POSE
        },
        &unreal,
    );
    for (name, parent, near) in [
        ("ik_foot_root", "root", None),
        ("ik_foot_l", "ik_foot_root", Some("foot_l")),
        ("ik_foot_r", "ik_foot_root", Some("foot_r")),
        ("ik_hand_root", "root", None),
        ("ik_hand_gun", "ik_hand_root", Some("hand_r")),
        ("ik_hand_r", "ik_hand_gun", Some("hand_r")),
        ("ik_hand_l", "ik_hand_gun", Some("hand_l")),
    ] {
        let at = near.map_or(DVec3::ZERO, |b| ue.bones[ue.index(b)].head);
        ue.add_control(name, Some(parent), at);
    }
    let ue = ue.finish(Variant {
        skinned: true,
        mesh: true,
        ..PLAIN
    });
    let unity_c = humanoid(
        &Build {
            height: 1.6,
            arm_down: 20.0,
            ..T_POSE
        },
        &unity,
    )
    .finish(Variant {
        skinned: true,
        roll: true,
        ..PLAIN
    });
    let spaced_c = humanoid(&T_POSE, &spaced).finish(Variant {
        roll: true,
        armature: Some(2.0),
        ..PLAIN
    });
    let cases: [(&str, &Character, [&str; 10], Vec<&str>); 3] = [
        (
            "unreal",
            &ue,
            [
                "hand_l",
                "clavicle_l",
                "hand_r",
                "clavicle_r",
                "foot_l",
                "thigh_l",
                "foot_r",
                "thigh_r",
                "head",
                "neck_01",
            ],
            vec![
                "ik_foot_l",
                "ik_foot_r",
                "ik_hand_l",
                "ik_hand_r",
                "ik_hand_gun",
                "ball_l",
            ],
        ),
        (
            "unity",
            &unity_c,
            [
                "LeftHand",
                "LeftShoulder",
                "RightHand",
                "RightShoulder",
                "LeftFoot",
                "LeftUpperLeg",
                "RightFoot",
                "RightUpperLeg",
                "Head",
                "Neck",
            ],
            vec!["LeftToes", "LeftMiddleDistal"],
        ),
        (
            "spaced",
            &spaced_c,
            [
                "Left wrist",
                "Left shoulder",
                "Right wrist",
                "Right shoulder",
                "Left ankle",
                "Left leg",
                "Right ankle",
                "Right leg",
                "Head",
                "Neck",
            ],
            vec!["Left toe", "HeadTop", "MiddleFinger3_L"],
        ),
    ];
    for (family, c, n, never) in cases {
        let path = c.write(dir.path(), &format!("{family}.gltf"));
        let grab = |role, e: &str, root: &str| {
            if c.children(c.index(e)).is_empty() {
                Want::tip(c, role, e, root)
            } else {
                Want::origin(c, role, e, root)
            }
        };
        let want = [
            grab("hand_left", n[0], n[1]),
            grab("hand_right", n[2], n[3]),
            grab("foot_left", n[4], n[5]),
            grab("foot_right", n[6], n[7]),
            grab("head", n[8], n[9]),
        ];
        check_goals(c, &info(&path), &want, &never, family);
        check_reach(c, &path, dir.path(), &want[0]);
        check_reach(c, &path, dir.path(), &want[2]);
    }
}

#[test]
fn a_vrm_humanoid_says_which_bone_is_which() {
    let dir = tempdir();
    // meaningless names, facing −Z (VRM 0.x: the left hand at −X), one two-bone finger per hand
    // (so the shape alone would take the fingertip and swap the sides)
    let b = Build {
        fingers: 1,
        finger_bones: 2,
        facing_back: true,
        arm_down: 25.0,
        ..T_POSE
    };
    let mut c = humanoid(&b, &meaningless).finish(Variant {
        skinned: true,
        mesh: true,
        ..PLAIN
    });
    let n = |slot, side| meaningless(slot, side).expect("named");
    for (bone, slot, side) in [
        ("hips", Slot::Hips, Side::Mid),
        ("leftUpperArm", Slot::UpperArm, Side::L),
        ("leftHand", Slot::Hand, Side::L),
        ("rightHand", Slot::Hand, Side::R),
        ("leftFoot", Slot::Foot, Side::L),
        ("rightFoot", Slot::Foot, Side::R),
        ("leftToes", Slot::Toe, Side::L),
        ("head", Slot::Head, Side::Mid),
    ] {
        c.vrm.push((bone, n(slot, side)));
    }
    let path = c.write(dir.path(), "character.vrm.gltf");
    assert!(c.origin(&n(Slot::Hand, Side::L)).x < 0.0);
    let want = [
        Want::origin(
            &c,
            "hand_left",
            &n(Slot::Hand, Side::L),
            &n(Slot::Clavicle, Side::L),
        ),
        Want::origin(
            &c,
            "hand_right",
            &n(Slot::Hand, Side::R),
            &n(Slot::Clavicle, Side::R),
        ),
        Want::origin(
            &c,
            "foot_left",
            &n(Slot::Foot, Side::L),
            &n(Slot::Thigh, Side::L),
        ),
        Want::origin(
            &c,
            "foot_right",
            &n(Slot::Foot, Side::R),
            &n(Slot::Thigh, Side::R),
        ),
        Want::origin(
            &c,
            "head",
            &n(Slot::Head, Side::Mid),
            &n(Slot::Neck, Side::Mid),
        ),
    ];
    check_goals(&c, &info(&path), &want, &[], "vrm");
    check_reach(&c, &path, dir.path(), &want[1]);
}

#[test]
fn an_explicit_ik_tip_is_where_a_childless_bone_is_grabbed() {
    let dir = tempdir();
    // Blender names; hands without fingers (childless), feet with toes
    let b = Build {
        fingers: 0,
        arm_down: 35.0,
        ..T_POSE
    };
    let mut c = humanoid(&b, &blender);
    for e in ["hand.L", "hand.R", "head"] {
        let i = c.index(e);
        let p = c.bones[i].parent.expect("parent");
        let (head, before) = (c.bones[i].head, c.bones[p].head);
        c.bones[i].mesh_end = Some(head + (head - before) * 0.5);
    }
    let mut c = c.finish(Variant {
        skinned: true,
        mesh: true,
        roll: true,
        armature: Some(1.0),
    });
    // the tip in the hand's own frame (rolled, so not the world's axes)
    let tip = DVec3::new(0.01, 0.12, -0.02);
    c.bone_mut("hand.L").ik = Some(json!({"joint": "ball", "tip": tip.to_array()}));
    // a tip on a bone with a child is not where it is grabbed
    c.bone_mut("foot.L").ik = Some(json!({"joint": "ball", "tip": [0.0, 0.3, 0.0]}));
    let path = c.write(dir.path(), "tipped.gltf");
    let explicit = c.world(c.index("hand.L")).transform_point3(tip);
    let want = [
        Want::tip(&c, "hand_left", "hand.L", "shoulder.L"),
        Want::tip(&c, "hand_right", "hand.R", "shoulder.R"),
        Want::origin(&c, "foot_left", "foot.L", "thigh.L"),
        Want::origin(&c, "foot_right", "foot.R", "thigh.R"),
        Want::tip(&c, "head", "head", "neck"),
    ];
    assert!(want[0].point.distance(explicit) < 1e-12);
    // the three sources differ, so the test tells which was taken
    let mesh_end = c.at(c.bones[c.index("hand.L")].mesh_end.expect("mesh end"));
    assert!(explicit.distance(mesh_end) > 0.02 && explicit.distance(c.continued("hand.L")) > 0.02);
    assert!(
        want[1].point.distance(c.continued("hand.R")) > 0.02,
        "the mesh's tip"
    );
    check_goals(&c, &info(&path), &want, &[], "extras.ik.tip");
    check_reach(&c, &path, dir.path(), &want[0]);
    check_reach(&c, &path, dir.path(), &want[1]);
}

// ---------------------------------------------------------------------------------------------
// Solve's flags

fn mixamo_t_pose(dir: &Path) -> (Character, PathBuf) {
    let c = humanoid(&T_POSE, &mixamo).finish(Variant {
        skinned: true,
        ..PLAIN
    });
    let path = c.write(dir, "mixamo.gltf");
    (c, path)
}

fn goal_arg(effector: &str, p: DVec3) -> String {
    format!("{effector}={},{},{}", p.x, p.y, p.z)
}

#[test]
fn chain_flag_limits_what_moves() {
    let dir = tempdir();
    let (c, path) = mixamo_t_pose(dir.path());
    let (hand, fore) = ("mixamorig:LeftHand", "mixamorig:LeftForeArm");
    let pivot = c.origin(fore);
    let p = c.origin(hand);
    let target = turned(p, pivot, square_to(p - pivot), 20.0);
    let out = dir.path().join("out.glb");
    let goal = goal_arg(hand, target);
    let chain = format!("{hand}={fore}");
    let doc = solve_json(&path, &out, &["--goal", &goal, "--chain", &chain]);
    assert_eq!(doc["reached"], true, "{doc}");
    assert_eq!(doc["goals"][0]["chain_root"], fore);
    let moved = moved_of(&doc);
    assert!(moved.iter().any(|m| m == fore), "{moved:?}");
    assert!(moved.iter().all(|m| m == fore || m == hand), "{moved:?}");
    // a root that is not above the effector: one line, exit 1
    let bad = format!("{hand}=mixamorig:RightForeArm");
    let o = run(&[
        "solve",
        s(&path),
        "--goal",
        &goal,
        "--chain",
        &bad,
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    assert_eq!(text(&o.stderr).trim_end().lines().count(), 1, "{o:?}");
    // a chain for an effector without a goal, or together with --whole-body: usage errors
    let stray = "mixamorig:RightHand=mixamorig:RightArm";
    for extra in [
        vec!["--chain", stray],
        vec!["--whole-body", "--chain", chain.as_str()],
    ] {
        let mut args = vec!["solve", s(&path), "--goal", goal.as_str(), "--out", s(&out)];
        args.extend(extra);
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {o:?}");
    }
}

#[test]
fn whole_body_lets_the_spine_help_the_arm() {
    let dir = tempdir();
    let (c, path) = mixamo_t_pose(dir.path());
    let hand = "mixamorig:LeftHand";
    let top = "mixamorig:LeftShoulder";
    let arm = c.chain(top, hand);
    // straight out past the stretched arm's reach, within the body's
    let p = c.origin(hand);
    let target = p + (p - c.origin(top)).normalize() * 0.05 * c.size();
    let reach = |from: &str| {
        let bones = c.chain(from, hand);
        bones
            .windows(2)
            .map(|w| c.origin(&w[0]).distance(c.origin(&w[1])))
            .sum::<f64>()
    };
    assert!(target.distance(c.origin(top)) > reach(top) + 1e-3);
    assert!(target.distance(c.origin("mixamorig:Hips")) < 0.95 * reach("mixamorig:Hips"));
    let out = dir.path().join("out.gltf");
    let goal = goal_arg(hand, target);
    let limb = solve_json(&path, &out, &["--goal", &goal]);
    assert_eq!(limb["reached"], false, "{limb}");
    assert!(limb["goals"][0]["error"].as_f64().expect("error") > TOLERANCE);
    assert!(moved_of(&limb).iter().all(|m| arm.contains(m)), "{limb}");
    let body = solve_json(&path, &out, &["--goal", &goal, "--whole-body"]);
    assert_eq!(body["reached"], true, "{body}");
    assert_eq!(body["goals"][0]["chain_root"], "mixamorig:Hips");
    let moved = moved_of(&body);
    assert!(
        moved.iter().any(|m| !arm.contains(m)),
        "the body joined the reach: {moved:?}"
    );
    // a goal on a joint without a default goal moves the body above it
    let spine1 = "mixamorig:Spine1";
    let hips = c.origin("mixamorig:Hips");
    let t = turned(c.origin(spine1), hips, DVec3::Z, 20.0);
    let doc = solve_json(&path, &out, &["--goal", &goal_arg(spine1, t)]);
    assert_eq!(doc["reached"], true, "{doc}");
    assert_eq!(doc["goals"][0]["chain_root"], "mixamorig:Hips");
}

#[test]
fn restarts_are_the_default_and_no_restarts_conflicts() {
    let dir = tempdir();
    let (c, path) = mixamo_t_pose(dir.path());
    let p = c.origin("mixamorig:LeftHand");
    let goal = goal_arg(
        "mixamorig:LeftHand",
        turned(p, c.origin("mixamorig:LeftShoulder"), DVec3::Z, 20.0),
    );
    let out = dir.path().join("out.glb");
    let base = ["solve", s(&path), "--goal", &goal, "--out", s(&out)];
    for extra in [
        &["--no-restarts", "--restarts"][..],
        &["--no-restarts", "--budget-ms", "20"],
        &["--restarts", "--no-restarts", "--budget-ms", "20"],
    ] {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {o:?}");
        assert!(text(&o.stderr).contains("cannot be used with"), "{o:?}");
    }
    for extra in [
        &["--budget-ms", "20"][..],
        &["--restarts"],
        &["--restarts", "--budget-ms", "20"],
        &["--no-restarts"],
    ] {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        args.push("--json");
        let doc = json_of(&run(&args), &format!("{extra:?}"));
        assert_eq!(doc["reached"], true, "{extra:?}: {doc}");
    }
}

/// `--searches N` counts the restarts: exactly N searches on a goal out of reach, the same pose
/// from run to run; it replaces --budget-ms and needs restarts.
#[test]
fn searches_count_the_restarts() {
    let dir = tempdir();
    let (c, path) = mixamo_t_pose(dir.path());
    let far = c.origin("mixamorig:LeftShoulder") + DVec3::new(50.0, 0.0, 0.0);
    let goal = goal_arg("mixamorig:LeftHand", far);
    let (out, pose) = (dir.path().join("out.glb"), dir.path().join("pose.json"));
    let base = ["solve", s(&path), "--goal", &goal, "--out", s(&out)];
    for extra in [
        &["--searches", "3", "--budget-ms", "20"][..],
        &["--searches", "3", "--no-restarts"],
        &["--searches", "0"],
        &["--searches", "10001"],
        &["--searches", "two"],
    ] {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {o:?}");
    }
    let mut poses = Vec::new();
    for _ in 0..2 {
        let mut args = base.to_vec();
        args.extend_from_slice(&["--searches", "7", "--json", "--pose-json", s(&pose)]);
        let doc = json_of(&run(&args), "--searches 7");
        assert_eq!(doc["reached"], false, "{doc}");
        assert_eq!(doc["searches"], 7, "{doc}");
        poses.push(std::fs::read(&pose).expect("pose written"));
    }
    assert_eq!(poses[0], poses[1], "the same searches give the same pose");
}

#[test]
fn json_still_needs_out() {
    let dir = tempdir();
    let (c, path) = mixamo_t_pose(dir.path());
    let goal = goal_arg("mixamorig:LeftHand", c.origin("mixamorig:LeftHand"));
    // `solve --help`: --out is required; --json prints the result besides writing it
    let help = text(&run(&["solve", "--help"]).stdout);
    assert!(help.contains("--out <OUT>"), "{help}");
    let o = run(&["solve", s(&path), "--goal", &goal, "--json"]);
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    assert!(text(&o.stderr).contains("--out"), "{o:?}");
    assert!(o.stdout.is_empty(), "{o:?}");
}

#[test]
fn panda_reaches_its_target_by_default() {
    // the benchmark suite's Franka Panda (../shared/bench/suite, beside the project)
    let panda = shared("bench/suite/panda.gltf");
    if !panda.is_file() {
        eprintln!("skipped: {} not found", panda.display());
        return;
    }
    let dir = tempdir();
    let out = dir.path().join("panda.glb");
    let doc = solve_json(&panda, &out, &["--goal", "panda_flange=0.4,0.2,0.5"]);
    assert_eq!(doc["reached"], true, "{doc}");
    let g = &doc["goals"][0];
    assert!(g["error"].as_f64().expect("error") < TOLERANCE, "{g}");
    assert!(vec3(&g["point"]).distance(DVec3::new(0.4, 0.2, 0.5)) < TOLERANCE);
    // the plain line says the same
    let o = run(&[
        "solve",
        s(&panda),
        "--goal",
        "panda_flange=0.4,0.2,0.5",
        "--out",
        s(&out),
    ]);
    assert!(o.status.success(), "{o:?}");
    assert!(text(&o.stdout).contains(": reached after"), "{o:?}");
}

// ---------------------------------------------------------------------------------------------
// Shared characters

#[test]
fn shared_characters_get_both_hands_and_both_feet() {
    // third-party characters in ../shared/gltf (beside the project; see its README)
    let files = [
        "gltf/CesiumMan/CesiumMan.glb",
        "gltf/RiggedFigure/RiggedFigure.glb",
        "gltf/Fox/Fox.glb",
        "gltf/Cryptovoxels_VRM/cryptovoxels.vrm",
        "gltf/RobotExpressive/RobotExpressive.glb",
    ];
    let dir = tempdir();
    for f in files {
        let path = shared(f);
        if !path.is_file() {
            eprintln!("skipped: {} not found", path.display());
            continue;
        }
        let doc = info(&path);
        let origins: Vec<DVec3> = doc["joints"]
            .as_array()
            .expect("joints")
            .iter()
            .map(|j| vec3(&j["origin"]))
            .collect();
        let joints = check_goal_shape(&doc, box_size(&origins), f);
        let goals = goals_of(&doc);
        let list = names_of(goals);
        for role in ["hand_left", "hand_right", "foot_left", "foot_right"] {
            assert!(
                goals.iter().any(|g| g["role"] == role),
                "{f}: no {role}: {list:?}"
            );
        }
        for control in ["Foot.L", "Foot.R", "PoleTarget.L", "PoleTarget.R"] {
            assert!(
                goals.iter().all(|g| g["effector"] != control),
                "{f}: {control} is a goal: {list:?}"
            );
        }
        // the left hand turned 20° about its chain root: reached, only its chain moves
        let g = goals
            .iter()
            .find(|g| g["role"] == "hand_left")
            .expect("a left hand");
        let find = |n: &Value| {
            joints
                .iter()
                .position(|j| j.0 == n.as_str().expect("name"))
                .expect("a joint")
        };
        let (e, r) = (find(&g["effector"]), find(&g["chain_root"]));
        let mut chain = vec![e];
        while *chain.last().expect("one") != r {
            chain.push(joints[*chain.last().expect("one")].2.expect("above"));
        }
        let p = vec3(&g["point"]);
        let pivot = joints[r].1;
        let target = turned(p, pivot, square_to(p - pivot), 20.0);
        let out = dir.path().join("posed.glb");
        let name = g["effector"].as_str().expect("name");
        let res = solve_json(&path, &out, &["--goal", &goal_arg(name, target)]);
        assert_eq!(res["reached"], true, "{f}: {res}");
        assert!(res["goals"][0]["error"].as_f64().expect("error") < TOLERANCE);
        for m in moved_of(&res) {
            assert!(
                chain.iter().any(|&j| joints[j].0 == m),
                "{f}: {m} moved, outside the left arm's chain"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Screenshots

#[cfg(feature = "gui")]
fn screenshot(args: &[&str]) -> String {
    let xdg = std::env::temp_dir().join(format!("ik-playground-xdg-{}", std::process::id()));
    std::fs::create_dir_all(&xdg).expect("runtime dir");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&xdg, std::fs::Permissions::from_mode(0o700)).expect("chmod");
    }
    let mut cmd = crate::common::bin();
    cmd.arg("screenshot").args(args).args(["--size", "320x240"]);
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        cmd.env("XDG_RUNTIME_DIR", &xdg);
    }
    let o = cmd.output().expect("the binary runs");
    assert!(
        o.status.success(),
        "screenshot {args:?} (needs a graphics adapter; lavapipe will do): {}",
        text(&o.stderr)
    );
    text(&o.stdout)
}

/// `screenshot --window`'s outcome: (words, frames, residual mm).
#[cfg(feature = "gui")]
fn window_outcome(line: &str) -> (&'static str, usize, f64) {
    let frames = |after: &str| -> usize {
        let rest = &line[line.find(after).expect("found") + after.len()..];
        rest.split_whitespace()
            .next()
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("no frame count: {line}"))
    };
    let outcome = if line.contains(", converged after ") {
        ("converged", frames("converged after "))
    } else if line.contains(", settled after ") && line.contains("frames: a goal is out of reach") {
        ("settled", frames("settled after "))
    } else if line.contains(", still solving after ") && line.contains("frames (the cap)") {
        ("still solving", frames("still solving after "))
    } else {
        panic!("not one of the three outcomes: {line}")
    };
    let residual: f64 = line
        .split("residual ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|r| r.parse().ok())
        .unwrap_or_else(|| panic!("no residual: {line}"));
    assert!(outcome.1 <= 600, "past the 600-frame cap: {line}");
    if outcome.0 == "still solving" {
        assert_eq!(outcome.1, 600, "{line}");
    }
    (outcome.0, outcome.1, residual)
}

#[cfg(feature = "gui")]
#[test]
fn screenshot_window_chases_exactly_the_given_goals() {
    let dir = tempdir();
    let (c, path) = mixamo_t_pose(dir.path());
    let png = dir.path().join("shot.png");
    // the chest turned 60° about the hips: met alone; with the default goals kept too, the
    // stretched arms and legs and the head could not hold theirs
    let spine = "mixamorig:Spine1";
    let t = turned(c.origin(spine), c.origin("mixamorig:Hips"), DVec3::Z, 60.0);
    let line = screenshot(&[
        s(&path),
        "--window",
        "--goal",
        &goal_arg(spine, t),
        "--out",
        s(&png),
    ]);
    let (outcome, _, residual) = window_outcome(&line);
    assert_eq!(outcome, "converged", "{line}");
    assert!(residual <= TOLERANCE * 1e3, "{line}");
    assert!(png.is_file());
    // far out of reach: it settles (or hits the cap), never "converged"
    let far = c.origin("mixamorig:LeftHand") + DVec3::X * 10.0 * c.size();
    let line = screenshot(&[
        s(&path),
        "--window",
        "--goal",
        &goal_arg("mixamorig:LeftHand", far),
        "--out",
        s(&png),
    ]);
    let (outcome, _, residual) = window_outcome(&line);
    assert_ne!(outcome, "converged", "{line}");
    assert!(residual > 1e3 * c.size(), "{line}");
}

#[cfg(feature = "gui")]
#[test]
fn screenshots_grab_a_childless_bone_at_its_tip() {
    let dir = tempdir();
    let names = |slot: Slot, side: Side| match slot {
        Slot::Root | Slot::Hand | Slot::Finger(..) | Slot::Foot | Slot::Toe => None,
        _ => blender(slot, side),
    };
    let c = humanoid(&T_POSE, &names).finish(Variant {
        skinned: true,
        ..PLAIN
    });
    let path = c.write(dir.path(), "leaves.gltf");
    // the forearm's tip turned 20° about the shoulder: out of the elbow pivot's reach
    let (tip, pivot) = (c.tip("forearm.L"), c.origin("shoulder.L"));
    let target = turned(tip, pivot, DVec3::Z, 20.0);
    let pivot_reach = c.origin("upper_arm.L").distance(pivot)
        + c.origin("forearm.L").distance(c.origin("upper_arm.L"));
    assert!(target.distance(pivot) > pivot_reach + 0.01);
    let goal = goal_arg("forearm.L", target);
    let png = dir.path().join("shot.png");
    let line = screenshot(&[s(&path), "--goal", &goal, "--out", s(&png)]);
    assert!(
        line.contains("1 goal(s), solver lm: reached after"),
        "{line}"
    );
    let line = screenshot(&[s(&path), "--window", "--goal", &goal, "--out", s(&png)]);
    let (outcome, _, residual) = window_outcome(&line);
    assert_eq!(outcome, "converged", "{line}");
    assert!(residual <= TOLERANCE * 1e3, "{line}");
}
