//! What the app edits: the loaded rig, its pose, locks, goals and the selection.

use std::path::{Path, PathBuf};

use glam::{DAffine3, DQuat, DVec3};

use crate::ik::{body, Goal, Role, Tolerance};
use crate::io::{self, builtin, files, RigFile};
use crate::kinematics::{FkCache, JointKind, Rig};

/// Where the rig came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Source {
    /// One of [`builtin::BUILTINS`], by name.
    Builtin(String),
    /// A file the user opened.
    File(PathBuf),
}

fn tip_role() -> Role {
    Role::Tip
}

/// Whether a goal constrains the position only or the whole frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum GoalMode {
    Position,
    Pose,
}

/// A goal as the user edits it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GoalEntry {
    /// Joint whose point chases the goal.
    pub effector: usize,
    /// The grabbed point in the effector joint's frame (a childless bone's tip; else zero, the
    /// joint's origin).
    #[serde(default)]
    pub point: DVec3,
    /// Target position, world space.
    pub position: DVec3,
    /// Target orientation (used in [`GoalMode::Pose`]).
    pub orientation: DQuat,
    pub mode: GoalMode,
    pub weight: f64,
    pub enabled: bool,
    /// Priority level (0 highest): a lower level acts only in the null space of the higher.
    pub priority: u8,
    /// Held where it was pinned: a pose goal on the effector's frame that cannot be dragged.
    pub pinned: bool,
    /// A pole goal (an elbow or knee hint) rather than an effector's goal.
    pub pole: bool,
    /// The goal's chain root: only the joints from this one down to the effector move for it
    /// (an arm's goal its arm, a pole its limb); `None`: the whole body above the effector.
    pub root: Option<usize>,
    /// What the goal stands for (a hand, a foot, the head, or any other chain's tip).
    #[serde(default = "tip_role")]
    pub role: Role,
}

impl GoalEntry {
    /// A position goal sitting exactly on the effector's current frame.
    #[must_use]
    pub fn at(effector: usize, point: DVec3, world: &DAffine3) -> Self {
        Self {
            effector,
            point,
            position: world.transform_point3(point),
            orientation: DQuat::from_mat3(&world.matrix3.orthonormalize_or_identity()).normalize(),
            mode: GoalMode::Position,
            weight: 1.0,
            enabled: true,
            priority: 0,
            pinned: false,
            pole: false,
            root: None,
            role: Role::Tip,
        }
    }

    /// Puts the goal on its effector's point and frame at the world transforms `world`.
    pub fn snap(&mut self, world: &[DAffine3]) {
        let here = Self::at(self.effector, self.point, &world[self.effector]);
        self.position = here.position;
        self.orientation = here.orientation;
    }

    /// The solver's view of this goal.
    #[must_use]
    pub fn to_goal(&self) -> Goal {
        let g = match self.mode {
            GoalMode::Position => Goal::position(self.effector, self.position),
            GoalMode::Pose => Goal::pose(self.effector, self.position, self.orientation),
        };
        g.with_point(self.point)
            .with_weight(self.weight)
            .with_priority(self.priority)
            .with_root(self.root)
    }
}

trait Orthonormalize {
    fn orthonormalize_or_identity(&self) -> glam::DMat3;
}

impl Orthonormalize for glam::DMat3 {
    fn orthonormalize_or_identity(&self) -> glam::DMat3 {
        let x = self.x_axis.normalize_or_zero();
        let y = (self.y_axis - x * x.dot(self.y_axis)).normalize_or_zero();
        let z = x.cross(y);
        if z.length_squared() < 0.5 {
            glam::DMat3::IDENTITY
        } else {
            glam::DMat3::from_cols(x, y, z)
        }
    }
}

/// What is selected in the outliner and the viewport.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Selection {
    #[default]
    None,
    Joint(usize),
    Goal(usize),
}

/// The loaded rig and everything the user did to it.
#[derive(Debug)]
pub struct Document {
    pub name: String,
    pub source: Source,
    pub file: RigFile,
    /// The pose, in the rig's DOF layout.
    pub q: Vec<f64>,
    /// Per joint: excluded from IK.
    pub locked: Vec<bool>,
    pub goals: Vec<GoalEntry>,
    pub selection: Selection,
    /// The bytes the rig was loaded from (what Save As writes back, posed).
    pub source_bytes: std::sync::Arc<[u8]>,
    /// The file's animations that move the rig (starting poses).
    pub clips: Vec<io::gltf::animation::Clip>,
    /// The file's meshes, skinned by the viewport (`None`: the file has none, or they could
    /// not be read — then [`Document::model_note`] says why).
    pub model: Option<std::sync::Arc<crate::render::MeshModel>>,
    /// Why the meshes are not drawn, or what was left out of them (undecodable images, …).
    pub model_note: Option<String>,
    /// For a robot opened from a URDF, what its conversion found (its source is never written
    /// over: [`Document::save_over_source`] refuses).
    pub urdf: Option<io::urdf::UrdfReport>,
    /// The file as the `gltf` crate reads it (meshes, animations), parsed with the rig on open
    /// and shared from then on.
    asset: Option<std::sync::Arc<io::gltf::GltfAsset>>,
    fk: FkCache,
}

impl Document {
    /// A document for a loaded rig, at its rest pose, with its default goals
    /// ([`body::default_goals`]: the `preferred` names when any exist, else by role), each on
    /// its effector's grabbed point, moving its own chain.
    #[must_use]
    pub fn new(name: String, source: Source, file: RigFile, preferred: &[&str]) -> Self {
        let q = file
            .pose
            .clone()
            .filter(|p| file.rig.check_pose(p).is_ok())
            .unwrap_or_else(|| file.rig.rest_pose());
        let mut doc = Self {
            name,
            source,
            source_bytes: std::sync::Arc::from(Vec::new()),
            clips: Vec::new(),
            model: None,
            model_note: None,
            urdf: None,
            asset: None,
            locked: vec![false; file.rig.len()],
            file,
            q,
            goals: Vec::new(),
            selection: Selection::None,
            fk: FkCache::new(),
        };
        doc.update_fk();
        for g in body::default_goals(doc.rig(), &doc.file.hints, preferred) {
            let mut entry = GoalEntry::at(g.effector, g.point, &doc.world()[g.effector]);
            entry.root = Some(g.chain_root);
            entry.role = g.role;
            entry.enabled = g.enabled;
            doc.goals.push(entry);
        }
        doc
    }

    /// Loads a built-in rig.
    pub fn builtin(name: &str) -> anyhow::Result<Self> {
        let b = builtin::builtin(name)
            .ok_or_else(|| anyhow::anyhow!("no built-in rig called '{name}'"))?;
        let opened = io::open_builtin(b, &io::Rules::default())?;
        let preferred = opened.preferred();
        let mut doc = Self::new(
            b.name.to_string(),
            Source::Builtin(b.name.to_string()),
            opened.file,
            preferred,
        );
        doc.source_bytes = std::sync::Arc::from(opened.bytes);
        Ok(doc)
    }

    /// Loads a rig file (its references may reach `allowed` folders besides its own).
    pub fn open(path: &Path, allowed: &[PathBuf]) -> Result<Self, io::LoadError> {
        Self::open_counted(path, allowed, &std::sync::atomic::AtomicU64::new(0))
    }

    /// Like [`Self::open`], counting the bytes of the file read so far into `progress`.
    pub fn open_counted(
        path: &Path,
        allowed: &[PathBuf],
        progress: &std::sync::atomic::AtomicU64,
    ) -> Result<Self, io::LoadError> {
        // the rig and the `gltf` crate's document (for meshes and animations) from one parse
        let opened = io::open(
            path,
            &io::Rules {
                allowed,
                progress: Some(progress),
                keep_primitives: true,
            },
        )?;
        let urdf = opened.urdf().cloned();
        let io::Opened {
            file,
            asset,
            primitives,
            bytes,
            ..
        } = opened;
        let name = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        // The animations and meshes are read through the `gltf` crate (its document kept);
        // malformed data in one costs the file that part (with a note).
        let mut notes = Vec::new();
        let mut clips = Vec::new();
        let mut model = None;
        if let Some(asset) = &asset {
            match io::gltf::animation::clips(asset) {
                Ok(c) => clips = c,
                Err(_) => {
                    notes.push("its animations could not be read (malformed data)".to_string())
                }
            }
            match primitives.unwrap_or_else(|| io::gltf::mesh::primitives(asset)) {
                Ok(prims) => {
                    let m = crate::render::MeshModel::from_asset_primitives(asset, &prims);
                    notes.extend(m.warnings.iter().cloned());
                    if !m.is_empty() {
                        model = Some(std::sync::Arc::new(m));
                    }
                }
                Err(e) => notes.push(format!("{e}; the skeleton is drawn alone")),
            }
        }
        let mut doc = Self::new(name, Source::File(path.to_path_buf()), file, &[]);
        doc.source_bytes = std::sync::Arc::from(bytes);
        doc.urdf = urdf;
        doc.clips = clips;
        doc.model = model;
        doc.asset = asset.map(std::sync::Arc::new);
        if !notes.is_empty() {
            doc.model_note = Some(notes.join("; "));
        }
        Ok(doc)
    }

    /// The source file as a `gltf` document with its buffers (for animations), parsed with the
    /// rig on open; `None` for a built-in rig or when the `gltf` crate does not accept the file
    /// (the rig itself loaded through our own checks).
    #[must_use]
    pub fn asset(&self) -> Option<&io::gltf::GltfAsset> {
        self.asset.as_deref()
    }

    /// Poses the rig as animation `clip` at `time` (s) and puts every goal on its effector;
    /// `false` when there is no such animation.
    pub fn pose_from_animation(&mut self, clip: usize, time: f64) -> bool {
        let Some(asset) = self.asset.clone() else {
            return false;
        };
        let Some(q) = io::gltf::animation::pose_at(&asset, clip, time) else {
            return false;
        };
        if q.len() != self.q.len() || asset.rig_file.rig.len() != self.rig().len() {
            return false;
        }
        self.q = q;
        self.update_fk();
        let world = self.fk.world();
        for g in &mut self.goals {
            g.snap(world);
        }
        true
    }

    /// Saves the rig, posed, with its edited joint metadata, to `out` (.glb, .vrm or .gltf),
    /// atomically; never over the file it came from or any file it refers to.
    pub fn save_as(
        &self,
        out: &Path,
    ) -> Result<io::gltf::save::SaveReport, io::gltf::save::SaveError> {
        self.save_to(out, &self.file.inputs)
    }

    /// Writes the posed rig over the file it came from (the user chose to; atomically, so a
    /// crash leaves the old file). `None` for a built-in rig, which has no file, and for a URDF,
    /// which is never written over (Save As writes glTF).
    pub fn save_over_source(
        &self,
    ) -> Option<Result<io::gltf::save::SaveReport, io::gltf::save::SaveError>> {
        if self.urdf.is_some() {
            return None;
        }
        match &self.source {
            Source::File(p) => {
                // every input but the source itself stays protected
                let source = files::FileRef::of(p);
                let others: Vec<files::FileRef> = self
                    .file
                    .inputs
                    .iter()
                    .filter(|i| source.as_ref().is_none_or(|s| s.id != i.id))
                    .cloned()
                    .collect();
                Some(self.save_to(&p.clone(), &others))
            }
            Source::Builtin(_) => None,
        }
    }

    fn save_to(
        &self,
        out: &Path,
        inputs: &[files::FileRef],
    ) -> Result<io::gltf::save::SaveReport, io::gltf::save::SaveError> {
        io::gltf::save::save_posed(
            &self.source_bytes,
            self.file.folders.as_ref(),
            &self.name,
            self.rig(),
            &self.q,
            out,
            inputs,
        )
    }

    /// Writes the pose as JSON (`ik-playground-pose/1`), atomically, never over an input.
    pub fn export_pose(&self, out: &Path) -> Result<(), files::FileError> {
        let v = io::gltf::save::pose_json(self.rig(), &self.q, &self.name);
        let bytes = io::bench::json_bytes(&v)
            .map_err(|e| files::FileError::new(out, format!("cannot write the pose: {e}")))?;
        files::write_one(out, &bytes, &self.file.inputs)
    }

    /// Puts goal `k` on its effector's point and frame (no-op for a goal that does not exist).
    pub fn snap_goal(&mut self, k: usize) {
        if let Some(g) = self.goals.get_mut(k) {
            g.snap(self.fk.world());
        }
    }

    /// Puts every goal whose effector `joint` moves on its effector (after a slider moved it).
    pub fn snap_goals_moved_by(&mut self, joint: usize) {
        let (rig, world) = (&self.file.rig, self.fk.world());
        for g in &mut self.goals {
            if rig.is_ancestor_or_self(joint, g.effector) {
                g.snap(world);
            }
        }
    }

    /// Adds a pole goal on `joint` at `position`, turning its limb one priority level below the
    /// goals, and selects it; `false` (nothing added) for a joint or position that is no good.
    pub fn add_pole(&mut self, joint: usize, position: DVec3) -> bool {
        if joint >= self.rig().len() || !position.is_finite() {
            return false;
        }
        let mut p = GoalEntry::at(joint, DVec3::ZERO, &self.world()[joint]);
        p.position = position;
        p.priority = crate::ik::POLE_PRIORITY;
        p.pole = true;
        p.root = crate::ik::limb_root(self.rig(), joint, &self.locked);
        self.goals.push(p);
        self.selection = Selection::Goal(self.goals.len() - 1);
        true
    }

    /// The goal of the limb opposite goal `k`'s (by name: `hand.L` ↔ `hand.R`), if there is one.
    #[must_use]
    pub fn mirror_goal(&self, k: usize) -> Option<usize> {
        let g = self.goals.get(k)?;
        let other = match body::mirror_joint(self.rig(), g.effector) {
            Some(o) => o,
            // names pair nothing: the goal of the opposite role, where the limbs' shapes pair
            None => self.opposite_by_role(g.effector)?.1,
        };
        self.goals
            .iter()
            .position(|o| o.effector == other && o.pole == g.pole && o.enabled)
    }

    /// For `joint` on a limb whose goal has a sided role (a hand or a foot): that goal's
    /// effector and the opposite role's goal's effector, when the two limbs pair by shape
    /// ([`body::mirror_pairs_by_shape`]).
    fn opposite_by_role(&self, joint: usize) -> Option<(usize, usize)> {
        let rig = self.rig();
        self.goals.iter().filter(|g| !g.pole).find_map(|g| {
            let want = g.role.opposite()?;
            let on_limb = rig.is_ancestor_or_self(joint, g.effector)
                || rig.is_ancestor_or_self(g.effector, joint);
            if !on_limb {
                return None;
            }
            let o = self.goals.iter().find(|o| o.role == want && !o.pole)?;
            let pairs = body::mirror_pairs_by_shape(rig, g.effector, o.effector);
            pairs
                .iter()
                .any(|&(x, _)| x == joint)
                .then_some((g.effector, o.effector))
        })
    }

    /// The joints of `joint`'s limb paired with their mirror images on the other side: by name
    /// ([`body::mirror_pairs`]), else, for a limb whose goal has a sided role, by the limbs'
    /// shape. Empty when nothing pairs.
    #[must_use]
    pub fn mirror_pairs(&self, joint: usize) -> Vec<(usize, usize)> {
        let rig = self.rig();
        let by_name = body::mirror_pairs(rig, joint);
        if !by_name.is_empty() {
            return by_name;
        }
        match self.opposite_by_role(joint) {
            Some((a, b)) => body::mirror_pairs_by_shape(rig, a, b),
            None => Vec::new(),
        }
    }

    /// Moves the goal mirroring goal `k` to the mirror image of `position` (across the body's
    /// mid-plane through the rig's root, left and right along x), with its orientation mirrored
    /// too.
    pub fn move_mirror_goal(&mut self, k: usize, position: DVec3) {
        let Some(m) = self.mirror_goal(k) else {
            return;
        };
        let root = self.rig().roots().first().copied().unwrap_or(0);
        let mid = self.world().get(root).map_or(0.0, |w| w.translation.x);
        let o = self.goals[k].orientation;
        let g = &mut self.goals[m];
        if g.pinned || !position.is_finite() {
            return;
        }
        g.position = DVec3::new(2.0 * mid - position.x, position.y, position.z);
        g.orientation = DQuat::from_xyzw(o.x, -o.y, -o.z, o.w).normalize();
    }

    /// The rig.
    #[must_use]
    pub fn rig(&self) -> &Rig {
        &self.file.rig
    }

    /// Brings the world transforms up to date with `q` (only changed subtrees are recomputed).
    pub fn update_fk(&mut self) -> usize {
        self.fk.update(&self.file.rig, &self.q)
    }

    /// Recomputes every world transform (after the rig itself was edited).
    pub fn reset_fk(&mut self) {
        self.fk.invalidate();
        self.fk.update(&self.file.rig, &self.q);
    }

    /// `world_from_joint` of every joint at the current pose (after [`Self::update_fk`]).
    #[must_use]
    pub fn world(&self) -> &[DAffine3] {
        self.fk.world()
    }

    /// Joint frames (`world(parent)·R`, the frame axes are expressed in).
    #[must_use]
    pub fn frames(&self) -> &[glam::DMat3] {
        self.fk.frames()
    }

    /// Every goal as the chase sees it, in order.
    #[must_use]
    pub fn chase_targets(&self) -> Vec<crate::motion::Target> {
        self.goals
            .iter()
            .map(|g| crate::motion::Target {
                goal: g.to_goal(),
                enabled: g.enabled,
                pole: g.pole,
                pinned: g.pinned,
            })
            .collect()
    }

    /// The rig, its pose and `targets` (from [`Self::chase_targets`]) lent to the chase for a
    /// frame.
    pub fn chase_subject<'a>(
        &'a mut self,
        targets: &'a [crate::motion::Target],
    ) -> crate::motion::Subject<'a> {
        crate::motion::Subject {
            rig: &self.file.rig,
            q: &mut self.q,
            fk: &mut self.fk,
            goals: targets,
            locked: &self.locked,
        }
    }

    /// The enabled goals as solver goals.
    #[must_use]
    pub fn solver_goals(&self) -> Vec<Goal> {
        self.goals
            .iter()
            .filter(|g| g.enabled)
            .map(GoalEntry::to_goal)
            .collect()
    }

    /// The joint a pole for goal `k` should steer, and where to put the pole at first; `None`
    /// when the goal leaves that joint no room: a pole acts in the null space around the goal
    /// (the motions of the goal's chain that keep its effector where it is), so it is offered
    /// only where the chain has more DOFs than the goal has rows and the joint moves in that
    /// null space — a 7-DOF arm's elbow with a pose goal, not a 6-DOF arm's.
    ///
    /// The joint: on a character's limb (a chain with ball joints), the hinge — the nearest
    /// unlocked pin within three moving joints above the effector, an elbow or knee with a wrist
    /// or ankle between; on a chain of pins and prisms (a robot), the joint whose origin the
    /// null space moves most (a 7-DOF arm's elbow). It needs a moving joint above it, the
    /// limb's root. The pole starts beside the joint, away from the root–effector line on the
    /// side it bends to now, half a limb length out, so adding it changes little.
    #[must_use]
    pub fn pole_for(&self, k: usize) -> Option<(usize, DVec3)> {
        let g = self.goals.get(k).filter(|g| !g.pole)?;
        let rig = self.rig();
        let moving = |j: usize| !rig.dof_range(j).is_empty() && !self.locked[j];
        // the goal's chain, from its effector up to its root
        let mut chain = Vec::new();
        let mut up = Some(g.effector);
        while let Some(j) = up {
            chain.push(j);
            if Some(j) == g.root {
                break;
            }
            up = rig.joint(j).parent;
        }
        let dofs: Vec<usize> = chain
            .iter()
            .filter(|&&j| moving(j))
            .flat_map(|&j| rig.dof_range(j))
            .collect();
        let rows = if g.mode == GoalMode::Pose { 6 } else { 3 };
        if dofs.len() <= rows {
            return None;
        }
        // joints above the effector with a moving joint above them on the chain
        let candidates: Vec<usize> = (1..chain.len())
            .filter(|&i| moving(chain[i]) && chain[i + 1..].iter().any(|&a| moving(a)))
            .map(|i| chain[i])
            .collect();
        let motion = null_space_motion(rig, &self.q, g, rows, &dofs, &candidates);
        let reach: f64 = {
            let w = self.world();
            chain
                .windows(2)
                .map(|p| (w[p[0]].translation - w[p[1]].translation).length())
                .sum()
        };
        let room = |j: usize| {
            candidates
                .iter()
                .position(|&c| c == j)
                .is_some_and(|i| motion[i] > 1e-3 * reach.max(1e-9))
        };
        let limb = chain
            .iter()
            .any(|&j| matches!(rig.joint(j).kind, JointKind::Ball { .. }));
        let mid = if limb {
            let hinge = candidates
                .iter()
                .take(3)
                .copied()
                .find(|&j| matches!(rig.joint(j).kind, JointKind::Revolute { .. }))
                .or_else(|| candidates.first().copied())?;
            room(hinge).then_some(hinge)?
        } else {
            let best = (0..candidates.len()).max_by(|&a, &b| motion[a].total_cmp(&motion[b]))?;
            room(candidates[best]).then_some(candidates[best])?
        };
        let root = crate::ik::limb_root(rig, mid, &self.locked)?;
        let w = self.world();
        let (a, b, c) = (
            w[root].translation,
            w[mid].translation,
            w[g.effector].translation,
        );
        let axis = (c - a).try_normalize().unwrap_or(DVec3::Y);
        let off = (b - a) - axis * (b - a).dot(axis);
        let side = off
            .try_normalize()
            .unwrap_or_else(|| axis.any_orthonormal_vector());
        let arm = (b - a).length() + (c - b).length();
        Some((mid, b + side * (0.5 * arm).max(1e-3)))
    }

    /// Indices into `goals` of the enabled ones, in solver order.
    #[must_use]
    pub fn enabled_goal_indices(&self) -> Vec<usize> {
        (0..self.goals.len())
            .filter(|&i| self.goals[i].enabled)
            .collect()
    }

    /// Whether every enabled goal is within `tol` of its effector at the current pose.
    #[must_use]
    pub fn goals_met(&self, tol: &Tolerance) -> bool {
        let world = self.world();
        self.goals.iter().filter(|g| g.enabled).all(|g| {
            let dp = (world[g.effector].transform_point3(g.point) - g.position).length();
            dp <= tol.position
        })
    }
}

/// Per candidate joint, how far its origin moves in the null space of goal `g`'s rows (3, or 6
/// for a pose goal) over the chain's `dofs` at pose `q`: the Frobenius norm of the origin's
/// Jacobian times the null-space projector (rig units per radian). Jacobians by central
/// differences of forward kinematics.
fn null_space_motion(
    rig: &Rig,
    q: &[f64],
    g: &GoalEntry,
    rows: usize,
    dofs: &[usize],
    candidates: &[usize],
) -> Vec<f64> {
    use nalgebra::DMatrix;
    const H: f64 = 1e-6;
    let n = dofs.len();
    let mut jg = DMatrix::<f64>::zeros(rows, n);
    let mut jc: Vec<DMatrix<f64>> = vec![DMatrix::zeros(3, n); candidates.len()];
    let mut world = Vec::new();
    let mut qq = q.to_vec();
    let sample = |qq: &[f64], world: &mut Vec<DAffine3>| {
        crate::kinematics::forward_kinematics(rig, qq, world);
        let e = world[g.effector];
        let p = e.transform_point3(g.point);
        let r = DQuat::from_mat3(&e.matrix3.orthonormalize_or_identity());
        let origins: Vec<DVec3> = candidates.iter().map(|&c| world[c].translation).collect();
        (p, r, origins)
    };
    for (col, &d) in dofs.iter().enumerate() {
        qq[d] = q[d] + H;
        let (p1, r1, o1) = sample(&qq, &mut world);
        qq[d] = q[d] - H;
        let (p0, r0, o0) = sample(&qq, &mut world);
        qq[d] = q[d];
        let dp = (p1 - p0) / (2.0 * H);
        let dr = (r1 * r0.inverse()).to_scaled_axis() / (2.0 * H);
        for r in 0..3 {
            jg[(r, col)] = dp[r];
            if rows == 6 {
                jg[(r + 3, col)] = dr[r];
            }
        }
        for (m, (a, b)) in jc.iter_mut().zip(o1.iter().zip(&o0)) {
            let v = (*a - *b) / (2.0 * H);
            for r in 0..3 {
                m[(r, col)] = v[r];
            }
        }
    }
    // the projector onto the null space: I − Σ vᵢvᵢᵀ over the row space's singular vectors
    let svd = jg.svd(false, true);
    let mut projector = DMatrix::<f64>::identity(n, n);
    if let Some(vt) = svd.v_t {
        let top = svd.singular_values.iter().fold(0.0f64, |m, &s| m.max(s));
        for (i, &s) in svd.singular_values.iter().enumerate() {
            if s > 1e-9 * top.max(1e-300) {
                let v = vt.row(i).transpose();
                projector -= &v * v.transpose();
            }
        }
    }
    jc.iter().map(|m| (m * &projector).norm()).collect()
}
