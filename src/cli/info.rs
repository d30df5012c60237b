//! `ik-playground info RIG [--json]`: a rig's joints, kinds, axes, limits, DOFs, skins and
//! candidate effectors.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use serde_json::json;

use super::{escaped, open_rig, printable, MAX_NAME_CHARS};
use crate::ik::DefaultGoal;
use crate::io::RigFile;
use crate::kinematics::{forward_kinematics, JointKind, Rig};

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The rig file (.gltf, .glb, .vrm, .urdf), or a built-in rig's name.
    pub rig: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

fn fmt_axis(a: glam::DVec3) -> String {
    for (v, name) in [
        (glam::DVec3::X, "x"),
        (glam::DVec3::Y, "y"),
        (glam::DVec3::Z, "z"),
    ] {
        if a == v {
            return format!("+{name}");
        }
        if a == -v {
            return format!("-{name}");
        }
    }
    format!("({}, {}, {})", num(a.x), num(a.y), num(a.z))
}

/// A number for the info table: at most 4 decimals, no trailing zeros; from a million up (or
/// not finite) at most six significant digits.
fn num(v: f64) -> String {
    if v.is_nan() || v.abs() >= 1e6 {
        return crate::io::numbers::short(v);
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

fn kind_details(kind: &JointKind) -> (String, String) {
    match kind {
        // the caller names the leader instead of the (metadata-only) limits
        JointKind::Mimic { axis, .. } => (fmt_axis(*axis), "-".into()),
        JointKind::Revolute { axis, limits } | JointKind::Prismatic { axis, limits } => (
            fmt_axis(*axis),
            limits.map_or("unlimited".into(), |l| {
                format!("[{}, {}]", num(l.lo), num(l.hi))
            }),
        ),
        JointKind::Ball { limits } => {
            let mut parts = Vec::new();
            if let Some(s) = limits.swing {
                parts.push(format!("swing ≤ {}", num(s)));
            }
            if let Some(t) = limits.twist {
                parts.push(format!(
                    "twist [{}, {}] about {}",
                    num(t.lo),
                    num(t.hi),
                    fmt_axis(limits.twist_axis)
                ));
            }
            (
                "-".into(),
                if parts.is_empty() {
                    "unlimited".into()
                } else {
                    parts.join(", ")
                },
            )
        }
        JointKind::Fixed | JointKind::Free => ("-".into(), "-".into()),
    }
}

fn joint_json(rig: &Rig, i: usize) -> serde_json::Value {
    let j = rig.joint(i);
    let r = rig.dof_range(i);
    let mut v = json!({
        "index": i,
        "name": j.name,
        "parent": j.parent,
        "kind": j.kind.name(),
        "dofs": [r.start, r.end],
        "source_node": j.source_node,
    });
    match &j.kind {
        JointKind::Revolute { axis, limits } | JointKind::Prismatic { axis, limits } => {
            v["axis"] = json!(axis.to_array());
            v["limits"] = json!(limits.map(|l| [l.lo, l.hi]));
        }
        JointKind::Ball { limits } => {
            v["swing"] = json!(limits.swing);
            v["twist"] = json!(limits.twist.map(|l| [l.lo, l.hi]));
            v["twist_axis"] = json!(limits.twist_axis.to_array());
        }
        JointKind::Mimic {
            axis,
            limits,
            mimic,
            ..
        } => {
            v["axis"] = json!(axis.to_array());
            v["limits"] = json!(limits.map(|l| [l.lo, l.hi]));
            v["mimic"] = crate::io::gltf::export::mimic_json(rig, mimic);
        }
        JointKind::Fixed | JointKind::Free => {}
    }
    v
}

pub(super) fn run(a: &InfoArgs, allowed: &[PathBuf]) -> Result<()> {
    let source = open_rig(&a.rig, allowed)?;
    let file = &source.file;
    let mut out = std::io::stdout().lock();
    let rig = &file.rig;
    // where every joint is at the file's pose, and the window's default goals
    let q = file.pose.clone().unwrap_or_else(|| rig.rest_pose());
    let mut world = Vec::new();
    forward_kinematics(rig, &q, &mut world);
    let goals = source.default_goals();
    if a.json {
        let mut doc = info_json(a, file, &world, &goals);
        if let Some(u) = source.urdf() {
            doc["urdf"] = json!({
                "robot": u.robot,
                "meshes_found": u.meshes_found,
                "meshes_missing": u.meshes_missing,
                "srdf": u.srdf.as_ref().map(|p| p.display().to_string()),
                "links": u.links.iter().map(|(link, node)| json!({"link": link, "node": node})).collect::<Vec<_>>(),
            });
            if let Some(joints) = doc["joints"].as_array_mut() {
                for v in joints {
                    let meta = v["name"].as_str().and_then(|n| u.joint(n));
                    if let Some(m) = meta {
                        v["urdf"] = json!({
                            "type": m.urdf_type,
                            "velocity": m.velocity,
                            "effort": m.effort,
                        });
                    }
                }
            }
        }
        writeln!(out, "{}", serde_json::to_string_pretty(&doc)?)?;
    } else {
        info_text(&mut out, a, file, &world, &goals)?;
        if let Some(u) = source.urdf() {
            writeln!(
                out,
                "URDF robot '{}': {} mesh file(s) found, {} missing{}",
                printable(&u.robot),
                u.meshes_found,
                u.meshes_missing.len(),
                u.srdf.as_ref().map_or(String::new(), |p| format!(
                    "; default goals from {}",
                    escaped(&p.display().to_string())
                ))
            )?;
            urdf_joints_text(&mut out, rig, u)?;
        }
    }
    Ok(())
}

/// The URDF joints that move, with their URDF type, velocity and effort limits.
fn urdf_joints_text(
    out: &mut impl Write,
    rig: &Rig,
    u: &crate::io::urdf::UrdfReport,
) -> Result<()> {
    let moving: Vec<_> = u
        .joints
        .iter()
        .filter(|m| m.urdf_type != "fixed")
        .filter(|m| {
            rig.find(&m.node)
                .is_some_and(|i| !matches!(rig.joint(i).kind, JointKind::Fixed))
        })
        .collect();
    if moving.is_empty() {
        return Ok(());
    }
    writeln!(out, "URDF joints that move (type, velocity, effort):")?;
    let width = moving
        .iter()
        .map(|m| printable(&m.node).chars().count())
        .max()
        .unwrap_or(0);
    for m in moving {
        let unit = if m.urdf_type == "prismatic" {
            ("m/s", "N")
        } else {
            ("rad/s", "N·m")
        };
        let f = |v: Option<f64>, u: &str| v.map_or("-".to_string(), |v| format!("{} {u}", num(v)));
        writeln!(
            out,
            "  {:<width$}  {:<10}  {:<14}  {}",
            printable(&m.node),
            m.urdf_type,
            f(m.velocity, unit.0),
            f(m.effort, unit.1),
        )?;
    }
    Ok(())
}

/// `info --json`: joints (with their origins at the file's pose), default goals, skins,
/// candidate effectors, warnings.
fn info_json(
    a: &InfoArgs,
    file: &RigFile,
    world: &[glam::DAffine3],
    goals: &[DefaultGoal],
) -> serde_json::Value {
    let rig = &file.rig;
    let leaves = rig.leaves();
    let mut joints: Vec<serde_json::Value> = (0..rig.len()).map(|i| joint_json(rig, i)).collect();
    for (j, v) in joints.iter_mut().enumerate() {
        v["origin"] = json!(world[j].translation.to_array());
    }
    let goals: Vec<_> = goals
        .iter()
        .map(|g| {
            json!({
                "effector": rig.joint(g.effector).name,
                "point": world[g.effector].transform_point3(g.point).to_array(),
                "chain_root": rig.joint(g.chain_root).name,
                "role": g.role.name(),
                "enabled": g.enabled,
            })
        })
        .collect();
    let skins: Vec<_> = file
        .skins
        .iter()
        .map(|s| {
            json!({
                "name": s.name,
                "joints": s.joints.iter().map(|&j| rig.joint(j).name.clone()).collect::<Vec<_>>(),
                "skeleton": s.skeleton.map(|j| rig.joint(j).name.clone()),
            })
        })
        .collect();
    let doc = json!({
        "file": a.rig.display().to_string(),
        "joint_count": rig.len(),
        "dof_count": rig.dof_count(),
        "dof_names": rig.dof_names(),
        "joints": joints,
        "goals": goals,
        "skins": skins,
        "effectors": leaves.iter().map(|&j| rig.joint(j).name.clone()).collect::<Vec<_>>(),
        "warnings": file.warnings,
    });
    doc
}

/// `info` as text: a table of the joints, the skins, the candidate effectors, the default goals.
fn info_text(
    out: &mut impl Write,
    a: &InfoArgs,
    file: &RigFile,
    world: &[glam::DAffine3],
    goals: &[DefaultGoal],
) -> Result<()> {
    let rig = &file.rig;
    let leaves = rig.leaves();
    writeln!(
        out,
        "{}: {} joints, {} DOFs, {} skin(s)",
        a.rig.display(),
        rig.len(),
        rig.dof_count(),
        file.skins.len()
    )?;
    // names are at most MAX_NAME_CHARS long as shown (a longer one is cut, with an ellipsis)
    let width = rig
        .joints()
        .iter()
        .map(|j| printable(&j.name).chars().count())
        .max()
        .unwrap_or(4)
        .clamp(4, MAX_NAME_CHARS);
    writeln!(
        out,
        "{:>4}  {:<width$}  {:<9}  {:>7}  {:<8}  {:<40}  parent",
        "#", "name", "kind", "dofs", "axis", "limits"
    )?;
    for (i, j) in rig.joints().iter().enumerate() {
        let r = rig.dof_range(i);
        let dofs = if r.is_empty() {
            "-".to_string()
        } else {
            format!("{}..{}", r.start, r.end)
        };
        let (axis, mut limits) = kind_details(&j.kind);
        if let Some(m) = j.kind.mimic() {
            limits = format!(
                "mimics {} (×{} + {})",
                printable(&rig.joint(m.leader).name),
                num(m.multiplier),
                num(m.offset)
            );
        }
        let parent = j
            .parent
            .map_or("-".to_string(), |p| printable(&rig.joint(p).name));
        writeln!(
            out,
            "{i:>4}  {:<width$}  {:<9}  {dofs:>7}  {axis:<8}  {limits:<40}  {parent}",
            printable(&j.name),
            j.kind.name()
        )?;
    }
    for (k, s) in file.skins.iter().enumerate() {
        let skel = s
            .skeleton
            .map_or("-".to_string(), |j| printable(&rig.joint(j).name));
        writeln!(
            out,
            "skin {k} '{}': {} joints, skeleton {skel}",
            printable(&s.name),
            s.joints.len()
        )?;
    }
    let names: Vec<String> = leaves
        .iter()
        .map(|&j| printable(&rig.joint(j).name))
        .collect();
    writeln!(out, "candidate effectors (leaves): {}", names.join(", "))?;
    for g in goals {
        let p = world[g.effector].transform_point3(g.point);
        writeln!(
            out,
            "default goal: {} on {} at ({}, {}, {}), moving {} down{}",
            g.role.name(),
            printable(&rig.joint(g.effector).name),
            num(p.x),
            num(p.y),
            num(p.z),
            printable(&rig.joint(g.chain_root).name),
            if g.enabled {
                ""
            } else {
                " (off until switched on)"
            }
        )?;
    }
    for w in &file.warnings {
        writeln!(out, "warning: {w}")?;
    }
    Ok(())
}
