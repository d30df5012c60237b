//! A URDF's elements read from its XML document, by the rules of urdfdom (the ROS reference
//! parser, which Pinocchio and ROS tools use): what it refuses we refuse, in one line naming the
//! element and its line; what it logs and drops (a visual with an unknown geometry, a material
//! without a usable colour, a broken `<inertial>`) we drop with a warning, so that a robot opens
//! with the same joints and DOFs as there.
//!
//! Where urdfdom stops reading a link at its first bad visual or collision, the others are
//! kept here: that changes no joint, and loses less of what the file draws. Numbers may be
//! separated by any white space (urdfdom splits on spaces only).

use std::collections::HashMap;

use roxmltree::{Document, Node};

use crate::io::numbers::short;

/// A URDF robot: its links, joints and robot-level materials, in file order.
#[derive(Clone, Debug, Default)]
pub(super) struct Robot {
    pub name: String,
    pub links: Vec<Link>,
    pub joints: Vec<Joint>,
    pub materials: Vec<Material>,
}

#[derive(Clone, Debug, Default)]
pub(super) struct Link {
    pub name: String,
    pub visual: Vec<Visual>,
    pub collision: Vec<Collision>,
    pub inertial: Option<Inertial>,
}

/// A link's mass properties (not used by the kinematics yet; read so that a broken one is told,
/// and kept for the link's body).
#[derive(Clone, Debug, Default)]
#[allow(dead_code)]
pub(super) struct Inertial {
    pub origin: Pose,
    pub mass: f64,
    /// ixx, ixy, ixz, iyy, iyz, izz.
    pub inertia: [f64; 6],
}

#[derive(Clone, Debug)]
pub(super) struct Visual {
    pub origin: Pose,
    pub geometry: Geometry,
    pub material: Option<Material>,
}

#[derive(Clone, Debug)]
pub(super) struct Collision {
    pub origin: Pose,
    pub geometry: Geometry,
}

/// A material: a name and, where given and valid, a colour (RGBA in [0, 1]).
#[derive(Clone, Debug, Default)]
pub(super) struct Material {
    pub name: String,
    pub color: Option<[f64; 4]>,
}

#[derive(Clone, Debug, PartialEq)]
pub(super) enum Geometry {
    Box {
        size: [f64; 3],
    },
    Cylinder {
        radius: f64,
        length: f64,
    },
    Sphere {
        radius: f64,
    },
    Capsule {
        radius: f64,
        length: f64,
    },
    Mesh {
        filename: String,
        scale: Option<[f64; 3]>,
    },
}

/// An `<origin>`: translation and roll-pitch-yaw.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Pose {
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum JointType {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
    Floating,
    Planar,
}

#[derive(Clone, Debug)]
pub(super) struct Joint {
    pub name: String,
    pub joint_type: JointType,
    pub parent: String,
    pub child: String,
    pub origin: Pose,
    /// As written (not normalised); (1, 0, 0) when there is no `<axis>`.
    pub axis: [f64; 3],
    pub limit: Limit,
    pub mimic: Option<Mimic>,
    /// The line of its `<joint>` element.
    pub line: u32,
}

/// A `<limit>` (zeros where there is none, as urdfdom).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Limit {
    pub lower: f64,
    pub upper: f64,
    pub effort: f64,
    pub velocity: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub(super) struct Mimic {
    pub joint: String,
    pub multiplier: f64,
    pub offset: f64,
}

/// Warnings of one kind are given once, with how many times and where first.
#[derive(Debug, Default)]
pub(super) struct Warnings {
    kinds: Vec<(String, String, usize)>,
    index: HashMap<String, usize>,
}

impl Warnings {
    /// Notes a problem of kind `kind` at `place` (a link or joint and its line).
    fn add(&mut self, kind: String, place: String) {
        match self.index.get(&kind) {
            Some(&i) => self.kinds[i].2 += 1,
            None => {
                self.index.insert(kind.clone(), self.kinds.len());
                self.kinds.push((kind, place, 1));
            }
        }
    }

    /// One line per kind: `place: kind` (and how many more).
    pub fn lines(self) -> Vec<String> {
        self.kinds
            .into_iter()
            .map(|(kind, place, n)| {
                if n == 1 {
                    format!("{place}: {kind}")
                } else {
                    format!("{place}: {kind} (and {} more like it)", n - 1)
                }
            })
            .collect()
    }
}

fn q(name: &str) -> String {
    format!("'{}'", name.escape_debug())
}

/// The line of `node`.
fn line(lines: &Lines, node: Node) -> u32 {
    lines.of(node.range().start)
}

/// Where each line of a document starts, so that a node's line is a binary search (roxmltree's
/// own `text_pos_at` scans from the start: per joint, that would make reading quadratic).
struct Lines(Vec<usize>);

impl Lines {
    fn new(text: &str) -> Self {
        let mut starts = vec![0];
        starts.extend(
            text.bytes()
                .enumerate()
                .filter(|&(_, b)| b == b'\n')
                .map(|(i, _)| i + 1),
        );
        Self(starts)
    }

    /// The 1-based line of byte offset `at`.
    fn of(&self, at: usize) -> u32 {
        u32::try_from(self.0.partition_point(|&s| s <= at)).unwrap_or(u32::MAX)
    }
}

/// A number as urdfdom takes it (`strtod` in the C locale): finite; `nan`, `inf` and
/// overflowing values are not numbers.
fn number(s: &str) -> Option<f64> {
    s.trim().parse::<f64>().ok().filter(|v| v.is_finite())
}

/// Three numbers separated by white space.
fn vec3(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split_whitespace().collect();
    let mut v = [0.0; 3];
    if parts.len() != 3 {
        return Err(format!(
            "'{}' has {} numbers where 3 are expected",
            clip(s),
            parts.len()
        ));
    }
    for (k, p) in parts.iter().enumerate() {
        v[k] = number(p).ok_or_else(|| format!("'{}' is not a number", clip(p)))?;
    }
    Ok(v)
}

/// A value as messages quote it: at most 40 characters.
fn clip(s: &str) -> String {
    let s = s.trim();
    match s.char_indices().nth(40) {
        Some((i, _)) => format!("{}…", &s[..i].escape_debug()),
        None => s.escape_debug().to_string(),
    }
}

/// The first child element of `n` named `tag`.
fn child<'a, 'i>(n: Node<'a, 'i>, tag: &str) -> Option<Node<'a, 'i>> {
    n.children()
        .find(|c| c.is_element() && c.tag_name().name() == tag)
}

fn children<'a, 'i: 'a>(n: Node<'a, 'i>, tag: &'a str) -> impl Iterator<Item = Node<'a, 'i>> {
    n.children()
        .filter(move |c| c.is_element() && c.tag_name().name() == tag)
}

/// An `<origin>` element's pose (identity without one).
fn pose(origin: Option<Node>) -> Result<Pose, String> {
    let mut p = Pose::default();
    if let Some(o) = origin {
        if let Some(s) = o.attribute("xyz") {
            p.xyz = vec3(s).map_err(|e| format!("<origin xyz>: {e}"))?;
        }
        if let Some(s) = o.attribute("rpy") {
            p.rpy = vec3(s).map_err(|e| format!("<origin rpy>: {e}"))?;
        }
    }
    Ok(p)
}

/// Reads the robot of `doc` (its root element is `<robot>`). Refusals are one line; what is
/// dropped goes to `warnings`.
pub(super) fn read(doc: &Document, warnings: &mut Warnings) -> Result<Robot, String> {
    let lines = &Lines::new(doc.input_text());
    let root = doc.root_element();
    let name = root
        .attribute("name")
        .ok_or("the <robot> element has no name")?;
    if let Some(v) = root.attribute("version") {
        let ok = v
            .split_once('.')
            .is_some_and(|(a, b)| a.trim().parse() == Ok(1u32) && b.trim().parse() == Ok(0u32));
        if !ok {
            return Err(format!(
                "<robot version=\"{}\">: only URDF version 1.0 is read",
                clip(v)
            ));
        }
    }
    let mut robot = Robot {
        name: name.to_string(),
        ..Robot::default()
    };
    let mut material_names = HashMap::new();
    for m in children(root, "material") {
        let place = format!("material (line {})", line(lines, m));
        let material = material(m, &place, warnings);
        if material_names.insert(material.name.clone(), ()).is_some() {
            return Err(format!(
                "material {} (line {}): two materials have this name",
                q(&material.name),
                line(lines, m)
            ));
        }
        robot.materials.push(material);
    }
    for l in children(root, "link") {
        robot.links.push(link(lines, l, warnings));
    }
    for j in children(root, "joint") {
        robot.joints.push(joint(lines, j, warnings)?);
    }
    Ok(robot)
}

/// A `<material>`: its name and colour (a malformed colour dropped with a warning).
fn material(m: Node, place: &str, warnings: &mut Warnings) -> Material {
    let mut out = Material {
        name: m.attribute("name").unwrap_or_default().to_string(),
        color: None,
    };
    if let Some(rgba) = child(m, "color").and_then(|c| c.attribute("rgba")) {
        let parts: Vec<Option<f64>> = rgba.split_whitespace().map(number).collect();
        let ok = parts.len() == 4
            && parts
                .iter()
                .all(|p| p.is_some_and(|v| (0.0..=1.0).contains(&v)));
        if ok {
            let mut c = [0.0; 4];
            for (k, p) in parts.into_iter().enumerate() {
                c[k] = p.unwrap_or_default();
            }
            out.color = Some(c);
        } else {
            warnings.add(
                format!(
                    "material {}: its colour '{}' is not 4 numbers in [0, 1]; ignored",
                    q(&out.name),
                    clip(rgba)
                ),
                place.to_string(),
            );
        }
    }
    out
}

/// A `<link>`: its visuals, collisions and inertial, each one that urdfdom cannot read dropped
/// with a warning.
fn link(lines: &Lines, l: Node, warnings: &mut Warnings) -> Link {
    let name = l.attribute("name").unwrap_or_default().to_string();
    let at = |n: Node| format!("link {} (line {})", q(&name), line(lines, n));
    let mut out = Link {
        name: name.clone(),
        ..Link::default()
    };
    if let Some(i) = child(l, "inertial") {
        match inertial(i) {
            Ok(v) => out.inertial = Some(v),
            Err(e) => warnings.add(format!("<inertial>: {e}; ignored"), at(i)),
        }
    }
    for v in children(l, "visual") {
        match shape(v) {
            Ok((origin, geometry)) => {
                let material = match child(v, "material") {
                    Some(m) if m.attribute("name").is_none() => {
                        warnings.add(
                            "a visual's <material> has no name; the visual is dropped".into(),
                            at(v),
                        );
                        continue;
                    }
                    Some(m) => Some(material(m, &at(m), warnings)),
                    None => None,
                };
                out.visual.push(Visual {
                    origin,
                    geometry,
                    material,
                });
            }
            Err(e) => warnings.add(format!("<visual>: {e}; the visual is dropped"), at(v)),
        }
    }
    for c in children(l, "collision") {
        match shape(c) {
            Ok((origin, geometry)) => out.collision.push(Collision { origin, geometry }),
            Err(e) => warnings.add(format!("<collision>: {e}; the shape is dropped"), at(c)),
        }
    }
    out
}

fn inertial(i: Node) -> Result<Inertial, String> {
    let origin = pose(child(i, "origin"))?;
    let mass = child(i, "mass")
        .ok_or("no <mass>")?
        .attribute("value")
        .ok_or("<mass> has no value")?;
    let mass = number(mass).ok_or_else(|| format!("mass '{}' is not a number", clip(mass)))?;
    let inertia = child(i, "inertia").ok_or("no <inertia>")?;
    let mut m = [0.0; 6];
    for (k, a) in ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]
        .iter()
        .enumerate()
    {
        let s = inertia
            .attribute(*a)
            .ok_or_else(|| format!("<inertia> has no {a}"))?;
        m[k] = number(s).ok_or_else(|| format!("<inertia {a}> '{}' is not a number", clip(s)))?;
    }
    Ok(Inertial {
        origin,
        mass,
        inertia: m,
    })
}

/// A `<visual>`'s or `<collision>`'s origin and geometry.
fn shape(n: Node) -> Result<(Pose, Geometry), String> {
    let origin = pose(child(n, "origin"))?;
    let g = child(n, "geometry").ok_or("it has no <geometry>")?;
    let s = g
        .children()
        .find(Node::is_element)
        .ok_or("its <geometry> is empty")?;
    let num = |a: &str| -> Result<f64, String> {
        let v = s
            .attribute(a)
            .ok_or_else(|| format!("<{}> has no {a}", s.tag_name().name()))?;
        number(v).ok_or_else(|| {
            format!(
                "<{} {a}> '{}' is not a number",
                s.tag_name().name(),
                clip(v)
            )
        })
    };
    let geometry = match s.tag_name().name() {
        "box" => Geometry::Box {
            size: vec3(s.attribute("size").ok_or("<box> has no size")?)
                .map_err(|e| format!("<box size>: {e}"))?,
        },
        "cylinder" => Geometry::Cylinder {
            radius: num("radius")?,
            length: num("length")?,
        },
        "sphere" => Geometry::Sphere {
            radius: num("radius")?,
        },
        "capsule" => Geometry::Capsule {
            radius: num("radius")?,
            length: num("length")?,
        },
        "mesh" => Geometry::Mesh {
            filename: s
                .attribute("filename")
                .ok_or("<mesh> has no filename")?
                .to_string(),
            scale: s
                .attribute("scale")
                .map(|v| vec3(v).map_err(|e| format!("<mesh scale>: {e}")))
                .transpose()?,
        },
        other => return Err(format!("unknown geometry <{}>", clip(other))),
    };
    Ok((origin, geometry))
}

/// A `<joint>`; refused (with its name and line) where urdfdom refuses it.
fn joint(lines: &Lines, j: Node, warnings: &mut Warnings) -> Result<Joint, String> {
    let line = line(lines, j);
    let name = j
        .attribute("name")
        .ok_or_else(|| format!("a <joint> (line {line}) has no name"))?;
    let jn = format!("joint {} (line {line})", q(name));
    let err = |m: String| format!("{jn}: {m}");
    let origin = pose(child(j, "origin")).map_err(err)?;
    let link_of = |tag: &str| {
        child(j, tag)
            .and_then(|p| p.attribute("link"))
            .map(str::to_string)
            .filter(|s| !s.is_empty())
            .ok_or_else(|| err(format!("it has no <{tag} link=…>")))
    };
    let type_attr = j
        .attribute("type")
        .ok_or_else(|| err("it has no type".into()))?;
    let joint_type = joint_type(type_attr).map_err(err)?;
    let mut axis = [1.0, 0.0, 0.0];
    if !matches!(joint_type, JointType::Fixed | JointType::Floating) {
        if let Some(s) = child(j, "axis").and_then(|a| a.attribute("xyz")) {
            axis = vec3(s).map_err(|e| err(format!("<axis xyz>: {e}")))?;
        }
    }
    if children(j, "axis").nth(1).is_some() {
        warnings.add("two <axis> elements; the first is used".into(), jn.clone());
    }
    let limit = match child(j, "limit") {
        Some(l) => limit(l).map_err(|e| err(format!("<limit>: {e}")))?,
        None if matches!(joint_type, JointType::Revolute | JointType::Prismatic) => {
            return Err(err(format!(
                "a {type_attr} joint needs a <limit lower upper effort velocity>"
            )))
        }
        None => Limit::default(),
    };
    let mut limit = limit;
    if matches!(joint_type, JointType::Revolute | JointType::Prismatic) && limit.lower > limit.upper
    {
        warnings.add(
            format!(
                "its limits have lower {} > upper {}; read as [{}, {}]",
                short(limit.lower),
                short(limit.upper),
                short(limit.upper),
                short(limit.lower)
            ),
            jn.clone(),
        );
        std::mem::swap(&mut limit.lower, &mut limit.upper);
    }
    joint_extras(j).map_err(err)?;
    let mimic = child(j, "mimic").map(mimic).transpose().map_err(err)?;
    Ok(Joint {
        name: name.to_string(),
        joint_type,
        parent: link_of("parent")?,
        child: link_of("child")?,
        origin,
        axis,
        limit,
        mimic,
        line,
    })
}

/// A `<joint type>`'s kind; URDF's six (`spherical` is refused: it is not part of URDF).
fn joint_type(type_attr: &str) -> Result<JointType, String> {
    Ok(match type_attr {
        "revolute" => JointType::Revolute,
        "continuous" => JointType::Continuous,
        "prismatic" => JointType::Prismatic,
        "fixed" => JointType::Fixed,
        "floating" => JointType::Floating,
        "planar" => JointType::Planar,
        "spherical" => {
            return Err("spherical joints are not part of URDF and are not supported".into())
        }
        other => {
            return Err(format!(
                "unknown joint type '{}' (URDF has revolute, continuous, prismatic, fixed, \
                 floating and planar)",
                clip(other)
            ))
        }
    })
}

/// A joint's `<safety_controller>`, `<calibration>` and `<dynamics>`: not used, but refused
/// where urdfdom refuses them (a required attribute missing, a value that is no number).
fn joint_extras(j: Node) -> Result<(), String> {
    for (tag, attrs, needed) in [
        (
            "safety_controller",
            &[
                "soft_lower_limit",
                "soft_upper_limit",
                "k_position",
                "k_velocity",
            ][..],
            &["k_velocity"][..],
        ),
        ("calibration", &["rising", "falling"][..], &[][..]),
        ("dynamics", &["damping", "friction"][..], &[][..]),
    ] {
        if let Some(e) = child(j, tag) {
            for a in needed {
                if e.attribute(*a).is_none() {
                    return Err(format!("<{tag}> has no {a}"));
                }
            }
            if tag == "dynamics" && attrs.iter().all(|a| e.attribute(*a).is_none()) {
                return Err("<dynamics> has neither damping nor friction".into());
            }
            for a in attrs {
                if let Some(v) = e.attribute(*a) {
                    if number(v).is_none() {
                        return Err(format!("<{tag} {a}> '{}' is not a number", clip(v)));
                    }
                }
            }
        }
    }
    Ok(())
}

/// A `<mimic joint multiplier offset>` (multiplier 1 and offset 0 by default).
fn mimic(m: Node) -> Result<Mimic, String> {
    let leader = m
        .attribute("joint")
        .ok_or_else(|| "<mimic> names no joint".to_string())?;
    let coef = |a: &str, default: f64| match m.attribute(a) {
        None => Ok(default),
        Some(v) => number(v).ok_or_else(|| format!("<mimic {a}> '{}' is not a number", clip(v))),
    };
    Ok(Mimic {
        joint: leader.to_string(),
        multiplier: coef("multiplier", 1.0)?,
        offset: coef("offset", 0.0)?,
    })
}

/// A `<limit>`: effort and velocity required, lower and upper 0 by default.
fn limit(l: Node) -> Result<Limit, String> {
    let get = |a: &str, default: Option<f64>| -> Result<f64, String> {
        match (l.attribute(a), default) {
            (Some(v), _) => number(v).ok_or_else(|| format!("{a} '{}' is not a number", clip(v))),
            (None, Some(d)) => Ok(d),
            (None, None) => Err(format!("it has no {a}")),
        }
    };
    Ok(Limit {
        lower: get("lower", Some(0.0))?,
        upper: get("upper", Some(0.0))?,
        effort: get("effort", None)?,
        velocity: get("velocity", None)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(body: &str) -> Result<(Robot, Vec<String>), String> {
        let text = format!("<robot name=\"r\">\n{body}\n</robot>");
        let doc = Document::parse(&text).unwrap();
        let mut w = Warnings::default();
        let r = read(&doc, &mut w)?;
        Ok((r, w.lines()))
    }

    const L: &str = r#"<limit lower="-1" upper="1" effort="1" velocity="1"/>"#;

    fn joint_with(inner: &str) -> String {
        format!(
            r#"<link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/><child link="b"/>{inner}</joint>"#
        )
    }

    #[test]
    fn what_urdfdom_refuses_is_refused_naming_the_joint_and_line() {
        for (inner, want) in [
            (
                format!(r#"<origin xyz="1 2 3 4"/>{L}"#),
                "joint 'j' (line 2): <origin xyz>: '1 2 3 4' has 4 numbers where 3 are expected",
            ),
            (format!(r#"<origin rpy="0 0"/>{L}"#), "has 2 numbers"),
            (
                format!(r#"<axis xyz="0 0 nan"/>{L}"#),
                "'nan' is not a number",
            ),
            (
                format!(r#"<axis xyz="0 0 1e999"/>{L}"#),
                "'1e999' is not a number",
            ),
            (String::new(), "needs a <limit"),
            (
                r#"<limit lower="0" upper="1" velocity="1"/>"#.into(),
                "<limit>: it has no effort",
            ),
            (
                r#"<limit lower="zero" upper="1" effort="1" velocity="1"/>"#.into(),
                "lower 'zero' is not a number",
            ),
            (format!(r#"{L}<mimic/>"#), "<mimic> names no joint"),
            (
                format!(r#"{L}<safety_controller k_position="1"/>"#),
                "no k_velocity",
            ),
            (format!(r#"{L}<dynamics/>"#), "neither damping nor friction"),
        ] {
            let e = robot(&joint_with(&inner)).unwrap_err();
            assert!(e.contains(want), "{inner}\n -> {e}\n should contain {want}");
            assert!(!e.contains('\n'));
        }
        let e = robot(r#"<link name="a"/><joint name="j" type="ball"/>"#).unwrap_err();
        assert!(e.contains("unknown joint type 'ball'"), "{e}");
        let e = robot(r#"<joint type="fixed"/>"#).unwrap_err();
        assert!(e.contains("a <joint> (line 2) has no name"), "{e}");
        let e = robot(r#"<joint name="j" type="fixed"><parent link="a"/></joint>"#).unwrap_err();
        assert!(e.contains("it has no <child link"), "{e}");
        let e = robot(r#"<material name="m"/><material name="m"/>"#).unwrap_err();
        assert!(e.contains("two materials"), "{e}");
    }

    #[test]
    fn what_urdfdom_drops_is_dropped_with_one_warning_per_kind() {
        let body = r#"<material name="t"><color rgba="1 0 0 1"/><texture/></material>
            <material name="bad"><color rgba="1 0 0"/></material>
            <link name="a">
              <inertial><origin xyz="0 0"/><mass value="1"/></inertial>
              <visual><geometry><plane normal="0 0 1"/></geometry></visual>
              <visual><geometry><plane normal="0 0 1"/></geometry></visual>
              <visual><geometry><box size="1 1 1 1"/></geometry></visual>
              <visual><origin xyz="0 0 1"/></visual>
              <visual><geometry><sphere radius="0.5"/></geometry><material name="t"/></visual>
              <collision><geometry><mesh filename="m.stl" scale="1 1 1 1"/></geometry></collision>
              <collision><geometry><cylinder radius="1" length="2"/></geometry></collision>
            </link><link name="b"/>
            <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><axis xyz="1 0 0"/>
            <limit lower="1" upper="-1" effort="1" velocity="1"/></joint>"#;
        let (r, w) = robot(body).unwrap();
        assert_eq!(r.links[0].visual.len(), 1);
        assert_eq!(
            r.links[0].visual[0].geometry,
            Geometry::Sphere { radius: 0.5 }
        );
        assert_eq!(r.links[0].collision.len(), 1);
        assert!(r.links[0].inertial.is_none());
        assert_eq!(r.materials[0].color, Some([1.0, 0.0, 0.0, 1.0]));
        assert_eq!(r.materials[1].color, None);
        let j = &r.joints[0];
        assert_eq!(j.axis, [0.0, 0.0, 1.0]);
        assert_eq!((j.limit.lower, j.limit.upper), (-1.0, 1.0));
        let all = w.join("\n");
        for want in [
            "unknown geometry <plane>; the visual is dropped (and 1 more like it)",
            "'1 1 1 1' has 4 numbers",
            "it has no <geometry>",
            "<inertial>",
            "<mesh scale>",
            "two <axis> elements; the first is used",
            "lower 1 > upper -1; read as [-1, 1]",
            "colour '1 0 0' is not 4 numbers",
        ] {
            assert!(all.contains(want), "{all}\n should contain {want}");
        }
        assert!(w.iter().all(|l| l.contains("(line ")), "{all}");
    }

    #[test]
    fn defaults_follow_urdfdom() {
        let (r, _) = robot(&joint_with(r#"<limit effort="1" velocity="2"/>"#)).unwrap();
        let j = &r.joints[0];
        assert_eq!(j.axis, [1.0, 0.0, 0.0]);
        assert_eq!(
            j.limit,
            Limit {
                lower: 0.0,
                upper: 0.0,
                effort: 1.0,
                velocity: 2.0
            }
        );
        assert_eq!(j.origin, Pose::default());
        let e = robot_version("2.0");
        assert!(e.is_err());
        assert!(robot_version("1.0").is_ok());
    }

    fn robot_version(v: &str) -> Result<Robot, String> {
        let text = format!("<robot name=\"r\" version=\"{v}\"><link name=\"a\"/></robot>");
        let doc = Document::parse(&text).unwrap();
        read(&doc, &mut Warnings::default())
    }
}
