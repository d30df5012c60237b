//! Characters: which joints are the hands, feet and head, the default goals a rig gets and the
//! chain each one moves, and the point a goal grabs on a bone.
//!
//! * **Roles** come from what the file says (a VRM humanoid's `leftHand`, …, in [`Hints`]),
//!   else from the names exporters use — VRM (`J_Bip_L_Hand`), Mixamo (`mixamorig:LeftHand`),
//!   Blender (`hand.L`, `Foot_R`), Unity and Unreal (`hand_l`), 3ds Max (`Bip01 L Foot`), Daz
//!   (`lHand`) — split into words (`left`/`l`, `right`/`r`; `hand`/`wrist`/`palm`,
//!   `foot`/`ankle`/`toe`, `head`; then `arm` and `leg` chains, whose deepest joint is the hand
//!   or foot), else from the shape of the tree: the ends of the body's branches, the deepest
//!   joint of each limb before the fingers.
//! * **The body**: bones outside it — small subtrees hanging from the skeleton's first branching
//!   joint beside the body, such as Blender's IK-control and pole-target bones, and any bone
//!   whose name says it is a control (`ik`, `pole`, `target`, `ctrl`) — are never chosen.
//! * **Chains**: a default goal moves the joints from its chain root down to its effector. The
//!   root is found by walking up from the effector and stopping below the first joint where
//!   another default goal's limb branches off (an arm stops at its clavicle or shoulder, below
//!   the chest; a leg at its hip, below the pelvis), then taking the topmost joint there that
//!   moves.
//! * **Grabbed points**: a joint with a child, or a fixed joint, is grabbed at its origin; a
//!   childless joint that turns (a bone whose far end the file does not mark as a joint) at its
//!   tip — from [`Hints::tips`] (`extras.ik.tip`, an end node, the skinned mesh), else the
//!   parent bone continued by its own length.

use glam::{DAffine3, DVec3};

use super::frame_rotation::{frame_rotation, frame_similar};
use crate::kinematics::{forward_kinematics, Rig};

/// What a default goal stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    HandLeft,
    HandRight,
    FootLeft,
    FootRight,
    Head,
    /// The end of any other chain (a tail, a tentacle, a robot's flange).
    Tip,
}

impl Role {
    /// The role's name as the CLI prints it: `hand_left`, …, `tip`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Role::HandLeft => "hand_left",
            Role::HandRight => "hand_right",
            Role::FootLeft => "foot_left",
            Role::FootRight => "foot_right",
            Role::Head => "head",
            Role::Tip => "tip",
        }
    }

    /// The same role on the other side, for paired roles.
    #[must_use]
    pub const fn opposite(self) -> Option<Role> {
        match self {
            Role::HandLeft => Some(Role::HandRight),
            Role::HandRight => Some(Role::HandLeft),
            Role::FootLeft => Some(Role::FootRight),
            Role::FootRight => Some(Role::FootLeft),
            Role::Head | Role::Tip => None,
        }
    }

    /// Whether this is a hand.
    #[must_use]
    pub const fn is_hand(self) -> bool {
        matches!(self, Role::HandLeft | Role::HandRight)
    }

    /// Whether this is a foot.
    #[must_use]
    pub const fn is_foot(self) -> bool {
        matches!(self, Role::FootLeft | Role::FootRight)
    }
}

/// The side of the body a name says a joint is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Left,
    Right,
}

/// What a file says about its joints beyond their kinds (filled by the loader).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Hints {
    /// Per joint (or empty): the far end of its bone in its own frame, where the file marks it
    /// (`extras.ik.tip`, an end node the rig leaves out) or the skinned mesh shows it.
    pub tips: Vec<Option<DVec3>>,
    /// Per joint (or empty): where a user would grab a childless joint whose rigid mesh lies
    /// away from its frame (a robot's head link framed at the torso), or the joint it alone
    /// hangs from, fixed: the mesh's far end seen from the frame, in the joint's frame.
    pub grabs: Vec<Option<DVec3>>,
    /// Per joint, when the file has skinned meshes: whether some vertex is weighted to it.
    pub deforms: Option<Vec<bool>>,
    /// Joints the file names by role (a VRM humanoid's bones).
    pub named: Vec<(Role, usize)>,
    /// The default goals the file lists, as (effector, chain root) joint pairs (a robot's SRDF
    /// end effectors and chains); when given, [`default_goals`] makes exactly these.
    pub goals: Option<Vec<(usize, usize)>>,
}

impl Hints {
    fn tip(&self, j: usize) -> Option<DVec3> {
        self.tips.get(j).copied().flatten()
    }

    fn deforms(&self, j: usize) -> Option<bool> {
        self.deforms.as_ref().and_then(|d| d.get(j).copied())
    }
}

/// A goal a rig gets by default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DefaultGoal {
    pub effector: usize,
    /// The grabbed point in the effector's frame ([`grab_point`]).
    pub point: DVec3,
    /// The topmost joint the goal moves.
    pub chain_root: usize,
    pub role: Role,
    /// Whether the goal starts switched on: every goal but a head's found by role, which waits
    /// off until switched on (held from the start, it would keep the spine from following a
    /// hand whose chain runs through it); the goals a file lists all start on.
    pub enabled: bool,
}

// ---------------------------------------------------------------------------------------------
// Names

/// A name's words, lower case: split at non-alphanumerics, at lower→upper case changes and at
/// letter↔digit changes (`mixamorig:LeftHand` → `mixamorig left hand`, `Palm2.L` → `palm 2 l`).
#[must_use]
pub fn words(name: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut prev: Option<char> = None;
    for c in name.chars() {
        if !c.is_alphanumeric() {
            if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
            prev = None;
            continue;
        }
        if let Some(p) = prev {
            let case_up = p.is_lowercase() && c.is_uppercase();
            let digit_edge = p.is_ascii_digit() != c.is_ascii_digit();
            if (case_up || digit_edge) && !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
        }
        cur.extend(c.to_lowercase());
        prev = Some(c);
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// The side a name says: a word `l`/`left`/`lft`, or `r`/`right`/`rgt`/`rt`.
#[must_use]
pub fn side(name: &str) -> Option<Side> {
    let w = words(name);
    let has = |set: &[&str]| w.iter().any(|x| set.contains(&x.as_str()));
    match (
        has(&["l", "left", "lft", "links"]),
        has(&["r", "right", "rgt", "rt", "rechts"]),
    ) {
        (true, false) => Some(Side::Left),
        (false, true) => Some(Side::Right),
        _ => None,
    }
}

/// The joint on the other side that pairs with `j` by name: the one named as
/// [`mirrored_name`] says, else the one joint whose name matches it once case, separators and
/// numbers are set aside; `None` when there is none (or several).
#[must_use]
pub fn mirror_joint(rig: &Rig, j: usize) -> Option<usize> {
    let name = mirrored_name(&rig.joint(j).name)?;
    if let Some(other) = rig.find(&name).filter(|&o| o != j) {
        return Some(other);
    }
    // the names differ in more than the side word: compare them without case, separators and
    // numbers (`b_LeftHand_011` ↔ `b_RightHand_08`), when exactly one joint matches
    let key = |n: &str| -> String {
        n.chars()
            .filter(|c| c.is_alphabetic())
            .flat_map(char::to_lowercase)
            .collect()
    };
    let want = key(&name);
    let mut matches = (0..rig.len()).filter(|&o| o != j && key(&rig.joint(o).name) == want);
    let first = matches.next()?;
    matches.next().is_none().then_some(first)
}

/// The name of the joint on the other side: the side word swapped, in the name's own spelling
/// (`hand.L` → `hand.R`, `LeftHand` → `RightHand`, `Bip01 L Foot` → `Bip01 R Foot`).
#[must_use]
pub fn mirrored_name(name: &str) -> Option<String> {
    // find the side word's span in the original spelling
    let chars: Vec<(usize, char)> = name.char_indices().collect();
    let mut spans: Vec<(usize, usize)> = Vec::new();
    let mut start = None;
    for (k, &(i, c)) in chars.iter().enumerate() {
        let prev = k.checked_sub(1).map(|p| chars[p].1);
        let boundary = match prev {
            None => true,
            Some(p) => {
                !p.is_alphanumeric()
                    || (p.is_lowercase() && c.is_uppercase())
                    || (p.is_ascii_digit() != c.is_ascii_digit())
            }
        };
        if !c.is_alphanumeric() {
            if let Some(s) = start.take() {
                spans.push((s, i));
            }
            continue;
        }
        if boundary {
            if let Some(s) = start.take() {
                spans.push((s, i));
            }
            start = Some(i);
        }
    }
    if let Some(s) = start {
        spans.push((s, name.len()));
    }
    let swap = |w: &str| -> Option<String> {
        let lower = w.to_lowercase();
        let other = match lower.as_str() {
            "l" => "r",
            "r" => "l",
            "left" => "right",
            "right" => "left",
            "lft" => "rgt",
            "rgt" => "lft",
            _ => return None,
        };
        // keep the case: all upper, capitalised, or lower
        Some(if w.chars().all(char::is_uppercase) {
            other.to_uppercase()
        } else if w.chars().next().is_some_and(char::is_uppercase) {
            let mut c = other.chars();
            c.next()
                .map(|f| f.to_uppercase().collect::<String>() + c.as_str())
                .unwrap_or_default()
        } else {
            other.to_string()
        })
    };
    let mut found = None;
    for &(a, b) in &spans {
        if let Some(o) = swap(&name[a..b]) {
            if found.is_some() {
                return None; // two side words: ambiguous
            }
            found = Some((a, b, o));
        }
    }
    let (a, b, o) = found?;
    Some(format!("{}{o}{}", &name[..a], &name[b..]))
}

const FINGER_WORDS: &[&str] = &[
    "thumb", "index", "middle", "ring", "pinky", "little", "finger", "fingers", "digit", "pinkie",
];
const CONTROL_WORDS: &[&str] = &[
    "ik",
    "pole",
    "target",
    "ctrl",
    "control",
    "controller",
    "mch",
    "handle",
    "goal",
    "locator",
];
const END_WORDS: &[&str] = &["end", "top", "nub", "tip", "null"];

/// What a name says a joint is, with a rank (lower is better) among joints of that part.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Part {
    Hand(u8),
    Foot(u8),
    Head,
    Arm,
    Leg,
}

fn part_of(name: &str) -> Option<Part> {
    let w = words(name);
    let has = |set: &[&str]| w.iter().any(|x| set.contains(&x.as_str()));
    if has(CONTROL_WORDS) || has(FINGER_WORDS) {
        return None;
    }
    if has(&["hand", "wrist"]) {
        return Some(Part::Hand(0));
    }
    if has(&["palm"]) {
        return Some(Part::Hand(1));
    }
    if has(&["foot", "ankle", "sole"]) {
        return Some(Part::Foot(0));
    }
    if has(&["toe", "toes", "toebase", "ball"]) {
        return Some(Part::Foot(1));
    }
    if has(&["head"]) && !has(END_WORDS) {
        return Some(Part::Head);
    }
    if has(&["arm", "forearm", "elbow", "upperarm", "lowerarm"]) {
        return Some(Part::Arm);
    }
    if has(&["leg", "knee", "shin", "calf", "thigh", "upleg", "lowerleg"]) {
        return Some(Part::Leg);
    }
    None
}

/// The role a joint's name gives it, if any (hands, feet and head; arm and leg chains say
/// nothing on their own).
#[must_use]
pub fn role_by_name(name: &str) -> Option<Role> {
    let side = side(name);
    match (part_of(name)?, side) {
        (Part::Hand(_), Some(Side::Left)) => Some(Role::HandLeft),
        (Part::Hand(_), Some(Side::Right)) => Some(Role::HandRight),
        (Part::Foot(_), Some(Side::Left)) => Some(Role::FootLeft),
        (Part::Foot(_), Some(Side::Right)) => Some(Role::FootRight),
        (Part::Head, None) => Some(Role::Head),
        _ => None,
    }
}

// ---------------------------------------------------------------------------------------------
// Shape

/// Joints in each subtree (the joint included).
fn subtree_sizes(rig: &Rig) -> Vec<usize> {
    let mut size = vec![1; rig.len()];
    for j in (0..rig.len()).rev() {
        if let Some(p) = rig.joint(j).parent {
            size[p] += size[j];
        }
    }
    size
}

/// Per joint: whether it belongs to the body (see the module docs).
fn body_mask(rig: &Rig, size: &[usize]) -> Vec<bool> {
    let n = rig.len();
    let mut body = vec![true; n];
    let cut = |root: usize, body: &mut Vec<bool>| {
        for (j, b) in body.iter_mut().enumerate().skip(root) {
            if rig.is_ancestor_or_self(root, j) {
                *b = false;
            }
        }
    };
    // control bones by name, anywhere
    for j in 0..n {
        let w = words(&rig.joint(j).name);
        if body[j] && w.iter().any(|x| CONTROL_WORDS.contains(&x.as_str())) {
            cut(j, &mut body);
        }
    }
    // small subtrees beside the body at the skeleton's first branching joint
    let Some(&top) = rig.roots().iter().max_by_key(|&&r| size[r]) else {
        return body;
    };
    let mut at = top;
    loop {
        let kids = rig.children(at);
        match kids.len() {
            0 => return body,
            1 => at = kids[0],
            _ => {
                let total: usize = kids.iter().map(|&c| size[c]).sum();
                let Some(&big) = kids.iter().max_by_key(|&&c| size[c]) else {
                    return body;
                };
                if size[big] * 5 >= total * 4 {
                    // whatever they carry: a foot mesh on a foot-control bone is no leg
                    for &c in kids {
                        if c != big && size[c] <= 2 {
                            cut(c, &mut body);
                        }
                    }
                }
                return body;
            }
        }
    }
}

/// The point a goal on joint `j` grabs, in the joint's frame: where its own mesh lies away from
/// its frame, the mesh's far end ([`Hints::grabs`]); else the origin for a
/// joint with a child or one that does not turn; else the bone's tip.
#[must_use]
pub fn grab_point(rig: &Rig, hints: &Hints, j: usize) -> DVec3 {
    if let Some(g) = hints
        .grabs
        .get(j)
        .copied()
        .flatten()
        .filter(|g| g.is_finite())
    {
        return g;
    }
    if !rig.children(j).is_empty() || !turns(rig, j) {
        return DVec3::ZERO;
    }
    if let Some(t) = hints.tip(j).filter(|t| t.is_finite()) {
        return t;
    }
    continued_bone(rig, j).unwrap_or(DVec3::ZERO)
}

/// The bone into joint `j` continued past it by its own length, in `j`'s frame: the joint's
/// rest offset from its parent (the first non-zero one going up), seen from the joint's own
/// frame (after its rest rotation and scale, before its motion). `None` at a root.
#[must_use]
pub fn continued_bone(rig: &Rig, j: usize) -> Option<DVec3> {
    let joint = rig.joint(j);
    let rs =
        glam::DMat3::from_quat(joint.rest.rotation) * glam::DMat3::from_diagonal(joint.rest.scale);
    let inv = rs.inverse();
    let mut at = Some(j);
    while let Some(k) = at {
        let t = rig.joint(k).rest.translation;
        if t.length() > 1e-9 && rig.joint(k).parent.is_some() {
            let local = inv * t;
            return local.is_finite().then_some(local);
        }
        at = rig.joint(k).parent;
    }
    None
}

/// Whether joint `j` turns (has rotational DOFs).
fn turns(rig: &Rig, j: usize) -> bool {
    use crate::kinematics::{JointKind, Motion};
    matches!(
        rig.joint(j).kind,
        JointKind::Revolute { .. }
            | JointKind::Ball { .. }
            | JointKind::Free
            | JointKind::Mimic {
                motion: Motion::Revolute,
                ..
            }
    )
}

/// The joint a chain for `effector` starts at, given the other goals' effectors `others`: walk
/// up and stop below the first joint where another one's limb branches off (the rig's root
/// when none does), then take the topmost joint from there down that moves. Where none does,
/// the chain goes on above that branch, up to the next joint where a further limb branches.
#[must_use]
pub fn chain_root(rig: &Rig, effector: usize, others: &[usize]) -> usize {
    let under = |a: usize| -> Vec<usize> {
        others
            .iter()
            .copied()
            .filter(|&o| o != effector && rig.is_ancestor_or_self(a, o))
            .collect()
    };
    let mut below = effector;
    let mut at = rig.joint(effector).parent;
    while let Some(a) = at {
        if !under(a).is_empty() {
            break;
        }
        below = a;
        at = rig.joint(a).parent;
    }
    let root = topmost_moving(rig, effector, below);
    if moves(rig, root) {
        return root;
    }
    // nothing moves below the branch (a head fixed to the torso): the chain takes the joints
    // above it, up to where a further limb branches off
    let Some(branch) = at else { return root };
    let shared = under(branch);
    let mut top = branch;
    let mut up = rig.joint(branch).parent;
    while let Some(a) = up {
        if under(a) != shared {
            break;
        }
        top = a;
        up = rig.joint(a).parent;
    }
    topmost_moving(rig, effector, top)
}

/// Whether joint `j` moves: it has DOFs, or it is a mimic follower (which moves with its
/// leader).
#[must_use]
pub fn moves(rig: &Rig, j: usize) -> bool {
    !rig.dof_range(j).is_empty() || rig.joint(j).kind.mimic().is_some()
}

/// The topmost joint that moves ([`moves`]) on the path from `top` down to `effector`
/// (`effector` itself when none moves).
#[must_use]
pub fn topmost_moving(rig: &Rig, effector: usize, top: usize) -> usize {
    let path = rig.path_to_root(effector);
    let from = path.iter().position(|&j| j == top).unwrap_or(0);
    path[from..]
        .iter()
        .copied()
        .find(|&j| moves(rig, j))
        .unwrap_or(effector)
}

/// The joints that move ([`moves`]: with DOFs, or mimic followers) that a goal on `effector` moves when its chain starts at `root` (`None`:
/// the whole body above it), the effector's end first.
#[must_use]
pub fn chain_movers(rig: &Rig, effector: usize, root: Option<usize>) -> Vec<usize> {
    let mut out = Vec::new();
    let mut at = Some(effector);
    while let Some(j) = at {
        if moves(rig, j) {
            out.push(j);
        }
        if Some(j) == root {
            break;
        }
        at = rig.joint(j).parent;
    }
    out
}

/// The chain root of a chain of `n` moving joints from `effector` up (as Blender's chain
/// length; clamped to the joints there are).
#[must_use]
pub fn root_for_length(rig: &Rig, effector: usize, n: usize) -> usize {
    let all = chain_movers(rig, effector, None);
    match all.get(n.max(1) - 1) {
        Some(&j) => j,
        None => all.last().copied().unwrap_or(effector),
    }
}

/// The depth of each joint (roots 0).
fn depths(rig: &Rig) -> Vec<usize> {
    let mut d = vec![0; rig.len()];
    for j in 0..rig.len() {
        if let Some(p) = rig.joint(j).parent {
            d[j] = d[p] + 1;
        }
    }
    d
}

/// The character's size: the diagonal of its joints' box at the rest pose.
fn height(world: &[DAffine3]) -> f64 {
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for w in world {
        lo = lo.min(w.translation);
        hi = hi.max(w.translation);
    }
    let h = (hi - lo).max_element();
    if h.is_finite() && h > 0.0 {
        h
    } else {
        1.0
    }
}

/// The ends of the body's limbs: for each leaf, the deepest joint before its fingers (a joint
/// whose three or more children are all short chains), else the leaf itself.
fn limb_ends(rig: &Rig, body: &[bool], size: &[usize]) -> Vec<usize> {
    let mut ends = Vec::new();
    for l in rig.leaves() {
        if !body[l] {
            continue;
        }
        let mut end = l;
        let mut at = rig.joint(l).parent;
        for _ in 0..4 {
            let Some(a) = at else { break };
            let kids = rig.children(a);
            if kids.len() >= 3 && kids.iter().all(|&c| size[c] <= 4) {
                end = a;
                break;
            }
            at = rig.joint(a).parent;
        }
        if !ends.contains(&end) {
            ends.push(end);
        }
    }
    ends
}

/// The default goals of a rig (see the module docs): `preferred` effector names when any
/// exist (the built-in rigs name theirs), else by role; never two within 5 % of the
/// character's size of each other.
#[must_use]
pub fn default_goals(rig: &Rig, hints: &Hints, preferred: &[&str]) -> Vec<DefaultGoal> {
    if rig.is_empty() {
        return Vec::new();
    }
    if let Some(listed) = hints.goals.as_ref().filter(|g| !g.is_empty()) {
        return listed
            .iter()
            .filter(|&&(e, r)| e < rig.len() && rig.is_ancestor_or_self(r, e))
            .map(|&(e, r)| DefaultGoal {
                effector: e,
                point: grab_point(rig, hints, e),
                chain_root: r,
                role: role_by_name(&rig.joint(e).name).unwrap_or(Role::Tip),
                // the file lists its end effectors: each is meant to be used
                enabled: true,
            })
            .collect();
    }
    let mut world = Vec::new();
    forward_kinematics(rig, &rig.rest_pose(), &mut world);
    let size = subtree_sizes(rig);
    let body = body_mask(rig, &size);
    let depth = depths(rig);
    let mut chosen: Vec<(usize, Role)> = Vec::new();
    let named: Vec<usize> = preferred.iter().filter_map(|n| rig.find(n)).collect();
    if named.is_empty() {
        chosen = by_role(rig, hints, &body, &depth, &world);
        if chosen.is_empty() {
            chosen = by_shape(rig, &body, &size, &world);
        }
    } else {
        for j in named {
            let role = role_by_name(&rig.joint(j).name).unwrap_or(Role::Tip);
            chosen.push((j, role));
        }
    }
    // never two goals crowding each other
    let crowd = 0.05 * height(&world);
    let point_of = |j: usize| world[j].transform_point3(grab_point(rig, hints, j));
    let mut kept: Vec<(usize, Role)> = Vec::new();
    for (j, role) in chosen {
        let p = point_of(j);
        if kept.iter().all(|&(k, _)| point_of(k).distance(p) > crowd) {
            kept.push((j, role));
        }
    }
    let effectors: Vec<usize> = kept.iter().map(|&(j, _)| j).collect();
    kept.iter()
        .map(|&(j, role)| DefaultGoal {
            effector: j,
            point: grab_point(rig, hints, j),
            chain_root: chain_root(rig, j, &effectors),
            role,
            enabled: role != Role::Head,
        })
        .collect()
}

/// Hands, feet and head by the file's own names and by joint names.
fn by_role(
    rig: &Rig,
    hints: &Hints,
    body: &[bool],
    depth: &[usize],
    world: &[DAffine3],
) -> Vec<(usize, Role)> {
    let roles = [
        Role::HandLeft,
        Role::HandRight,
        Role::FootLeft,
        Role::FootRight,
        Role::Head,
    ];
    let mut out: Vec<(usize, Role)> = Vec::new();
    for role in roles {
        if let Some(&(_, j)) = hints.named.iter().find(|(r, _)| *r == role) {
            out.push((j, role));
            continue;
        }
        if let Some(j) = by_name(rig, hints, body, depth, world, role) {
            out.push((j, role));
        }
    }
    // a joint serves one role only (the first that took it)
    let mut seen = Vec::new();
    out.retain(|&(j, _)| {
        let fresh = !seen.contains(&j);
        seen.push(j);
        fresh
    });
    // a lone head is no character: without a hand or a foot the shape decides
    if out.iter().all(|(_, r)| *r == Role::Head) {
        out.clear();
    }
    if !out.iter().any(|(_, r)| *r == Role::Head) {
        if let Some(j) = head_by_shape(rig, body, world, &out) {
            out.push((j, Role::Head));
        }
    }
    out
}

/// Where the names found the hands and feet but no head: the head is the topmost leaf chain
/// near the body's mid-plane — above the hands, on no hand's or foot's chain, within a quarter
/// of the hands' span of the plane halfway between them. "Up" runs from the feet to the hands.
fn head_by_shape(
    rig: &Rig,
    body: &[bool],
    world: &[DAffine3],
    found: &[(usize, Role)],
) -> Option<usize> {
    let at = |r: Role| found.iter().find(|&&(_, x)| x == r).map(|&(j, _)| j);
    let (hl, hr) = (at(Role::HandLeft)?, at(Role::HandRight)?);
    let (pl, pr) = (world[hl].translation, world[hr].translation);
    let feet: Vec<DVec3> = [Role::FootLeft, Role::FootRight]
        .into_iter()
        .filter_map(at)
        .map(|j| world[j].translation)
        .collect();
    if feet.is_empty() {
        return None;
    }
    let hands_mid = (pl + pr) * 0.5;
    let feet_mid = feet.iter().sum::<DVec3>() / feet.len() as f64;
    let up = (hands_mid - feet_mid).try_normalize()?;
    let across = pr - pl;
    let span = across.length();
    let across = across.try_normalize()?;
    let mut has_child = vec![false; rig.len()];
    for j in rig.joints() {
        if let Some(p) = j.parent {
            has_child[p] = true;
        }
    }
    let taken: Vec<usize> = found.iter().map(|&(j, _)| j).collect();
    (0..rig.len())
        .filter(|&j| body.get(j) == Some(&true) && !has_child[j])
        .filter(|&j| {
            !taken
                .iter()
                .any(|&t| rig.is_ancestor_or_self(j, t) || rig.is_ancestor_or_self(t, j))
        })
        .filter(|&j| {
            let p = world[j].translation - hands_mid;
            p.dot(up) > 0.0 && p.dot(across).abs() < 0.25 * span
        })
        .max_by(|&a, &b| {
            let ha = world[a].translation.dot(up);
            let hb = world[b].translation.dot(up);
            ha.total_cmp(&hb)
        })
}

/// The joint whose name best says `role`: hand, foot or head words first (the better-ranked
/// word, a deforming joint, the shallower, the nearest the candidates' centre), else the
/// deepest joint of the side's arm or leg chain.
fn by_name(
    rig: &Rig,
    hints: &Hints,
    body: &[bool],
    depth: &[usize],
    world: &[DAffine3],
    role: Role,
) -> Option<usize> {
    let want_side = match role {
        Role::HandLeft | Role::FootLeft => Some(Side::Left),
        Role::HandRight | Role::FootRight => Some(Side::Right),
        Role::Head | Role::Tip => None,
    };
    let mut best: Vec<(u8, usize)> = Vec::new();
    let mut chain: Vec<usize> = Vec::new();
    for (j, _) in body.iter().enumerate().filter(|(_, &b)| b) {
        let name = &rig.joint(j).name;
        let Some(part) = part_of(name) else { continue };
        if side(name) != want_side {
            continue;
        }
        match (role, part) {
            (Role::HandLeft | Role::HandRight, Part::Hand(rank))
            | (Role::FootLeft | Role::FootRight, Part::Foot(rank)) => best.push((rank, j)),
            (Role::Head, Part::Head) => best.push((0, j)),
            (Role::HandLeft | Role::HandRight, Part::Arm)
            | (Role::FootLeft | Role::FootRight, Part::Leg) => chain.push(j),
            _ => {}
        }
    }
    if !best.is_empty() {
        let top = best.iter().map(|&(r, _)| r).min()?;
        let mut pool: Vec<usize> = best
            .iter()
            .filter(|&&(r, _)| r == top)
            .map(|&(_, j)| j)
            .collect();
        if pool.iter().any(|&j| hints.deforms(j) == Some(true)) {
            pool.retain(|&j| hints.deforms(j) != Some(false));
        }
        let shallowest = pool.iter().map(|&j| depth[j]).min()?;
        pool.retain(|&j| depth[j] == shallowest);
        let centre = pool.iter().map(|&j| world[j].translation).sum::<DVec3>() / pool.len() as f64;
        return pool.into_iter().min_by(|&a, &b| {
            let da = world[a].translation.distance(centre);
            let db = world[b].translation.distance(centre);
            da.total_cmp(&db).then(a.cmp(&b))
        });
    }
    // the arm or leg chain's deepest joint, or the one joint below it (the hand below an
    // elbow, the foot below a knee) when the chain goes on unnamed
    let deepest = chain
        .into_iter()
        .max_by_key(|&j| (depth[j], std::cmp::Reverse(j)))?;
    match rig.children(deepest) {
        [only] if body[*only] => Some(*only),
        _ => Some(deepest),
    }
}

/// Without names: every limb end of the body, as a tip.
fn by_shape(rig: &Rig, body: &[bool], size: &[usize], world: &[DAffine3]) -> Vec<(usize, Role)> {
    let mut ends = limb_ends(rig, body, size);
    // the ends that at least two moving joints carry (a lone end bone is no limb)
    ends.retain(|&e| {
        rig.path_to_root(e)
            .iter()
            .filter(|&&j| moves(rig, j))
            .count()
            >= 2
    });
    // the farthest from the body's centre first
    let centre = world.iter().map(|w| w.translation).sum::<DVec3>() / world.len().max(1) as f64;
    ends.sort_by(|&a, &b| {
        let (da, db) = (
            world[a].translation.distance(centre),
            world[b].translation.distance(centre),
        );
        db.total_cmp(&da).then(a.cmp(&b))
    });
    let mut out: Vec<(usize, Role)> = ends.iter().map(|&e| (e, Role::Tip)).collect();
    assign_by_place(&mut out, world);
    out
}

/// Roles from where the ends are, for a rig standing upright (+Y up) facing +Z: its two lowest
/// ends well below the middle are the feet, the two farthest out to either side above them the
/// hands, an end above the middle near the centre line the head; left is +X, the centre line
/// halfway between the feet. Nothing is assigned unless both feet and both hands are found.
fn assign_by_place(ends: &mut [(usize, Role)], world: &[DAffine3]) {
    if ends.len() < 4 {
        return;
    }
    let h = height(world);
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for w in world {
        lo = lo.min(w.translation);
        hi = hi.max(w.translation);
    }
    let mut c = 0.5 * (lo + hi);
    let at = |k: usize, ends: &[(usize, Role)]| world[ends[k].0].translation;
    let mut low: Vec<usize> = (0..ends.len())
        .filter(|&k| at(k, ends).y < c.y - 0.25 * h)
        .collect();
    low.sort_by(|&a, &b| at(a, ends).y.total_cmp(&at(b, ends).y));
    low.truncate(2);
    let [fa, fb] = low[..] else { return };
    let (feet_l, feet_r) = if at(fa, ends).x >= at(fb, ends).x {
        (fa, fb)
    } else {
        (fb, fa)
    };
    // the mid-plane runs between the feet: the joints' box is lopsided where one hand has
    // fingers and the other none
    if at(feet_l, ends).x - at(feet_r, ends).x < 0.02 * h {
        return;
    }
    c.x = 0.5 * (at(feet_l, ends).x + at(feet_r, ends).x);
    let rest: Vec<usize> = (0..ends.len()).filter(|&k| k != fa && k != fb).collect();
    let side_most = |left: bool| {
        rest.iter()
            .copied()
            .filter(|&k| {
                let off = at(k, ends).x - c.x;
                if left {
                    off > 0.1 * h
                } else {
                    off < -0.1 * h
                }
            })
            .max_by(|&a, &b| {
                let (xa, xb) = ((at(a, ends).x - c.x).abs(), (at(b, ends).x - c.x).abs());
                xa.total_cmp(&xb)
            })
    };
    let (Some(hand_l), Some(hand_r)) = (side_most(true), side_most(false)) else {
        return;
    };
    ends[feet_l].1 = Role::FootLeft;
    ends[feet_r].1 = Role::FootRight;
    ends[hand_l].1 = Role::HandLeft;
    ends[hand_r].1 = Role::HandRight;
    let head = rest
        .iter()
        .copied()
        .filter(|&k| k != hand_l && k != hand_r)
        .filter(|&k| at(k, ends).y > c.y && (at(k, ends).x - c.x).abs() < 0.1 * h)
        .max_by(|&a, &b| at(a, ends).y.total_cmp(&at(b, ends).y));
    if let Some(k) = head {
        ends[k].1 = Role::Head;
    }
}

/// The joints of the limb `joint` is in, paired with their mirror images on the other side by
/// name (`hand.L` ↔ `hand.R`): the limb is the subtree of the topmost joint above `joint` whose
/// name says the same side. Empty when `joint`'s name says no side or nothing pairs.
#[must_use]
pub fn mirror_pairs(rig: &Rig, joint: usize) -> Vec<(usize, usize)> {
    let Some(s) = side(&rig.joint(joint).name) else {
        return Vec::new();
    };
    let mut top = joint;
    while let Some(p) = rig.joint(top).parent {
        if side(&rig.joint(p).name) != Some(s) {
            break;
        }
        top = p;
    }
    (top..rig.len())
        .filter(|&j| rig.is_ancestor_or_self(top, j) && side(&rig.joint(j).name) == Some(s))
        .filter_map(|j| {
            let other = mirror_joint(rig, j)?;
            (other != j).then_some((j, other))
        })
        .collect()
}

/// The joints of two limbs paired by the skeleton's shape, where names pair nothing (nodes
/// without names): `a` and `b` are the effectors of a pair of opposite goals (a left and a right
/// hand). Walking up from both at once, their joints pair one to one until the paths meet;
/// below them their subtrees pair child by child where both have as many children. Empty
/// unless both limbs have as many joints up to where they meet.
#[must_use]
pub fn mirror_pairs_by_shape(rig: &Rig, a: usize, b: usize) -> Vec<(usize, usize)> {
    if a == b || rig.is_ancestor_or_self(a, b) || rig.is_ancestor_or_self(b, a) {
        return Vec::new();
    }
    let (pa, pb) = (rig.path_to_root(a), rig.path_to_root(b));
    // the joints of each path (the root first) below the first one the two share, from the
    // effector up
    let limb = |p: &[usize], other: usize| -> Vec<usize> {
        p.iter()
            .rev()
            .copied()
            .take_while(|&j| !rig.is_ancestor_or_self(j, other))
            .collect()
    };
    let (la, lb) = (limb(&pa, b), limb(&pb, a));
    if la.len() != lb.len() || la.is_empty() {
        return Vec::new();
    }
    let mut out: Vec<(usize, usize)> = la.into_iter().zip(lb).collect();
    // below the effectors: children pairwise where both have the same number (one hand with
    // fingers and the other without still pairs its arm)
    let mut stack = vec![(a, b)];
    while let Some((x, y)) = stack.pop() {
        let (cx, cy) = (rig.children(x), rig.children(y));
        if cx.len() != cy.len() {
            continue;
        }
        for (&u, &v) in cx.iter().zip(cy) {
            out.push((u, v));
            stack.push((u, v));
        }
    }
    out
}

/// Writes into `q` each pair's mirror image: the second joint of every pair takes the motion
/// of the first reflected across the body's mid-plane (world `x = 0`, through the rig's rest
/// pose; the character's left and right lie along x), as closely as its kind allows.
pub fn mirror_motions(rig: &Rig, q: &mut [f64], pairs: &[(usize, usize)]) {
    use crate::kinematics::{forward_kinematics_frames, joint_motion, joint_values};
    let (mut world, mut frames) = (Vec::new(), Vec::new());
    forward_kinematics_frames(rig, &rig.rest_pose(), &mut world, &mut frames);
    let rotation = |j: usize| frame_rotation(frames[j], frame_similar(rig, j));
    // reflection across x = 0 of a rotation (a pseudo-vector) and of a translation
    let reflect_q = |r: glam::DQuat| glam::DQuat::from_xyzw(r.x, -r.y, -r.z, r.w);
    let reflect_v = |v: DVec3| DVec3::new(-v.x, v.y, v.z);
    for &(from, to) in pairs {
        let (fa, fb) = (rotation(from), rotation(to));
        let (r, t) = joint_motion(&rig.joint(from).kind, &q[rig.dof_range(from)]);
        // the motion in world terms, mirrored, then in the partner's frame
        let world_r = fa * r * fa.inverse();
        let world_t = fa * t;
        let r2 = fb.inverse() * reflect_q(world_r) * fb;
        let t2 = fb.inverse() * reflect_v(world_t);
        let values = joint_values(&rig.joint(to).kind, (r2.normalize(), t2));
        let range = rig.dof_range(to);
        if values.len() == range.len() {
            q[range].copy_from_slice(&values);
        }
    }
    super::limits::project(rig, q);
}

/// The role of a goal on joint `j` that is not a default goal: what its name says, else a tip.
#[must_use]
pub fn role_of(rig: &Rig, j: usize) -> Role {
    role_by_name(&rig.joint(j).name).unwrap_or(Role::Tip)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{BallLimits, Joint, JointKind, Trs};

    #[test]
    fn names_split_into_words_and_sides() {
        assert_eq!(words("mixamorig:LeftHand"), ["mixamorig", "left", "hand"]);
        assert_eq!(words("Palm2.L"), ["palm", "2", "l"]);
        assert_eq!(words("J_Bip_L_UpperArm"), ["j", "bip", "l", "upper", "arm"]);
        assert_eq!(words("lHand"), ["l", "hand"]);
        assert_eq!(words("Bip01 R Foot"), ["bip", "01", "r", "foot"]);
        for (name, role) in [
            ("mixamorig:LeftHand", Some(Role::HandLeft)),
            ("hand.R", Some(Role::HandRight)),
            ("Hand_L", Some(Role::HandLeft)),
            ("hand_r", Some(Role::HandRight)),
            ("J_Bip_L_Hand", Some(Role::HandLeft)),
            ("Left wrist", Some(Role::HandLeft)),
            ("Bip01 R Foot", Some(Role::FootRight)),
            ("foot_l", Some(Role::FootLeft)),
            ("LeftToeBase", Some(Role::FootLeft)),
            ("Right ankle", Some(Role::FootRight)),
            ("Head", Some(Role::Head)),
            ("mixamorig:Head", Some(Role::Head)),
            ("HeadTop_End", None),
            ("Head_End", None),
            ("LeftHandIndex1", None),
            ("hand_ik.L", None),
            ("foot.IK.R", None),
            ("PoleTarget.L", None),
            ("Spine", None),
        ] {
            assert_eq!(role_by_name(name), role, "{name}");
        }
        for (a, b) in [
            ("hand.L", "hand.R"),
            ("LeftHand", "RightHand"),
            ("Bip01 L Foot", "Bip01 R Foot"),
            ("leg_joint_L_5", "leg_joint_R_5"),
            ("mixamorig:LeftUpLeg", "mixamorig:RightUpLeg"),
            ("lHand", "rHand"),
            ("RIGHT_ARM", "LEFT_ARM"),
        ] {
            assert_eq!(mirrored_name(a).as_deref(), Some(b), "{a}");
        }
        assert_eq!(mirrored_name("Spine"), None);
    }

    /// A little character: pelvis → spine → chest → neck → head, arms off the chest (with three
    /// fingers each), legs off the pelvis, and two IK-control bones off the root.
    fn character(names: &[&str; 8]) -> Rig {
        character_named(names, true)
    }

    /// The character, its inner joints named (`shoulder_l`, `knee of …`) or not (`n12`).
    fn character_named(names: &[&str; 8], inner_names: bool) -> Rig {
        let [hand_l, hand_r, foot_l, foot_r, head, leg_l, leg_r, ctrl] = *names;
        let ball = || JointKind::Ball {
            limits: BallLimits::FREE,
        };
        let mut joints: Vec<Joint> = Vec::new();
        let mut add = |name: &str, parent: Option<usize>, t: [f64; 3]| {
            let inner = !names.contains(&name) && !["root", "pole"].contains(&name);
            let name = if inner && !inner_names {
                format!("n{}", joints.len())
            } else {
                name.to_string()
            };
            joints.push(Joint::new(
                name,
                parent,
                Trs {
                    translation: DVec3::from_array(t),
                    ..Trs::IDENTITY
                },
                ball(),
            ));
            joints.len() - 1
        };
        let root = add("root", None, [0.0, 0.0, 0.0]);
        let pelvis = add("pelvis", Some(root), [0.0, 1.0, 0.0]);
        let spine = add("spine", Some(pelvis), [0.0, 0.2, 0.0]);
        let chest = add("chest", Some(spine), [0.0, 0.3, 0.0]);
        let neck = add("neck", Some(chest), [0.0, 0.2, 0.0]);
        add(head, Some(neck), [0.0, 0.1, 0.0]);
        for (s, hand, x) in [(1.0, hand_l, "l"), (-1.0, hand_r, "r")] {
            let sh = add(&format!("shoulder_{x}"), Some(chest), [0.2 * s, 0.1, 0.0]);
            let el = add(&format!("elbow_{x}"), Some(sh), [0.3 * s, 0.0, 0.0]);
            let h = add(hand, Some(el), [0.25 * s, 0.0, 0.0]);
            for f in 0..3 {
                let a = add(
                    &format!("finger{f}a_{x}"),
                    Some(h),
                    [0.05 * s, 0.0, 0.02 * f as f64],
                );
                add(&format!("finger{f}b_{x}"), Some(a), [0.03 * s, 0.0, 0.0]);
            }
        }
        for (s, foot, leg) in [(1.0, foot_l, leg_l), (-1.0, foot_r, leg_r)] {
            let hip = add(leg, Some(pelvis), [0.1 * s, -0.05, 0.0]);
            let knee = add(&format!("knee of {leg}"), Some(hip), [0.0, -0.45, 0.0]);
            add(foot, Some(knee), [0.0, -0.45, 0.0]);
        }
        add(ctrl, Some(root), [0.1, 0.05, 0.1]);
        add("pole", Some(root), [0.1, 0.5, 0.3]);
        Rig::new(joints).expect("valid")
    }

    fn roles(rig: &Rig) -> Vec<(String, Role, String)> {
        default_goals(rig, &Hints::default(), &[])
            .into_iter()
            .map(|g| {
                (
                    rig.joint(g.effector).name.clone(),
                    g.role,
                    rig.joint(g.chain_root).name.clone(),
                )
            })
            .collect()
    }

    #[test]
    fn hands_feet_and_head_by_name_with_limb_chains() {
        let rig = character(&[
            "hand.L",
            "hand.R",
            "foot.L",
            "foot.R",
            "head",
            "thigh.L",
            "thigh.R",
            "foot_ik.L",
        ]);
        let got = roles(&rig);
        let want = [
            ("hand.L", Role::HandLeft, "shoulder_l"),
            ("hand.R", Role::HandRight, "shoulder_r"),
            ("foot.L", Role::FootLeft, "thigh.L"),
            ("foot.R", Role::FootRight, "thigh.R"),
            ("head", Role::Head, "neck"),
        ];
        assert_eq!(got.len(), want.len(), "{got:?}");
        for (g, w) in got.iter().zip(want) {
            assert_eq!((g.0.as_str(), g.1, g.2.as_str()), w, "{got:?}");
        }
    }

    #[test]
    fn a_control_bone_named_like_a_foot_is_never_chosen() {
        // the leg chain ends at "shin.L" (no foot bone); a root-level control is named Foot.L
        let mut rig = character(&[
            "hand.L",
            "hand.R",
            "shin.L",
            "shin.R",
            "head",
            "UpperLeg.L",
            "UpperLeg.R",
            "Foot.L",
        ]);
        let got = roles(&rig);
        assert!(got.iter().all(|g| g.0 != "Foot.L"), "{got:?}");
        let foot_l = got
            .iter()
            .find(|g| g.1 == Role::FootLeft)
            .expect("a left foot");
        assert_eq!(foot_l.0, "shin.L", "the leg chain's deepest joint");
        // its tip: the shin continued by its own length
        let j = rig.find("shin.L").expect("shin");
        let p = grab_point(&rig, &Hints::default(), j);
        assert!((p - DVec3::new(0.0, -0.45, 0.0)).length() < 1e-12, "{p}");
        // an explicit tip wins
        let mut hints = Hints {
            tips: vec![None; rig.len()],
            ..Hints::default()
        };
        hints.tips[j] = Some(DVec3::new(0.0, -0.2, 0.1));
        assert_eq!(grab_point(&rig, &hints, j), DVec3::new(0.0, -0.2, 0.1));
        // a joint with a child is grabbed at its origin
        let knee = rig.find("knee of UpperLeg.L").expect("knee");
        assert_eq!(grab_point(&rig, &hints, knee), DVec3::ZERO);
        rig = Rig::new(rig.joints().to_vec()).expect("still valid");
        assert_eq!(rig.len(), rig.joints().len());
    }

    #[test]
    fn without_names_the_shape_decides_and_goals_never_crowd() {
        let rig = character_named(&["a1", "a2", "a3", "a4", "a5", "a6", "a7", "a8"], false);
        let goals = default_goals(&rig, &Hints::default(), &[]);
        // the five limb ends (hands before their fingers), not the controls or the fingers
        let names: Vec<&str> = goals
            .iter()
            .map(|g| rig.joint(g.effector).name.as_str())
            .collect();
        for (want, role) in [
            ("a1", Role::HandLeft),
            ("a2", Role::HandRight),
            ("a3", Role::FootLeft),
            ("a4", Role::FootRight),
            ("a5", Role::Head),
        ] {
            let g = goals
                .iter()
                .find(|g| rig.joint(g.effector).name == want)
                .unwrap_or_else(|| panic!("{want} in {names:?}"));
            assert_eq!(g.role, role, "{want}");
        }
        assert!(!names.iter().any(|n| n.starts_with("finger")), "{names:?}");
        let mut world = Vec::new();
        forward_kinematics(&rig, &rig.rest_pose(), &mut world);
        for (i, a) in goals.iter().enumerate() {
            for b in &goals[i + 1..] {
                let pa = world[a.effector].transform_point3(a.point);
                let pb = world[b.effector].transform_point3(b.point);
                assert!(pa.distance(pb) > 0.05 * 2.0 * 0.5, "{names:?}");
            }
        }
    }

    #[test]
    fn a_mirrored_limb_reaches_the_mirror_image() {
        let rig = crate::ik::test_kit::humanoid();
        let pairs = mirror_pairs(&rig, rig.find("elbow_l").expect("elbow"));
        let names: Vec<(&str, &str)> = pairs
            .iter()
            .map(|&(a, b)| (rig.joint(a).name.as_str(), rig.joint(b).name.as_str()))
            .collect();
        assert!(names.contains(&("shoulder_l", "shoulder_r")), "{names:?}");
        assert!(names.contains(&("elbow_l", "elbow_r")), "{names:?}");
        let mut q = rig.rest_pose();
        for (a, _) in &pairs {
            for (k, d) in rig.dof_range(*a).enumerate() {
                q[d] = 0.3 - 0.2 * k as f64;
            }
        }
        crate::ik::limits::project(&rig, &mut q);
        mirror_motions(&rig, &mut q, &pairs);
        let mut w = Vec::new();
        forward_kinematics(&rig, &q, &mut w);
        let (l, r) = (
            w[rig.find("hand_l").expect("l")].translation,
            w[rig.find("hand_r").expect("r")].translation,
        );
        assert!(
            (r - DVec3::new(-l.x, l.y, l.z)).length() < 1e-9,
            "left {l}, right {r}"
        );
    }

    #[test]
    fn a_lone_chain_reaches_to_the_root() {
        let pin = JointKind::Revolute {
            axis: DVec3::Z,
            limits: None,
        };
        let t = |y| Trs {
            translation: DVec3::new(0.0, y, 0.0),
            ..Trs::IDENTITY
        };
        let rig = Rig::new(vec![
            Joint::new("base", None, Trs::IDENTITY, JointKind::Fixed),
            Joint::new("a", Some(0), t(0.1), pin.clone()),
            Joint::new("b", Some(1), t(0.5), pin),
            Joint::new("tip", Some(2), t(0.5), JointKind::Fixed),
        ])
        .expect("valid");
        let goals = default_goals(&rig, &Hints::default(), &["tip"]);
        assert_eq!(goals.len(), 1);
        assert_eq!(goals[0].role, Role::Tip);
        assert_eq!(rig.joint(goals[0].chain_root).name, "a");
        assert_eq!(goals[0].point, DVec3::ZERO, "a fixed end keeps its origin");
    }
}
