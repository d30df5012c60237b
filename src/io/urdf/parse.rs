//! Reading a URDF's XML (with `urdf-rs`) and checking that its links and joints make one tree.

use std::collections::{HashMap, HashSet};

use urdf_rs::{JointType, Robot};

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
}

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
    // roxmltree first: its errors say where (line and column) the XML is broken
    let doc = roxmltree::Document::parse(text).map_err(|e| {
        let m = e.to_string();
        if m.contains("'xacro'") {
            XACRO.to_string()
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
            root.tag_name().name()
        ));
    }
    let robot = urdf_rs::read_from_string(text)
        .map_err(|e| format!("not a valid URDF: {}", one_line(&e.to_string())))?;
    check(robot)
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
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
    check_mimics(&robot)?;
    Ok(Tree {
        robot,
        root,
        link_index,
        child_joints,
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
        let p = find(&j.parent.link, "parent")?;
        let c = find(&j.child.link, "child")?;
        if p == c {
            return Err(format!(
                "joint {jn}: link {} is its own parent",
                q(&j.child.link)
            ));
        }
        if let Some(other) = parent_of[c] {
            return Err(format!(
                "link {} has two parents: joints {} and {jn}",
                q(&j.child.link),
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
            stack.push(link_index[&robot.joints[k].child.link]);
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

/// Checks that mimic leaders exist and have one DOF, that the couplings are finite, and that no
/// chain of mimics loops.
fn check_mimics(robot: &Robot) -> Result<(), String> {
    for j in &robot.joints {
        // a mimic on a joint that does not move is ignored (as urdfdom does)
        let Some(m) = j.mimic.as_ref().filter(|_| one_dof(&j.joint_type)) else {
            continue;
        };
        let Some(leader) = robot.joints.iter().find(|l| l.name == m.joint) else {
            return Err(format!(
                "joint {}: it mimics joint {}, which does not exist",
                q(&j.name),
                q(&m.joint)
            ));
        };
        if !one_dof(&leader.joint_type) {
            return Err(format!(
                "joint {}: it mimics joint {}, a {} joint (a mimic leader must be revolute, \
                 continuous or prismatic)",
                q(&j.name),
                q(&m.joint),
                type_name(&leader.joint_type)
            ));
        }
        for v in [m.multiplier, m.offset].into_iter().flatten() {
            if !v.is_finite() {
                return Err(format!(
                    "joint {}: mimic has a non-finite number",
                    q(&j.name)
                ));
            }
        }
        check_mimic_chain(robot, j, leader, &m.joint)?;
    }
    Ok(())
}

/// A leader that mimics another is followed to the joint that drives them all; a loop drives
/// nothing, and is refused.
fn check_mimic_chain(
    robot: &Robot,
    j: &urdf_rs::Joint,
    leader: &urdf_rs::Joint,
    leader_name: &str,
) -> Result<(), String> {
    let mut at = leader;
    let mut steps = 0;
    while let Some(next) = at
        .mimic
        .as_ref()
        .filter(|_| one_dof(&at.joint_type))
        .and_then(|m| robot.joints.iter().find(|l| l.name == m.joint))
    {
        steps += 1;
        if next.name == j.name || steps > robot.joints.len() {
            return Err(format!(
                "joint {}: its mimic joints form a loop (through {}); one must move freely",
                q(&j.name),
                q(leader_name)
            ));
        }
        at = next;
    }
    Ok(())
}

fn check_numbers(j: &urdf_rs::Joint) -> Result<(), String> {
    let jn = q(&j.name);
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !finite(&j.origin.xyz.0) || !finite(&j.origin.rpy.0) {
        return Err(format!("joint {jn}: its origin has a non-finite number"));
    }
    if matches!(
        j.joint_type,
        JointType::Revolute | JointType::Continuous | JointType::Prismatic | JointType::Planar
    ) {
        let a = j.axis.xyz.0;
        let len = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        if !finite(&a) || len <= 1e-12 || !len.is_finite() {
            return Err(format!(
                "joint {jn}: its axis ({} {} {}) has zero (or non-finite) length",
                a[0], a[1], a[2]
            ));
        }
    }
    if matches!(j.joint_type, JointType::Revolute | JointType::Prismatic) {
        let (lo, hi) = (j.limit.lower, j.limit.upper);
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return Err(format!(
                "joint {jn}: its limits [{lo}, {hi}] have lower > upper"
            ));
        }
    }
    if matches!(j.joint_type, JointType::Spherical) {
        return Err(format!(
            "joint {jn}: spherical joints are not part of URDF and are not supported"
        ));
    }
    Ok(())
}

/// Whether a joint type has one DOF.
pub(super) fn one_dof(t: &JointType) -> bool {
    matches!(
        t,
        JointType::Revolute | JointType::Continuous | JointType::Prismatic
    )
}

/// The URDF name of a joint type.
pub(super) fn type_name(t: &JointType) -> &'static str {
    match t {
        JointType::Revolute => "revolute",
        JointType::Continuous => "continuous",
        JointType::Prismatic => "prismatic",
        JointType::Fixed => "fixed",
        JointType::Floating => "floating",
        JointType::Planar => "planar",
        JointType::Spherical => "spherical",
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
                "joint 'j1': its axis (0 0 0) has zero",
            ),
            (
                r#"<link name="a"/><link name="b"/><joint name="j1" type="revolute"><parent link="a"/><child link="b"/><limit lower="1" upper="-1" effort="1" velocity="1"/></joint>"#.to_string(),
                "joint 'j1': its limits [1, -1]",
            ),
            (
                r#"<link name="a"/><link name="b"/><joint name="j1" type="revolute"><parent link="a"/><child link="b"/><limit lower="0" upper="1" effort="1" velocity="1"/><mimic joint="nope"/></joint>"#.to_string(),
                "joint 'j1': it mimics joint 'nope', which does not exist",
            ),
            (
                r#"<link name="a"/><link name="b"/><link name="c"/><joint name="f" type="fixed"><parent link="a"/><child link="b"/></joint><joint name="j1" type="revolute"><parent link="b"/><child link="c"/><limit lower="0" upper="1" effort="1" velocity="1"/><mimic joint="f"/></joint>"#.to_string(),
                "joint 'j1': it mimics joint 'f', a fixed joint",
            ),
            (
                r#"<link name="a"/><link name="a"/>"#.to_string(),
                "link 'a': two links have this name",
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
