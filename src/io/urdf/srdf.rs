//! The SRDF beside a URDF, for default goals.
//!
//! **Where**: in the URDF's folder or a sibling `srdf/` folder, the file with the URDF's stem
//! and the extension `.srdf`; else a `.srdf` there whose `<robot name>` is the URDF's robot name.
//!
//! **Goals**: every `<end_effector parent_link=…>` gives a goal on its parent link; every
//! `<group>` with a `<chain base_link tip_link>`, or a list of `<joint>`s (base: the first
//! joint's parent link, tip: the last one's child link) and at least two joints that move,
//! gives a goal on its tip — except the groups that are an end effector's own `group` (its
//! gripper). A goal's chain root is the topmost joint that moves on the way from the base (an
//! end effector's `parent_group`'s base, else the robot's root) to the effector.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::model::JointType;
use super::parse::Tree;
use crate::io::files::{self, FileRef};

/// An SRDF read.
#[derive(Debug)]
pub struct Srdf {
    pub file: FileRef,
    pub text: String,
}

/// The default goals an SRDF gives: (effector node, chain root node) pairs.
#[derive(Debug, Default)]
pub(super) struct Goals {
    pub goals: Vec<(String, String)>,
    pub warnings: Vec<String>,
}

/// The most `.srdf` files looked at for a matching robot name.
const MAX_CANDIDATES: usize = 64;

/// Finds and reads the SRDF of the URDF at `urdf` (robot `robot`): `Ok(None)` when there is
/// none, `Err` (a warning) when one was found but cannot be read.
pub fn find_and_read(urdf: &Path, robot: &str) -> Result<Option<Srdf>, String> {
    let dir = files::folder_of(urdf);
    let mut dirs = vec![dir.clone()];
    if let Some(parent) = dir.parent() {
        let p = if parent.as_os_str().is_empty() {
            Path::new("..").to_path_buf()
        } else {
            parent.to_path_buf()
        };
        dirs.push(p.join("srdf"));
    }
    dirs.push(dir.join("srdf"));
    let stem = urdf
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    for d in &dirs {
        let p = d.join(format!("{stem}.srdf"));
        if p.is_file() {
            return read(&p).map(Some);
        }
    }
    let mut candidates: Vec<PathBuf> = Vec::new();
    for d in &dirs {
        let Ok(entries) = std::fs::read_dir(d) else {
            continue;
        };
        candidates.extend(
            entries
                .take(4 * MAX_CANDIDATES)
                .filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| {
                    p.extension()
                        .is_some_and(|e| e.eq_ignore_ascii_case("srdf"))
                        && p.is_file()
                }),
        );
    }
    candidates.sort();
    for p in candidates.into_iter().take(MAX_CANDIDATES) {
        let Ok(s) = read(&p) else { continue };
        let name_matches = roxmltree::Document::parse(&s.text)
            .is_ok_and(|d| d.root_element().attribute("name") == Some(robot));
        if name_matches {
            return Ok(Some(s));
        }
    }
    Ok(None)
}

fn read(p: &Path) -> Result<Srdf, String> {
    let r = files::read(p, files::Kind::Xml).map_err(|e| format!("SRDF {e}; no goals from it"))?;
    let text = String::from_utf8(r.bytes)
        .map_err(|_| format!("SRDF {}: not UTF-8 text; no goals from it", p.display()))?;
    // every later parse of the text is roxmltree's, which does not recurse; the bound keeps
    // the walks over it shallow
    crate::io::xml::check_depth(text.as_bytes())
        .map_err(|e| format!("SRDF {}: {e}; no goals from it", p.display()))?;
    Ok(Srdf {
        file: r.file.described("the SRDF beside the URDF"),
        text,
    })
}

/// The default goals `srdf` gives on `tree`; `joint_nodes` and `link_nodes` map URDF joint and
/// link names to node names.
pub(super) fn goals(
    srdf: &Srdf,
    tree: &Tree,
    joint_nodes: &HashMap<String, String>,
    link_nodes: &HashMap<String, String>,
) -> Goals {
    let mut out = Goals::default();
    let shown = srdf.file.path.display().to_string();
    let doc = match roxmltree::Document::parse(&srdf.text) {
        Ok(d) => d,
        Err(e) => {
            out.warnings.push(format!(
                "SRDF {shown}: malformed XML ({e}); no goals from it"
            ));
            return out;
        }
    };
    let robot = &tree.robot;
    let walk = Walk::new(tree);
    for (base, tip, what) in wanted(&doc, &walk, &shown, &mut out.warnings) {
        let effector = link_nodes[&robot.links[tip].name].clone();
        if out.goals.iter().any(|(e, _)| *e == effector) {
            continue;
        }
        let Some(chain) = walk.path(base, tip) else {
            out.warnings.push(format!(
                "SRDF {shown}: {what}: its base is not above its tip; skipped"
            ));
            continue;
        };
        let is_ee = what.starts_with("end effector");
        if chain.is_empty() || (!is_ee && chain.len() < 2) {
            continue;
        }
        let top = *chain.last().expect("not empty");
        out.goals
            .push((effector, joint_nodes[&robot.joints[top].name].clone()));
    }
    out
}

/// The goals the SRDF `doc` asks for, as (base link, tip link, what asks), sorted by tip and
/// then by what asks: its end effectors (on their parent link), then its groups that are not an
/// end effector's gripper. An end effector that names no link is warned of (in `warnings`) and
/// skipped.
fn wanted(
    doc: &roxmltree::Document,
    walk: &Walk,
    shown: &str,
    warnings: &mut Vec<String>,
) -> Vec<(Option<usize>, usize, String)> {
    let tree = walk.tree;
    let root = doc.root_element();
    let groups: HashMap<&str, roxmltree::Node> = root
        .children()
        .filter(|n| n.has_tag_name("group"))
        .filter_map(|n| n.attribute("name").map(|a| (a, n)))
        .collect();
    let mut wanted: Vec<(Option<usize>, usize, String)> = Vec::new();
    let mut gripper_groups = Vec::new();
    for ee in root.children().filter(|n| n.has_tag_name("end_effector")) {
        let name = ee.attribute("name").unwrap_or("?");
        if let Some(g) = ee.attribute("group") {
            gripper_groups.push(g.to_string());
        }
        let Some(&tip) = ee
            .attribute("parent_link")
            .and_then(|l| tree.link_index.get(l))
        else {
            warnings.push(format!(
                "SRDF {shown}: end effector '{}' names no link of the robot; skipped",
                name.escape_debug()
            ));
            continue;
        };
        let base = ee
            .attribute("parent_group")
            .and_then(|g| groups.get(g))
            .and_then(|g| walk.span(g))
            .and_then(|(b, _)| b);
        wanted.push((base, tip, format!("end effector '{}'", name.escape_debug())));
    }
    for (name, g) in &groups {
        if gripper_groups.iter().any(|n| n == name) {
            continue;
        }
        if let Some((base, tip)) = walk.span(g) {
            wanted.push((base, tip, format!("group '{}'", name.escape_debug())));
        }
    }
    wanted.sort_by(|a, b| a.1.cmp(&b.1).then(a.2.cmp(&b.2)));
    wanted
}

/// Walks over `tree`: the joint above each link, the joints by name.
struct Walk<'a> {
    tree: &'a Tree,
    /// The joint above each link.
    parent_joint: Vec<Option<usize>>,
    joint_index: HashMap<&'a str, usize>,
}

impl<'a> Walk<'a> {
    fn new(tree: &'a Tree) -> Self {
        let robot = &tree.robot;
        let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
        for js in &tree.child_joints {
            for &k in js {
                parent_joint[tree.link_index[&robot.joints[k].child]] = Some(k);
            }
        }
        let joint_index: HashMap<&str, usize> = robot
            .joints
            .iter()
            .enumerate()
            .map(|(k, j)| (j.name.as_str(), k))
            .collect();
        Self {
            tree,
            parent_joint,
            joint_index,
        }
    }

    /// The moving joints from `base` (exclusive) down to `tip`, topmost last; `None` when `base`
    /// is not above `tip`.
    fn path(&self, base: Option<usize>, tip: usize) -> Option<Vec<usize>> {
        let robot = &self.tree.robot;
        let mut l = tip;
        let mut out = Vec::new();
        while Some(l) != base {
            let Some(k) = self.parent_joint[l] else {
                return base.is_none().then_some(out);
            };
            if robot.joints[k].joint_type != JointType::Fixed {
                out.push(k);
            }
            l = self.tree.link_index[&robot.joints[k].parent];
        }
        Some(out)
    }

    /// (base link, tip link) of a group: its `<chain>`, else its first joint's parent link and
    /// its last joint's child link.
    fn span(&self, g: &roxmltree::Node) -> Option<(Option<usize>, usize)> {
        let tree = self.tree;
        if let Some(c) = g.children().find(|c| c.has_tag_name("chain")) {
            let b = tree.link_index.get(c.attribute("base_link")?).copied();
            let t = *tree.link_index.get(c.attribute("tip_link")?)?;
            return Some((b, t));
        }
        let js: Vec<usize> = g
            .children()
            .filter(|c| c.has_tag_name("joint"))
            .filter_map(|c| self.joint_index.get(c.attribute("name")?).copied())
            .collect();
        let first = &tree.robot.joints[*js.first()?];
        let last = &tree.robot.joints[*js.last()?];
        Some((
            tree.link_index.get(&first.parent).copied(),
            tree.link_index[&last.child],
        ))
    }
}

/// The names of the SRDF states a robot opens in, in order of preference (MoveIt's usual names
/// for the pose a robot starts from).
const OPENING_STATES: [&str; 3] = ["default", "ready", "home"];

/// The joint values of the SRDF's opening state — its `<group_state>` named `default`, else
/// `ready`, else `home` — as (state name, [(URDF joint, value)]); `None` when there is none.
pub(super) fn opening_state(srdf_text: &str) -> Option<(String, Vec<(String, f64)>)> {
    let doc = roxmltree::Document::parse(srdf_text).ok()?;
    let states: Vec<roxmltree::Node<'_, '_>> = doc
        .root_element()
        .children()
        .filter(|n| n.has_tag_name("group_state"))
        .collect();
    let state = OPENING_STATES.iter().find_map(|want| {
        states.iter().find(|s| {
            s.attribute("name")
                .is_some_and(|n| n.eq_ignore_ascii_case(want))
        })
    })?;
    let values: Vec<(String, f64)> = state
        .children()
        .filter(|n| n.has_tag_name("joint"))
        .filter_map(|j| {
            let v: f64 = j.attribute("value")?.trim().parse().ok()?;
            let name = j.attribute("name")?.to_string();
            v.is_finite().then_some((name, v))
        })
        .collect();
    Some((
        state.attribute("name").unwrap_or_default().to_string(),
        values,
    ))
}

#[cfg(test)]
mod opening_tests {
    use super::*;

    #[test]
    fn the_default_state_is_preferred_then_ready_then_home() {
        let s = r#"<robot name="r"><group_state name="home" group="a"><joint name="j" value="1"/></group_state>
            <group_state name="Ready" group="a"><joint name="j" value="2"/><joint name="k" value="nan"/></group_state></robot>"#;
        assert_eq!(
            opening_state(s),
            Some(("Ready".to_string(), vec![("j".to_string(), 2.0)]))
        );
        assert_eq!(opening_state("<robot name=\"r\"/>"), None);
        assert_eq!(opening_state("<robot"), None);
    }
}
