//! `ik-playground export RIG --out OUT [--lock JOINT]… [--joints-only]`: write a rig as glTF —
//! a URDF robot with its meshes for any glTF viewer (and to reload as the same robot), or its
//! joints alone as an `ik-bench/1` chain; `--lock` makes joints fixed where they stand.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use super::open_rig;
use crate::io::files::Outputs;
use crate::io::gltf::export::rig_to_gltf;
use crate::io::gltf::save::{self, posed_local, Container};
use crate::kinematics::{Joint, JointKind, Rig};

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The rig file (.gltf, .glb, .vrm, .urdf), or a built-in rig's name.
    pub rig: PathBuf,
    /// Where to write it: .glb / .vrm (binary) or .gltf (JSON). Never an input.
    #[arg(long)]
    pub out: PathBuf,
    /// A joint to make fixed at its value in the file's pose (repeatable); the joints that mimic
    /// it are fixed with it. A mimic follower cannot be locked alone: lock its leader.
    #[arg(long = "lock", value_name = "JOINT")]
    pub lock: Vec<String>,
    /// Write the joints alone (nodes with their rest transforms and `extras.ik`, no meshes): an
    /// `ik-bench/1` chain a targets file can name, which `verify.py` reads.
    #[arg(long)]
    pub joints_only: bool,
}

pub(super) fn run(a: &ExportArgs, allowed: &[PathBuf]) -> Result<()> {
    let container = Container::of(&a.out)?;
    let source = open_rig(&a.rig, allowed)?;
    let file = &source.file;
    let label = &source.label;
    let mut outputs = Outputs::new(file.inputs.iter().cloned());
    outputs.add(&a.out)?;
    let q = file.pose.clone().unwrap_or_else(|| file.rig.rest_pose());
    let (rig, q) = locked(&file.rig, &q, &a.lock).with_context(|| label.clone())?;
    let bytes = if a.joints_only {
        let doc = rig_to_gltf(&rig, "ik-playground (export)");
        match container {
            Container::Gltf => serde_json::to_vec_pretty(&doc)?,
            Container::Glb => save::glb_bytes(&doc, &[])?,
        }
    } else {
        let (bytes, saved) = save::posed_bytes(
            &source.bytes,
            source.folders.as_ref(),
            label,
            &rig,
            &q,
            container,
        )?;
        for w in &saved.warnings {
            eprintln!("warning: {w}");
        }
        bytes
    };
    outputs.write(&[&bytes])?;
    // said once the work is done, so that a refusal stays one line
    super::tell_warnings(&file.warnings);
    println!(
        "{label}: {} joints, {} DOFs{} -> {}",
        rig.len(),
        rig.dof_count(),
        if a.lock.is_empty() {
            String::new()
        } else {
            format!(", {} locked", file.rig.dof_count() - rig.dof_count())
        },
        a.out.display()
    );
    Ok(())
}

/// `rig` with the joints named in `names` (and their mimic followers) fixed at their values in
/// `q`, and `q` laid out for the new rig. A name that is not a joint, a fixed joint or a mimic
/// follower (which owns no value: its leader is what to lock) is an error.
fn locked(rig: &Rig, q: &[f64], names: &[String]) -> Result<(Rig, Vec<f64>)> {
    let mut lock = vec![false; rig.len()];
    for n in names {
        let i = rig
            .find(n)
            .with_context(|| format!("--lock: the rig has no joint '{}'", n.escape_debug()))?;
        anyhow::ensure!(
            !matches!(rig.joint(i).kind, JointKind::Fixed),
            "--lock: joint '{}' is fixed already",
            n.escape_debug()
        );
        // a follower owns no value; locking it alone would lock nothing
        if let Some(m) = rig.joint(i).kind.mimic() {
            let leader = rig.joint(m.leader).name.escape_debug().to_string();
            anyhow::bail!(
                "--lock: joint '{}' mimics '{leader}': lock '{leader}' instead (its followers \
                 are locked with it)",
                n.escape_debug()
            );
        }
        lock[i] = true;
    }
    for (i, j) in rig.joints().iter().enumerate() {
        if let Some(m) = j.kind.mimic() {
            if lock[m.leader] {
                lock[i] = true;
            }
        }
    }
    let joints: Vec<Joint> = rig
        .joints()
        .iter()
        .enumerate()
        .map(|(i, j)| {
            let mut j = j.clone();
            if lock[i] {
                j.rest = posed_local(rig, i, q);
                j.kind = JointKind::Fixed;
            }
            j
        })
        .collect();
    let new = Rig::new(joints).context("locking joints")?;
    let mut nq = Vec::with_capacity(new.dof_count());
    for i in 0..rig.len() {
        if !lock[i] {
            nq.extend_from_slice(&q[rig.dof_range(i)]);
        }
    }
    Ok((new, nq))
}
