//! Reading a URDF's XML (see [`super::model`] for what is read, refused and dropped) and
//! checking that its links and joints make one tree.

use std::collections::{HashMap, HashSet};

use super::model::{self, JointType, Robot};
use crate::io::numbers::short_all;

/// The robot's kinematic tree, checked: one root link, every other link the child of exactly one
/// joint, no cycles.
#[derive(Debug)]
pub(super) struct Tree {
    pub robot: Robot,
    /// Index into `robot.links` of the root link.
    pub root: usize,
    /// Link name → index into `robot.links`.
    pub link_index: HashMap<String, usize>,
    /// Per link, the joints (indices into `robot.joints`) it is the parent of, in file order.
    pub child_joints: Vec<Vec<usize>>,
    /// Per joint, for a mimic follower, the joint that drives it at the end of its chain of
    /// mimics and the composed coupling `(driver, multiplier, offset)`: value = multiplier ·
    /// driver + offset.
    pub drivers: Vec<Option<Coupling>>,
    /// What was dropped or read leniently, one line per kind.
    pub warnings: Vec<String>,
}

/// A mimic coupling: (driving joint, multiplier, offset).
pub(super) type Coupling = (usize, f64, f64);

/// Whether `name` marks a xacro file (`.xacro`).
pub(super) fn is_xacro_name(name: &str) -> bool {
    name.to_ascii_lowercase().ends_with(".xacro")
}

/// The message for a xacro file.
pub(super) const XACRO: &str =
    "is a xacro file, not URDF: expand it with xacro first (xacro FILE > robot.urdf)";

/// Whether a parsed document uses xacro: an element in the xacro namespace, or prefixed
/// `xacro:` (a `xmlns:xacro` declaration alone is not enough: many expanded URDFs keep it, and
/// commented-out xacro is not xacro).
fn uses_xacro(doc: &roxmltree::Document) -> bool {
    doc.descendants().any(|n| {
        n.is_element()
            && n.tag_name()
                .namespace()
                .is_some_and(|ns| ns.contains("xacro") || n.lookup_prefix(ns) == Some("xacro"))
    })
}

/// Parses and checks a URDF's text; errors are one line naming the link or joint at fault.
pub(super) fn parse(text: &str) -> Result<Tree, String> {
    let mut scratch = String::new();
    let mut warnings = Vec::new();
    let doc = crate::io::xml::document(text, &mut scratch, &mut warnings).map_err(|m| {
        if m.contains("'xacro'") {
            XACRO.to_string()
        } else if m.contains("nested more than") {
            m
        } else {
            format!("malformed XML: {m}")
        }
    })?;
    if uses_xacro(&doc) {
        return Err(XACRO.into());
    }
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(format!(
            "the top element is <{}>, not <robot>: this is not a URDF",
            root.tag_name().name().escape_debug()
        ));
    }
    let mut dropped = model::Warnings::default();
    let robot = model::read(&doc, &mut dropped)?;
    warnings.extend(dropped.lines());
    let mut tree = check(robot)?;
    tree.warnings.splice(0..0, warnings);
    Ok(tree)
}

fn q(name: &str) -> String {
    format!("'{}'", name.escape_debug())
}

fn check(robot: Robot) -> Result<Tree, String> {
    if robot.links.is_empty() {
        return Err("the robot has no links".into());
    }
    let link_index = index_links(&robot)?;
    let (parent_of, child_joints) = connect_joints(&robot, &link_index)?;
    let root = find_root(&robot, &parent_of, &child_joints)?;
    check_reached(&robot, root, &link_index, &parent_of, &child_joints)?;
    let mut warnings = Vec::new();
    let drivers = mimic_drivers(&robot, &mut warnings)?;
    Ok(Tree {
        robot,
        root,
        link_index,
        child_joints,
        drivers,
        warnings,
    })
}

/// Link name → index into `robot.links`; refuses two links of one name.
fn index_links(robot: &Robot) -> Result<HashMap<String, usize>, String> {
    let mut link_index = HashMap::new();
    for (i, l) in robot.links.iter().enumerate() {
        if link_index.insert(l.name.clone(), i).is_some() {
            return Err(format!("link {}: two links have this name", q(&l.name)));
        }
    }
    Ok(link_index)
}

/// Per link, the joint it is the child of (`None` for a root).
type ParentOf = Vec<Option<usize>>;

/// Per link, the joint it is the child of, and the joints it is the parent of (in file order);
/// checks each joint in turn: a unique name, existing links, one parent per link, its numbers.
fn connect_joints(
    robot: &Robot,
    link_index: &HashMap<String, usize>,
) -> Result<(ParentOf, Vec<Vec<usize>>), String> {
    let mut joint_names = HashSet::new();
    let mut parent_of: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut child_joints = vec![Vec::new(); robot.links.len()];
    for (k, j) in robot.joints.iter().enumerate() {
        let jn = q(&j.name);
        if !joint_names.insert(j.name.as_str()) {
            return Err(format!("joint {jn}: two joints have this name"));
        }
        let find = |link: &str, role: &str| {
            link_index
                .get(link)
                .copied()
                .ok_or_else(|| format!("joint {jn}: its {role} link {} does not exist", q(link)))
        };
        let p = find(&j.parent, "parent")?;
        let c = find(&j.child, "child")?;
        if p == c {
            return Err(format!(
                "joint {jn}: link {} is its own parent",
                q(&j.child)
            ));
        }
        if let Some(other) = parent_of[c] {
            return Err(format!(
                "link {} has two parents: joints {} and {jn}",
                q(&j.child),
                q(&robot.joints[other].name)
            ));
        }
        parent_of[c] = Some(k);
        child_joints[p].push(k);
        check_numbers(j)?;
    }
    Ok((parent_of, child_joints))
}

/// The one link with no parent; refuses none (a cycle), a link no joint names, or several roots.
fn find_root(
    robot: &Robot,
    parent_of: &[Option<usize>],
    child_joints: &[Vec<usize>],
) -> Result<usize, String> {
    let roots: Vec<usize> = (0..robot.links.len())
        .filter(|&i| parent_of[i].is_none())
        .collect();
    if roots.is_empty() {
        return Err(format!(
            "the joints make a cycle (every link has a parent; link {} is on it)",
            q(&robot.links[0].name)
        ));
    }
    if roots.len() > 1 {
        if let Some(&lonely) = roots.iter().find(|&&r| child_joints[r].is_empty()) {
            return Err(format!(
                "link {} is not connected: no joint names it",
                q(&robot.links[lonely].name)
            ));
        }
        let names: Vec<String> = roots.iter().map(|&r| q(&robot.links[r].name)).collect();
        return Err(format!(
            "several root links ({}): a URDF has one root",
            names.join(", ")
        ));
    }
    Ok(roots[0])
}

/// Refuses a link that `root` does not reach: with one parent per link and one root, such a link
/// lies on a cycle.
fn check_reached(
    robot: &Robot,
    root: usize,
    link_index: &HashMap<String, usize>,
    parent_of: &[Option<usize>],
    child_joints: &[Vec<usize>],
) -> Result<(), String> {
    let mut reached = vec![false; robot.links.len()];
    let mut stack = vec![root];
    while let Some(l) = stack.pop() {
        reached[l] = true;
        for &k in &child_joints[l] {
            stack.push(link_index[&robot.joints[k].child]);
        }
    }
    if let Some(l) = (0..robot.links.len()).find(|&l| !reached[l]) {
        let via = parent_of[l].map_or(String::new(), |k| {
            format!(" (through joint {})", q(&robot.joints[k].name))
        });
        return Err(format!(
            "link {} lies on a cycle of joints{via}",
            q(&robot.links[l].name)
        ));
    }
    Ok(())
}

/// Per joint, the joint at the end of its chain of mimics and the composed coupling (see
/// [`Tree::drivers`]); refuses chains that loop. A mimic whose leader does not exist or does not
/// have one DOF couples nothing: the joint moves on its own, and `warnings` says so (urdfdom
/// reads such a file, and Pinocchio opens it). Linear in the number of joints: each chain is
/// walked once.
fn mimic_drivers(
    robot: &Robot,
    warnings: &mut Vec<String>,
) -> Result<Vec<Option<Coupling>>, String> {
    let index: HashMap<&str, usize> = robot
        .joints
        .iter()
        .enumerate()
        .map(|(k, j)| (j.name.as_str(), k))
        .collect();
    // the leader of each joint that mimics (a mimic on a joint that does not move is ignored,
    // as urdfdom does)
    let mut leader: Vec<Option<Coupling>> = vec![None; robot.joints.len()];
    let mut unled: Vec<String> = Vec::new();
    for (k, j) in robot.joints.iter().enumerate() {
        let Some(m) = j.mimic.as_ref().filter(|_| one_dof(j.joint_type)) else {
            continue;
        };
        let why = match index.get(m.joint.as_str()) {
            None => "which does not exist".to_string(),
            Some(&l) if !one_dof(robot.joints[l].joint_type) => format!(
                "a {} joint (a mimic leader must be revolute, continuous or prismatic)",
                type_name(robot.joints[l].joint_type)
            ),
            Some(&l) => {
                leader[k] = Some((l, m.multiplier, m.offset));
                continue;
            }
        };
        unled.push(format!(
            "joint {} (line {}): it mimics joint {}, {why}; it moves on its own",
            q(&j.name),
            j.line,
            q(&m.joint)
        ));
    }
    if let Some(first) = unled.first() {
        warnings.push(match unled.len() {
            1 => first.clone(),
            n => format!("{first} (and {} more like it)", n - 1),
        });
    }
    // 0: not seen, 1: on the chain being walked, 2: driver known
    let mut state = vec![0u8; robot.joints.len()];
    let mut drivers: Vec<Option<Coupling>> = vec![None; robot.joints.len()];
    for start in 0..robot.joints.len() {
        if state[start] != 0 || leader[start].is_none() {
            continue;
        }
        let mut chain = Vec::new();
        let mut at = start;
        while let Some((l, _, _)) = leader[at] {
            if state[at] == 2 {
                break;
            }
            if state[at] == 1 {
                return Err(format!(
                    "joint {}: its mimic joints form a loop (through {}); one must move freely",
                    q(&robot.joints[at].name),
                    q(&robot.joints[l].name)
                ));
            }
            state[at] = 1;
            chain.push(at);
            at = l;
        }
        // compose from the end of the chain back: x_j = k·x_leader + o
        for &k in chain.iter().rev() {
            let (l, m, o) = leader[k].expect("on a chain");
            drivers[k] = Some(match drivers[l] {
                Some((d, m2, o2)) => (d, m * m2, m * o2 + o),
                None => (l, m, o),
            });
            state[k] = 2;
        }
    }
    Ok(drivers)
}

fn check_numbers(j: &model::Joint) -> Result<(), String> {
    // the converted robot's nodes carry float32 transforms, as glTF does
    let limit = f64::from(f32::MAX);
    if j.origin.xyz.iter().any(|v| v.abs() > limit) {
        return Err(format!(
            "joint {} (line {}): its origin ({}) is out of range (each coordinate at most {} \
             in size)",
            q(&j.name),
            j.line,
            short_all(&j.origin.xyz, " "),
            crate::io::numbers::short(limit)
        ));
    }
    if matches!(
        j.joint_type,
        JointType::Revolute | JointType::Continuous | JointType::Prismatic | JointType::Planar
    ) {
        let a = j.axis;
        let big = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if big < 1e-12 {
            return Err(format!(
                "joint {} (line {}): its axis ({}) has zero length",
                q(&j.name),
                j.line,
                short_all(&a, " ")
            ));
        }
    }
    Ok(())
}

/// Whether a joint type has one DOF.
pub(super) fn one_dof(t: JointType) -> bool {
    matches!(
        t,
        JointType::Revolute | JointType::Continuous | JointType::Prismatic
    )
}

/// The URDF name of a joint type.
pub(super) fn type_name(t: JointType) -> &'static str {
    match t {
        JointType::Revolute => "revolute",
        JointType::Continuous => "continuous",
        JointType::Prismatic => "prismatic",
        JointType::Fixed => "fixed",
        JointType::Floating => "floating",
        JointType::Planar => "planar",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(body: &str) -> String {
        format!(r#"<?xml version="1.0"?><robot name="r">{body}</robot>"#)
    }

    fn err(body: &str) -> String {
        parse(&robot(body)).expect_err("should fail")
    }

    const J: &str = r#"<joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#;

    #[test]
    fn a_tree_parses() {
        let t = parse(&robot(&format!(r#"<link name="a"/><link name="b"/>{J}"#))).unwrap();
        assert_eq!(t.root, 0);
        assert_eq!(t.child_joints[0], vec![0]);
    }

    #[test]
    fn malformed_cases_name_the_link_or_joint() {
        let cases = [
            (
                r#"<link name="a"/><joint name="j1" type="fixed"><parent link="a"/><child link="zz"/></joint>"#.to_string(),
                "joint 'j1': its child link 'zz' does not exist",
            ),
            (
                format!(r#"<link name="a"/><link name="b"/><link name="c"/>{J}<joint name="j2" type="fixed"><parent link="c"/><child link="b"/></joint>"#),
                "link 'b' has two parents: joints 'j1' and 'j2'",
            ),
            (
                r#"<link name="a"/><link name="b"/>"#.to_string(),
                "link 'a' is not connected",
            ),
            (
                format!(r#"<link name="a"/><link name="b"/><link name="c"/><link name="d"/>{J}<joint name="j2" type="fixed"><parent link="c"/><child link="d"/></joint>"#),
                "several root links ('a', 'c')",
            ),
            (
                r#"<link name="a"/><link name="b"/><link name="c"/>
                <joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>
                <joint name="j2" type="fixed"><parent link="b"/><child link="a"/></joint>"#.to_string(),
                "cycle",
            ),
            (
                r#"<link name="a"/><link name="b"/><link name="c"/>
                <joint name="j2" type="fixed"><parent link="b"/><child link="c"/></joint>
                <joint name="j3" type="fixed"><parent link="c"/><child link="b"/></joint>"#.to_string(),
                "link 'b' lies on a cycle",
            ),
            (
                r#"<link name="a"/><link name="b"/><joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>"#.to_string(),
                "joint 'j1' (line 1): its axis (0 0 0) has zero",
            ),
            (
                r#"<link name="a"/><link name="b"/><joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="1e-320 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#.to_string(),
                "joint 'j1' (line 1): its axis (1e-320 0 0) has zero length",
            ),
            (
                r#"<link name="a"/><link name="a"/>"#.to_string(),
                "link 'a': two links have this name",
            ),
            (
                r#"<link name="a"/><link name="b"/><joint name="j1" type="fixed"><parent link="a"/><child link="b"/><origin xyz="0 1e300 0"/></joint>"#.to_string(),
                "joint 'j1' (line 1): its origin (0 1e300 0) is out of range",
            ),
            (r#"<link name="a">"#.to_string(), "malformed XML"),
        ];
        for (body, want) in cases {
            let e = err(&body);
            assert!(e.contains(want), "{body}\n -> {e}\n should contain {want}");
            assert!(!e.contains('\n'), "{e}");
        }
        assert!(parse("<gltf/>").unwrap_err().contains("not <robot>"));
    }

    /// A mimic whose leader is missing or does not move couples nothing: the joint moves on its
    /// own, and one warning says so.
    #[test]
    fn mimics_without_a_leader_are_free_with_a_warning() {
        let cases = [
            (
                r#"<link name="a"/><link name="b"/><joint name="j1" type="revolute"><parent link="a"/><child link="b"/><limit lower="0" upper="1" effort="1" velocity="1"/><mimic joint="nope"/></joint>"#,
                "joint 'j1' (line 1): it mimics joint 'nope', which does not exist; it moves on its own",
            ),
            (
                r#"<link name="a"/><link name="b"/><link name="c"/><joint name="f" type="fixed"><parent link="a"/><child link="b"/></joint><joint name="j1" type="revolute"><parent link="b"/><child link="c"/><limit lower="0" upper="1" effort="1" velocity="1"/><mimic joint="f"/></joint>"#,
                "joint 'j1' (line 1): it mimics joint 'f', a fixed joint",
            ),
        ];
        for (body, want) in cases {
            let t = parse(&robot(body)).expect("reads");
            assert!(t.drivers.iter().all(Option::is_none), "{body}");
            assert_eq!(t.warnings.len(), 1, "{:?}", t.warnings);
            assert!(t.warnings[0].contains(want), "{:?}", t.warnings);
        }
    }

    #[test]
    fn xacro_is_recognised() {
        assert!(is_xacro_name("r.urdf.xacro"));
        assert!(!is_xacro_name("r.urdf"));
        let x = |t: &str| parse(t).err().is_some_and(|e| e == XACRO);
        assert!(x(
            r#"<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r"><xacro:macro name="m"/><link name="a"/></robot>"#
        ));
        assert!(x("<robot name='r'><xacro:include filename='x'/></robot>"));
        // declared but unused, or only in a comment: a URDF
        assert!(!x(
            r#"<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r"><!-- <xacro:m/> --><link name="a"/></robot>"#
        ));
    }
}
