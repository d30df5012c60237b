//! The checked URDF tree as a glTF document (JSON and BIN chunk), in the schema the glTF loader
//! reads (`extras.ik`), with the visuals as meshes.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use glam::{DAffine3, DQuat, DVec3, EulerRot};
use serde_json::{json, Map, Value};

use super::meshes::{self, TriMesh};
use super::model::{self, Geometry, JointType};
use super::packages::{resolve_in, split_package_uri, Packages};
use super::parse::{type_name, Tree};
use crate::io::files::{FileRef, Folders};
use crate::kinematics::{Body, Collider, Inertial, Shape};

pub use crate::io::shapes::COLLISION_COLOR;

/// The neutral grey of a visual with no colour of its own.
pub const DEFAULT_COLOR: [f32; 4] = [0.7, 0.7, 0.7, 1.0];

/// What the conversion made.
#[derive(Debug, Default)]
pub(super) struct Built {
    pub json: Value,
    pub bin: Vec<u8>,
    pub inputs: Vec<FileRef>,
    pub warnings: Vec<String>,
    pub meshes_found: usize,
    pub meshes_missing: Vec<String>,
    /// Joint node name per URDF joint name (the node of a 1-DOF joint; a planar joint's pin).
    pub joint_nodes: HashMap<String, String>,
    /// Link node name per URDF link name.
    pub link_nodes: HashMap<String, String>,
}

/// `origin` (xyz, rpy) as a transform: R = Rz(yaw)·Ry(pitch)·Rx(roll).
pub(super) fn pose(p: &model::Pose) -> (DVec3, DQuat) {
    let [r, pi, y] = p.rpy;
    (
        DVec3::from_array(p.xyz),
        DQuat::from_euler(EulerRot::ZYX, y, pi, r).normalize(),
    )
}

/// The most triangles a robot's mesh files make in all (each use of a file counted). With
/// [`meshes::MAX_FILE_TRIANGLES`] it bounds the memory of a robot's meshes.
pub(super) const MAX_ROBOT_TRIANGLES: u64 = 2_000_000;

/// Where mesh references lead: the URDF's folder, the package roots, the allowed folders.
pub(super) struct MeshFiles {
    pub urdf_dir: PathBuf,
    pub allowed: Vec<PathBuf>,
    pub packages: Packages,
    folders: Folders,
    known_roots: usize,
    /// Triangles of the meshes drawn so far (a mesh used twice counts twice).
    triangles: u64,
    cache: HashMap<PathBuf, Result<Vec<TriMesh>, String>>,
}

impl MeshFiles {
    pub fn new(urdf_dir: &Path, allowed: &[PathBuf], packages: Packages) -> Self {
        let mut allowed = allowed.to_vec();
        allowed.push(urdf_dir.to_path_buf());
        Self {
            folders: Folders::new(urdf_dir, &allowed),
            urdf_dir: urdf_dir.to_path_buf(),
            allowed,
            packages,
            known_roots: 0,
            triangles: 0,
            cache: HashMap::new(),
        }
    }

    fn resolve(&mut self, filename: &str) -> Result<PathBuf, String> {
        match split_package_uri(filename) {
            Some((pkg, rest)) => {
                let root = self.packages.find(pkg).ok_or_else(|| {
                    format!(
                        "package '{}' not found (searched ROS_PACKAGE_PATH, --package-path, \
                         --allow-dir and the URDF's ancestors)",
                        pkg.escape_debug()
                    )
                })?;
                let n = self.packages.found().count();
                if n != self.known_roots {
                    self.known_roots = n;
                    let mut all = self.allowed.clone();
                    all.extend(self.packages.found().cloned());
                    self.folders = Folders::new(&self.urdf_dir, &all);
                }
                resolve_in(&root, rest)
            }
            None => self.folders.resolve(filename),
        }
    }

    fn load(&mut self, filename: &str, inputs: &mut Vec<FileRef>) -> Result<Vec<TriMesh>, String> {
        let real = self.resolve(filename)?;
        let r = match self.cache.get(&real) {
            Some(r) => r.clone(),
            None => {
                let r = meshes::load_file(&real, &self.folders, inputs);
                self.cache.insert(real, r.clone());
                r
            }
        }?;
        let triangles: u64 = r.iter().map(|m| m.indices.len() as u64 / 3).sum();
        if self.triangles + triangles > MAX_ROBOT_TRIANGLES {
            return Err(format!(
                "the robot's meshes would make more than {MAX_ROBOT_TRIANGLES} triangles with \
                 this one's {triangles}"
            ));
        }
        self.triangles += triangles;
        Ok(r)
    }
}

/// A unique node name: `name` itself unless an earlier node has it, then `name#tag`,
/// `name#tag2`, …
fn unique(name: &str, taken: &HashSet<String>, tag: &str) -> String {
    if !taken.contains(name) {
        return name.to_string();
    }
    let mut k = 1;
    loop {
        let n = if k == 1 {
            format!("{name}#{tag}")
        } else {
            format!("{name}#{tag}{k}")
        };
        if !taken.contains(&n) {
            return n;
        }
        k += 1;
    }
}

struct Writer {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Writer {
    fn view(&mut self, bytes: &[u8]) -> usize {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.views
            .push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()}));
        self.views.len() - 1
    }

    fn vec3s(&mut self, v: &[[f32; 3]], bounds: bool) -> usize {
        let bytes: Vec<u8> = v.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes);
        let mut a =
            json!({"bufferView": view, "componentType": 5126, "count": v.len(), "type": "VEC3"});
        if bounds {
            let mut lo = [f32::INFINITY; 3];
            let mut hi = [f32::NEG_INFINITY; 3];
            for p in v {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    fn indices(&mut self, i: &[u32]) -> usize {
        let bytes: Vec<u8> = i.iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes);
        self.accessors.push(
            json!({"bufferView": view, "componentType": 5125, "count": i.len(), "type": "SCALAR"}),
        );
        self.accessors.len() - 1
    }
}

/// Builds the glTF document of `tree`. With `mimic` false, mimic couplings are kept in
/// `extras.urdf` only (the follower loads as an ordinary joint).
pub(super) fn build(tree: &Tree, files: &mut MeshFiles, mimic: bool) -> Built {
    let mut out = Built::default();
    let planar_names = plan_names(&tree.robot, &mut out);
    let mut b = Builder {
        tree,
        files,
        mimic,
        planar_names,
        out,
        w: Writer {
            bin: Vec::new(),
            views: Vec::new(),
            accessors: Vec::new(),
        },
        meshes_json: Vec::new(),
        materials: Vec::new(),
        nodes: Nodes::default(),
    };
    enum Item {
        Link(usize, Option<usize>),
        Joint(usize, usize),
    }
    let mut stack = vec![Item::Link(tree.root, None)];
    while let Some(item) = stack.pop() {
        match item {
            Item::Link(l, parent) => {
                let me = b.link(l, parent);
                for &k in tree.child_joints[l].iter().rev() {
                    stack.push(Item::Joint(k, me));
                }
            }
            Item::Joint(k, parent) => {
                let me = b.joint(k, parent);
                let child = &tree.robot.joints[k].child;
                stack.push(Item::Link(tree.link_index[child], Some(me)));
            }
        }
    }
    b.document()
}

/// Node names, fixed before the walk so that mimic can name its leader: fills `out`'s
/// `joint_nodes` and `link_nodes`, and gives each planar joint's node names by joint index (its
/// two prisms, then its pin). Joints keep their URDF names (they name the DOFs, as ROS tools and
/// Pinocchio do); a link named like a joint gets a suffix.
fn plan_names(robot: &model::Robot, out: &mut Built) -> HashMap<usize, [String; 3]> {
    let mut taken: HashSet<String> = robot.joints.iter().map(|j| j.name.clone()).collect();
    let mut planar_names: HashMap<usize, [String; 3]> = HashMap::new();
    for (k, j) in robot.joints.iter().enumerate() {
        out.joint_nodes.insert(j.name.clone(), j.name.clone());
        if j.joint_type == JointType::Planar {
            let x = unique(&format!("{}.x", j.name), &taken, "joint");
            taken.insert(x.clone());
            let y = unique(&format!("{}.y", j.name), &taken, "joint");
            taken.insert(y.clone());
            planar_names.insert(k, [x, y, j.name.clone()]);
        }
    }
    for l in &robot.links {
        let n = unique(&l.name, &taken, "link");
        taken.insert(n.clone());
        out.link_nodes.insert(l.name.clone(), n);
    }
    planar_names
}

/// The glTF nodes made so far, each with its children.
#[derive(Default)]
struct Nodes {
    nodes: Vec<Map<String, Value>>,
    children: Vec<Vec<usize>>,
}

impl Nodes {
    /// Adds node `n` under `parent`; its index.
    fn add(&mut self, parent: Option<usize>, n: Map<String, Value>) -> usize {
        self.nodes.push(n);
        self.children.push(Vec::new());
        let i = self.nodes.len() - 1;
        if let Some(p) = parent {
            self.children[p].push(i);
        }
        i
    }

    /// The nodes as JSON, each with its `children` (when it has any).
    fn into_json(self) -> Vec<Value> {
        self.nodes
            .into_iter()
            .zip(self.children)
            .map(|(mut n, c)| {
                if !c.is_empty() {
                    n.insert("children".into(), json!(c));
                }
                Value::Object(n)
            })
            .collect()
    }
}

/// The conversion under way: the nodes, meshes, materials and buffer made so far.
struct Builder<'a> {
    tree: &'a Tree,
    files: &'a mut MeshFiles,
    mimic: bool,
    /// Node names of each planar joint (by joint index): its two prisms, then its pin.
    planar_names: HashMap<usize, [String; 3]>,
    out: Built,
    w: Writer,
    meshes_json: Vec<Value>,
    materials: Vec<[f32; 4]>,
    nodes: Nodes,
}

impl Builder<'_> {
    /// Adds link `l`'s node (with its visuals' and collision shapes' mesh) under `parent`; its
    /// index.
    fn link(&mut self, l: usize, parent: Option<usize>) -> usize {
        let robot = &self.tree.robot;
        let link = &robot.links[l];
        let mut n = Map::new();
        let node_name = &self.out.link_nodes[&link.name];
        n.insert("name".into(), json!(node_name));
        let mut urdf = json!({"type": "link"});
        if *node_name != link.name {
            urdf["link"] = json!(link.name);
        }
        let mut extras = json!({ "urdf": urdf });
        let body = link_body(link, &mut self.out.warnings);
        if let Some(b) = crate::io::gltf::body_json(&body) {
            extras["ik"] = json!({"joint": "fixed", "body": b});
        }
        n.insert("extras".into(), extras);
        let prims = link_primitives(
            link,
            robot,
            self.files,
            &mut self.out,
            &mut self.w,
            &mut self.materials,
        );
        if !prims.is_empty() {
            self.meshes_json
                .push(json!({"name": link.name, "primitives": prims}));
            n.insert("mesh".into(), json!(self.meshes_json.len() - 1));
        }
        self.nodes.add(parent, n)
    }

    /// Adds joint `k`'s node under node `parent` (a planar joint's two prisms first, then its
    /// pin); the index of the node its child link goes under.
    fn joint(&mut self, k: usize, parent: usize) -> usize {
        let robot = &self.tree.robot;
        let j = &robot.joints[k];
        let (t, r) = pose(&j.origin);
        let axis = unit_axis(j.axis);
        let driver = self.tree.drivers[k].map(|(l, m, o)| (robot.joints[l].name.clone(), m, o));
        let (ik, urdf) = joint_extras(j, driver, axis, &self.out.joint_nodes, self.mimic);
        let mut parent = Some(parent);
        let planar = self.planar_names.get(&k);
        if let Some([x, y, _]) = planar {
            parent = planar_prisms(&mut self.nodes, j, [x, y], axis, (t, r), parent);
        }
        let mut n = Map::new();
        n.insert("name".into(), json!(self.out.joint_nodes[&j.name]));
        if planar.is_none() {
            n.insert("translation".into(), json!(t.to_array()));
            n.insert("rotation".into(), json!(r.to_array()));
        }
        n.insert("extras".into(), json!({"ik": ik, "urdf": urdf}));
        self.nodes.add(parent, n)
    }

    /// The finished document: the scene of the nodes, with the meshes, materials, accessors and
    /// buffer when there are meshes.
    fn document(self) -> Built {
        let Builder {
            tree,
            mut out,
            w,
            meshes_json,
            materials,
            nodes,
            ..
        } = self;
        let mut doc = json!({
            "asset": {"version": "2.0", "generator": "ik-playground (from URDF)"},
            "scene": 0,
            "scenes": [{"name": tree.robot.name, "nodes": [0]}],
            "nodes": nodes.into_json(),
        });
        if !meshes_json.is_empty() {
            doc["meshes"] = json!(meshes_json);
            doc["materials"] = json!(materials
                .iter()
                .map(
                    |c| json!({"pbrMetallicRoughness": {"baseColorFactor": c, "metallicFactor": 0.0,
                    "roughnessFactor": 0.8}, "doubleSided": true})
                )
                .collect::<Vec<_>>());
            doc["accessors"] = json!(w.accessors);
            doc["bufferViews"] = json!(w.views);
            doc["buffers"] = json!([{"byteLength": w.bin.len()}]);
        }
        out.json = doc;
        out.bin = w.bin;
        out
    }
}

/// A joint node's `extras.ik` (its kind, axis, limits, and with `mimic` its mimic coupling) and
/// `extras.urdf` (its URDF type, velocity and effort, and its mimic coupling) for joint `j`
/// with unit `axis`; `joint_nodes` names the mimic leader's node.
fn joint_extras(
    j: &model::Joint,
    driver: Option<(String, f64, f64)>,
    axis: DVec3,
    joint_nodes: &HashMap<String, String>,
    mimic: bool,
) -> (Value, Map<String, Value>) {
    let mut urdf = Map::new();
    urdf.insert("type".into(), json!(type_name(j.joint_type)));
    if j.limit.velocity.is_finite() && j.limit.velocity != 0.0 {
        urdf.insert("velocity".into(), json!(j.limit.velocity));
    }
    if j.limit.effort.is_finite() && j.limit.effort != 0.0 {
        urdf.insert("effort".into(), json!(j.limit.effort));
    }
    let mut ik = ik_joint(j, axis);
    if let Some((leader, multiplier, offset)) = driver {
        let mm = json!({
            "joint": joint_nodes[&leader],
            "multiplier": multiplier,
            "offset": offset,
        });
        urdf.insert("mimic".into(), mm.clone());
        if mimic {
            ik["mimic"] = mm;
        }
    }
    (ik, urdf)
}

/// Joint `j`'s `extras.ik` without mimic: revolute (continuous and a planar joint's pin too)
/// or prismatic about unit `axis`, with its limits where both are finite; free (floating) or
/// fixed.
fn ik_joint(j: &model::Joint, axis: DVec3) -> Value {
    let limits = (j.limit.lower.is_finite() && j.limit.upper.is_finite())
        .then_some([j.limit.lower, j.limit.upper]);
    match j.joint_type {
        JointType::Revolute => {
            let mut m = json!({"joint": "revolute", "axis": axis.to_array()});
            if let Some(l) = limits {
                m["limits"] = json!(l);
            }
            m
        }
        JointType::Continuous => json!({"joint": "revolute", "axis": axis.to_array()}),
        JointType::Prismatic => {
            let mut m = json!({"joint": "prismatic", "axis": axis.to_array()});
            if let Some(l) = limits {
                m["limits"] = json!(l);
            }
            m
        }
        JointType::Floating => json!({"joint": "free"}),
        JointType::Planar => json!({"joint": "revolute", "axis": axis.to_array()}),
        JointType::Fixed => json!({"joint": "fixed"}),
    }
}

/// Planar joint `j`'s two prism nodes (named `names`) under `parent`: along unit vectors
/// orthogonal to its `axis`, the first at the joint's origin `(t, r)`; the second's index, the
/// node the pin goes under.
fn planar_prisms(
    nodes: &mut Nodes,
    j: &model::Joint,
    names: [&String; 2],
    axis: DVec3,
    (t, r): (DVec3, DQuat),
    mut parent: Option<usize>,
) -> Option<usize> {
    // two prisms along unit vectors orthogonal to the axis, then the pin
    let (u, v) = axis.any_orthonormal_pair();
    for (name, dir, first) in [(names[0], u, true), (names[1], v, false)] {
        let mut n = Map::new();
        n.insert("name".into(), json!(name));
        if first {
            n.insert("translation".into(), json!(t.to_array()));
            n.insert("rotation".into(), json!(r.to_array()));
        }
        n.insert(
            "extras".into(),
            json!({"ik": {"joint": "prismatic", "axis": dir.to_array()},
                   "urdf": {"type": "planar", "joint": j.name}}),
        );
        parent = Some(nodes.add(parent, n));
    }
    parent
}

/// `a` (not zero: [`super::parse`] refused that) scaled to unit length, robust to tiny and huge
/// components.
fn unit_axis(a: [f64; 3]) -> DVec3 {
    let v = DVec3::from_array(a);
    let big = v.abs().max_element();
    (v / big).normalize()
}

/// A link's body: its `<collision>` boxes, cylinders, spheres and capsules as shapes (its
/// collision meshes are primitives of its node, which the loader adds to the body), and its
/// `<inertial>` (a massless link has none). A shape or inertial with unusable numbers is dropped
/// with a warning.
fn link_body(link: &model::Link, warnings: &mut Vec<String>) -> Body {
    let mut body = Body::default();
    let name = link.name.escape_debug();
    for (ci, c) in link.collision.iter().enumerate() {
        let shape = match c.geometry {
            Geometry::Box { size } => Shape::Box {
                size: DVec3::from_array(size),
            },
            Geometry::Cylinder { radius, length } => Shape::Cylinder { radius, length },
            Geometry::Sphere { radius } => Shape::Sphere { radius },
            Geometry::Capsule { radius, length } => Shape::Capsule { radius, length },
            Geometry::Mesh { .. } => continue,
        };
        let (t, r) = pose(&c.origin);
        let one = Body {
            colliders: vec![Collider::new(shape).at(t, r)],
            inertial: None,
        };
        match one.check(&link.name) {
            Ok(()) => body.colliders.extend(one.colliders),
            Err(_) => warnings.push(format!(
                "link '{name}': collision {ci}: its size or origin is not positive and finite; \
                 the shape is dropped"
            )),
        }
    }
    if let Some(i) = &link.inertial {
        let (com, r) = pose(&i.origin);
        let [xx, xy, xz, yy, yz, zz] = i.inertia;
        let local = glam::DMat3::from_cols_array(&[xx, xy, xz, xy, yy, yz, xz, yz, zz]);
        let rot = glam::DMat3::from_quat(r);
        let inertial = Inertial {
            mass: i.mass,
            com,
            inertia: rot * local * rot.transpose(),
        };
        let one = Body {
            colliders: Vec::new(),
            inertial: Some(inertial),
        };
        if i.mass != 0.0 {
            match one.check(&link.name) {
                Ok(()) => body.inertial = one.inertial,
                Err(_) => warnings.push(format!(
                    "link '{name}': <inertial>: its mass is not positive or its numbers are not \
                     finite; ignored"
                )),
            }
        }
    }
    body
}

/// The glTF primitives of a link's visuals and collision meshes (in the link's frame), each
/// with its material; collision ones are marked `extras.urdf.collision` (the loader adds them to
/// the link's body as mesh shapes; the renderer draws bodies translucent, on request).
fn link_primitives(
    link: &model::Link,
    robot: &model::Robot,
    files: &mut MeshFiles,
    out: &mut Built,
    w: &mut Writer,
    materials: &mut Vec<[f32; 4]>,
) -> Vec<Value> {
    let mut prims = Vec::new();
    for (vi, visual) in link.visual.iter().enumerate() {
        let urdf_color = visual.material.as_ref().and_then(|mat| {
            mat.color.or_else(|| {
                robot
                    .materials
                    .iter()
                    .find(|g| !mat.name.is_empty() && g.name == mat.name)
                    .and_then(|g| g.color)
            })
        });
        let shape = ShapeElement {
            what: format!("link '{}': visual {vi}", link.name.escape_debug()),
            origin: &visual.origin,
            geometry: &visual.geometry,
            color: urdf_color,
            collision: false,
        };
        shape_primitives(&shape, files, out, w, materials, &mut prims);
    }
    for (ci, c) in link.collision.iter().enumerate() {
        if !matches!(c.geometry, Geometry::Mesh { .. }) {
            // the link's body holds it as a shape
            continue;
        }
        let shape = ShapeElement {
            what: format!("link '{}': collision {ci}", link.name.escape_debug()),
            origin: &c.origin,
            geometry: &c.geometry,
            color: None,
            collision: true,
        };
        shape_primitives(&shape, files, out, w, materials, &mut prims);
    }
    prims
}

/// One `<visual>` or `<collision>` element of a link.
struct ShapeElement<'a> {
    /// How messages name it.
    what: String,
    origin: &'a model::Pose,
    geometry: &'a Geometry,
    /// The URDF material's colour (visuals only).
    color: Option<[f64; 4]>,
    collision: bool,
}

/// Appends the primitives of one shape to `prims`.
fn shape_primitives(
    shape: &ShapeElement<'_>,
    files: &mut MeshFiles,
    out: &mut Built,
    w: &mut Writer,
    materials: &mut Vec<[f32; 4]>,
    prims: &mut Vec<Value>,
) {
    let (t, r) = pose(shape.origin);
    let mut scale = DVec3::ONE;
    let what = &shape.what;
    let parts: Vec<TriMesh> = match shape.geometry {
        Geometry::Box { size } => vec![meshes::cuboid(*size)],
        Geometry::Cylinder { radius, length } => vec![meshes::cylinder(*radius, *length)],
        Geometry::Sphere { radius } => vec![meshes::capsule(*radius, 0.0)],
        Geometry::Capsule { radius, length } => vec![meshes::capsule(*radius, *length)],
        Geometry::Mesh { filename, scale: s } => {
            if let Some(s) = s {
                scale = DVec3::from_array(*s);
            }
            match files.load(filename, &mut out.inputs) {
                Ok(m) => {
                    out.meshes_found += 1;
                    m
                }
                Err(e) => {
                    out.warnings.push(format!(
                        "{what}: mesh '{}': {e}; not drawn",
                        filename.escape_debug()
                    ));
                    out.meshes_missing.push(filename.clone());
                    return;
                }
            }
        }
    };
    let m = DAffine3::from_scale_rotation_translation(scale, r, t);
    if !m.is_finite() || m.matrix3.determinant().abs() < 1e-18 {
        out.warnings.push(format!(
            "{what}: its origin or scale is degenerate or not finite; not drawn"
        ));
        return;
    }
    for part in parts {
        let part = part.transformed(&m);
        if !part.is_finite() || part.indices.is_empty() {
            continue;
        }
        let color = if shape.collision {
            COLLISION_COLOR
        } else {
            shape
                .color
                .map(|c| c.map(|v| v.clamp(0.0, 1.0) as f32))
                .or(part.color)
                .unwrap_or(DEFAULT_COLOR)
        };
        let mat = match materials.iter().position(|c| *c == color) {
            Some(i) => i,
            None => {
                materials.push(color);
                materials.len() - 1
            }
        };
        let pos = w.vec3s(&part.positions, true);
        let nor = w.vec3s(&part.normals, false);
        let idx = w.indices(&part.indices);
        let mut prim = json!({"attributes": {"POSITION": pos, "NORMAL": nor}, "indices": idx,
            "material": mat});
        if shape.collision {
            prim["extras"] = json!({"urdf": {"collision": true}});
        }
        prims.push(prim);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_is_fixed_axis_roll_pitch_yaw() {
        let p = model::Pose {
            xyz: [1.0, 2.0, 3.0],
            rpy: [0.3, -0.4, 1.1],
        };
        let (t, q) = pose(&p);
        assert_eq!(t, DVec3::new(1.0, 2.0, 3.0));
        let want = glam::DMat3::from_rotation_z(1.1)
            * glam::DMat3::from_rotation_y(-0.4)
            * glam::DMat3::from_rotation_x(0.3);
        let got = glam::DMat3::from_quat(q);
        assert!((got - want).to_cols_array().iter().all(|d| d.abs() < 1e-12));
    }

    #[test]
    fn names_taken_get_a_suffix() {
        let taken: HashSet<String> = ["a".to_string(), "a#link".to_string()].into();
        assert_eq!(unique("b", &taken, "link"), "b");
        assert_eq!(unique("a", &taken, "link"), "a#link2");
    }
}
