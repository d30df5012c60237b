//! The joint inspector: kind, axis, limits and a slider per DOF with live FK.

use glam::DVec3;

use crate::app::command::Command;
use crate::app::document::{Document, Selection};
use crate::kinematics::{BallLimits, JointKind, Limits};

const DEG: f64 = 180.0 / std::f64::consts::PI;

fn axis_name(a: DVec3) -> &'static str {
    if a == DVec3::X {
        "+x"
    } else if a == DVec3::Y {
        "+y"
    } else if a == DVec3::Z {
        "+z"
    } else if a == -DVec3::X {
        "-x"
    } else if a == -DVec3::Y {
        "-y"
    } else if a == -DVec3::Z {
        "-z"
    } else {
        "custom"
    }
}

/// Draws the inspector for the selected joint. `dragging` receives the joint whose slider is
/// being dragged (the app holds it still for IK meanwhile).
pub fn show(
    ui: &mut egui::Ui,
    doc: &Document,
    out: &mut Vec<Command>,
    dragging: &mut Option<usize>,
) {
    ui.heading("Joint");
    let Selection::Joint(i) = doc.selection else {
        ui.label("Select a joint in the outliner or the viewport.");
        if ui.button("Reset pose to rest").clicked() {
            out.push(Command::ResetPose);
        }
        return;
    };
    let rig = doc.rig();
    let joint = rig.joint(i);
    ui.label(egui::RichText::new(&joint.name).strong());
    if let Some(p) = joint.parent {
        ui.label(format!("parent: {}", rig.joint(p).name));
    }
    if let Some(meta) = doc.urdf.as_ref().and_then(|u| u.joint(&joint.name)) {
        ui.label(urdf_text(meta)).on_hover_text(
            "the URDF joint's type and its <limit> velocity and effort (kept as metadata)",
        );
    }

    let kind = joint.kind.clone();
    if let Some(m) = kind.mimic() {
        // a follower's kind, axis and limits come with its coupling: shown, not edited
        ui.label(format!("kind: {} (mimic)", kind.name()));
        if let Some(a) = kind.axis() {
            ui.label(format!(
                "axis: {} [{:.3}, {:.3}, {:.3}]",
                axis_name(a),
                a.x,
                a.y,
                a.z
            ));
        }
        ui.label(mimic_text(doc, m));
        follower_value(ui, doc, i, &kind, m);
        joint_actions(ui, doc, i, out);
        return;
    }
    let leads = !rig.followers(i).is_empty();
    ui.add_enabled_ui(!leads, |ui| kind_menu(ui, doc, i, &kind, out))
        .response
        .on_disabled_hover_text(format!(
            "leads {} mimic follower(s): it stays a pin or prism",
            rig.followers(i).len()
        ));
    if let JointKind::Revolute { axis, limits } | JointKind::Prismatic { axis, limits } = &kind {
        let revolute = matches!(kind, JointKind::Revolute { .. });
        axis_and_limits(ui, i, revolute, *axis, *limits, out);
    }
    if let JointKind::Ball { limits } = &kind {
        ball_limits(ui, i, *limits, out);
    }
    dof_sliders(ui, doc, i, &kind, out, dragging);
    joint_actions(ui, doc, i, out);
}

/// `mimics <leader> (×m + o)`.
/// "URDF continuous · 2.6 rad/s · 12 N·m".
fn urdf_text(meta: &crate::io::urdf::UrdfJointInfo) -> String {
    let (v, f) = if meta.urdf_type == "prismatic" {
        ("m/s", "N")
    } else {
        ("rad/s", "N·m")
    };
    let mut t = format!("URDF {}", meta.urdf_type);
    if let Some(x) = meta.velocity {
        t.push_str(&format!(" · {x} {v}"));
    }
    if let Some(x) = meta.effort {
        t.push_str(&format!(" · {x} {f}"));
    }
    t
}

fn mimic_text(doc: &Document, m: crate::kinematics::Mimic) -> String {
    let rig = doc.rig();
    let leader = rig.joints().get(m.leader).map_or("?", |j| j.name.as_str());
    format!("mimics {leader} (×{} + {})", m.multiplier, m.offset)
}

/// A follower's value: a disabled slider at its derived value, labelled with its coupling.
fn follower_value(
    ui: &mut egui::Ui,
    doc: &Document,
    i: usize,
    kind: &JointKind,
    m: crate::kinematics::Mimic,
) {
    let rig = doc.rig();
    ui.separator();
    let angular = kind.motion() == Some(crate::kinematics::Motion::Revolute);
    let scale = if angular { DEG } else { 1.0 };
    let mut v = rig.joint_value(i, &doc.q).unwrap_or(0.0) * scale;
    let (lo, hi) = match kind.limits() {
        Some(l) => (l.lo.min(v / scale), l.hi.max(v / scale)),
        None if angular => (-std::f64::consts::PI, std::f64::consts::PI),
        None => (-1.0, 1.0),
    };
    let name = format!("{} value", rig.joint(i).name);
    let suffix = if angular { "°" } else { "" };
    let text = mimic_text(doc, m);
    ui.add_enabled_ui(false, |ui| {
        super::rate_slider(ui, &mut v, lo * scale..=hi * scale, 1.0, &name, suffix)
    })
    .response
    .on_disabled_hover_text(text);
}

/// The kind menu; a new kind keeps the axis (and a ball twists about the bone).
fn kind_menu(
    ui: &mut egui::Ui,
    doc: &Document,
    i: usize,
    kind: &JointKind,
    out: &mut Vec<Command>,
) {
    let rig = doc.rig();
    let current_axis = kind.axis().unwrap_or(DVec3::Z);
    let mut chosen = kind.name();
    egui::ComboBox::from_label("kind")
        .selected_text(chosen)
        .show_ui(ui, |ui| {
            for k in ["fixed", "revolute", "prismatic", "ball", "free"] {
                ui.selectable_value(&mut chosen, k, k);
            }
        });
    if chosen != kind.name() {
        let new = match chosen {
            "revolute" => JointKind::Revolute {
                axis: current_axis,
                limits: None,
            },
            "prismatic" => JointKind::Prismatic {
                axis: current_axis,
                limits: None,
            },
            "ball" => JointKind::Ball {
                limits: BallLimits {
                    twist_axis: rig.bone_direction(i),
                    ..BallLimits::FREE
                },
            },
            "free" => JointKind::Free,
            _ => JointKind::Fixed,
        };
        out.push(Command::SetJointKind {
            joint: i,
            kind: new,
        });
    }
}

/// A pin's or prism's axis (the six world axes, or typed) and limits.
fn axis_and_limits(
    ui: &mut egui::Ui,
    i: usize,
    revolute: bool,
    axis: DVec3,
    limits: Option<Limits>,
    out: &mut Vec<Command>,
) {
    let make = |axis: DVec3, limits: Option<Limits>| {
        if revolute {
            JointKind::Revolute { axis, limits }
        } else {
            JointKind::Prismatic { axis, limits }
        }
    };
    ui.horizontal(|ui| {
        ui.label("axis");
        for (name, a) in [
            ("x", DVec3::X),
            ("y", DVec3::Y),
            ("z", DVec3::Z),
            ("-x", -DVec3::X),
            ("-y", -DVec3::Y),
            ("-z", -DVec3::Z),
        ] {
            if ui.selectable_label(axis == a, name).clicked() && axis != a {
                out.push(Command::SetJointKind {
                    joint: i,
                    kind: make(a, limits),
                });
            }
        }
    });
    let mut custom = axis.to_array();
    ui.horizontal(|ui| {
        ui.label(if axis_name(axis) == "custom" {
            "custom"
        } else {
            "exact"
        });
        let mut changed = false;
        for c in &mut custom {
            changed |= ui
                .add(egui::DragValue::new(c).speed(0.01).range(-1.0..=1.0))
                .changed();
        }
        let v = DVec3::from_array(custom);
        if changed && v.length() > 1e-6 {
            out.push(Command::SetJointKind {
                joint: i,
                kind: make(v.normalize(), limits),
            });
        }
    });
    let mut limited = limits.is_some();
    let (scale, unit) = if revolute { (DEG, "°") } else { (1.0, "") };
    if ui.checkbox(&mut limited, "limited").changed() {
        let l = limited.then(|| {
            if revolute {
                Limits {
                    lo: -std::f64::consts::PI,
                    hi: std::f64::consts::PI,
                }
            } else {
                Limits { lo: -0.5, hi: 0.5 }
            }
        });
        out.push(Command::SetJointKind {
            joint: i,
            kind: make(axis, l),
        });
    }
    if let Some(l) = limits {
        let (mut lo, mut hi) = (l.lo * scale, l.hi * scale);
        ui.horizontal(|ui| {
            ui.label("limits");
            let a = ui
                .add(egui::DragValue::new(&mut lo).speed(0.5).suffix(unit))
                .changed();
            let b = ui
                .add(egui::DragValue::new(&mut hi).speed(0.5).suffix(unit))
                .changed();
            if (a || b) && lo <= hi {
                out.push(Command::SetJointKind {
                    joint: i,
                    kind: make(
                        axis,
                        Some(Limits {
                            lo: lo / scale,
                            hi: hi / scale,
                        }),
                    ),
                });
            }
        });
    }
}

/// A ball's swing cone and twist range.
fn ball_limits(ui: &mut egui::Ui, i: usize, limits: BallLimits, out: &mut Vec<Command>) {
    let mut l = limits;
    let mut changed = false;
    let mut swing_on = l.swing.is_some();
    ui.horizontal(|ui| {
        changed |= ui.checkbox(&mut swing_on, "swing cone").changed();
        let mut s = l.swing.unwrap_or(std::f64::consts::FRAC_PI_2) * DEG;
        if swing_on {
            changed |= ui
                .add(egui::DragValue::new(&mut s).range(0.0..=180.0).suffix("°"))
                .changed();
        }
        l.swing = swing_on.then_some(s / DEG);
    });
    let mut twist_on = l.twist.is_some();
    ui.horizontal(|ui| {
        changed |= ui.checkbox(&mut twist_on, "twist").changed();
        let t = l.twist.unwrap_or(Limits { lo: -1.0, hi: 1.0 });
        let (mut lo, mut hi) = (t.lo * DEG, t.hi * DEG);
        if twist_on {
            changed |= ui
                .add(
                    egui::DragValue::new(&mut lo)
                        .range(-180.0..=0.0)
                        .suffix("°"),
                )
                .changed();
            changed |= ui
                .add(egui::DragValue::new(&mut hi).range(0.0..=180.0).suffix("°"))
                .changed();
        }
        l.twist = twist_on.then_some(Limits {
            lo: lo / DEG,
            hi: hi / DEG,
        });
    });
    ui.label(format!("twist axis {}", axis_name(l.twist_axis)));
    if changed {
        out.push(Command::SetJointKind {
            joint: i,
            kind: JointKind::Ball { limits: l },
        });
    }
}

/// One slider (and a typed field) per DOF: at most 1° (or a 400th of a prism's travel) per
/// pixel, finer with Shift. `dragging` receives the joint whose slider is held.
fn dof_sliders(
    ui: &mut egui::Ui,
    doc: &Document,
    i: usize,
    kind: &JointKind,
    out: &mut Vec<Command>,
    dragging: &mut Option<usize>,
) {
    let rig = doc.rig();
    let joint = rig.joint(i);
    ui.separator();
    let range = rig.dof_range(i);
    if range.is_empty() {
        ui.label("no degrees of freedom");
    }
    let labels: &[&str] = match *kind {
        JointKind::Ball { .. } => &["rot x", "rot y", "rot z"],
        JointKind::Free => &["move x", "move y", "move z", "rot x", "rot y", "rot z"],
        _ => &["value"],
    };
    for (k, dof) in range.clone().enumerate() {
        let angular = match *kind {
            JointKind::Revolute { .. } | JointKind::Ball { .. } => true,
            JointKind::Free => k >= 3,
            _ => false,
        };
        let (lo, hi) = match (kind, kind.limits()) {
            (_, Some(l)) => (l.lo, l.hi),
            (_, None) if angular => (-std::f64::consts::PI, std::f64::consts::PI),
            _ => (-1.0, 1.0),
        };
        let scale = if angular { DEG } else { 1.0 };
        let mut v = doc.q[dof] * scale;
        let name = format!(
            "{} {}",
            joint.name,
            labels.get(k).copied().unwrap_or("value")
        );
        // at most 1° (or a 400th of a prism's travel) per pixel, finer with Shift
        let rate = if angular { 1.0 } else { (hi - lo) / 400.0 };
        let suffix = if angular { "°" } else { "" };
        let r = ui
            .horizontal(|ui| {
                let mut typed = v;
                let t = ui.add(
                    egui::DragValue::new(&mut typed)
                        .range(lo * scale..=hi * scale)
                        .speed(rate)
                        .max_decimals(3)
                        .suffix(suffix),
                );
                let mut r =
                    super::rate_slider(ui, &mut v, lo * scale..=hi * scale, rate, &name, suffix);
                if t.changed() {
                    v = typed;
                    r.mark_changed();
                }
                r
            })
            .inner;
        if r.dragged() || r.has_focus() {
            *dragging = Some(i);
        }
        if r.changed() {
            out.push(Command::SetDof {
                dof,
                value: v / scale,
            });
        }
    }
}

/// Reset the pose, lock the joint, add a goal on it.
fn joint_actions(ui: &mut egui::Ui, doc: &Document, i: usize, out: &mut Vec<Command>) {
    ui.horizontal(|ui| {
        if ui.button("Reset pose to rest").clicked() {
            out.push(Command::ResetPose);
        }
        let locked = doc.locked[i];
        if ui.button(if locked { "Unlock" } else { "Lock" }).clicked() {
            out.push(Command::SetLocked {
                joint: i,
                locked: !locked,
            });
        }
        if ui
            .button("Add goal")
            .on_hover_text("make this joint an effector")
            .clicked()
        {
            out.push(Command::AddGoal { effector: i });
        }
    });
}
