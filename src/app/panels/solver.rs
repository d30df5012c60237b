//! Solver settings: method (greyed out where it cannot solve the current goals, with the
//! reason), iterations per frame, the chosen method's own parameters, tolerance; play / pause /
//! step.

use crate::app::command::Command;
use crate::app::document::Document;
use crate::app::SolverSettings;
use crate::ik::{Damping, JtStepRule, Method, Problem, SolverParams};

/// The most iterations per frame the panel offers.
pub const MAX_ITERATIONS_PER_FRAME: usize = 200;

/// Why each of `names` cannot solve the document's current goals (`None`: it can). Built per
/// call, so the panel asks only for what it shows: the chosen method every frame, the others
/// while the method list is open.
fn refusals(doc: &Document, settings: &SolverSettings, methods: &[Method]) -> Vec<Option<String>> {
    let goals = doc.solver_goals();
    if goals.is_empty() {
        return vec![None; methods.len()];
    }
    let problem = Problem {
        rig: doc.rig(),
        goals: &goals,
        locked: &doc.locked,
        tolerance: settings.tolerance(),
    };
    methods
        .iter()
        .map(|&m| {
            settings
                .params
                .build(m)
                .check(&problem)
                .err()
                .map(|e| e.to_string())
        })
        .collect()
}

/// A logarithmic slider for a positive parameter, with its tooltip.
fn log_slider(
    ui: &mut egui::Ui,
    value: &mut f64,
    range: std::ops::RangeInclusive<f64>,
    text: &str,
    tip: &str,
) {
    ui.add(egui::Slider::new(value, range).logarithmic(true).text(text))
        .on_hover_text(tip);
}

/// A linear slider, with its tooltip.
fn slider(
    ui: &mut egui::Ui,
    value: &mut f64,
    range: std::ops::RangeInclusive<f64>,
    text: &str,
    tip: &str,
) {
    ui.add(egui::Slider::new(value, range).text(text))
        .on_hover_text(tip);
}

const ORIENTATION_TIP: &str =
    "weight of orientation errors against position errors (metres per radian), for pose goals; jt, sdls and dls default to 0.1, the ratio of the default tolerances (0.01 mm per 1e-4 rad), since their steps depend on how the two are scaled; lm and pinv to 1";

const CLAMPING_TIP: &str = "when a step would push a joint further out through the limit it sits on, freeze that joint and compute the step again without it, so the other joints make up for it (Baerlocher & Boulic)";

/// The parameters of `method`.
fn method_params(ui: &mut egui::Ui, method: Method, p: &mut SolverParams) {
    match method {
        Method::Lm => lm_params(ui, p),
        Method::Dls => dls_params(ui, p),
        Method::Jt => jt_params(ui, p),
        Method::Pinv => pinv_params(ui, p),
        Method::Sdls => sdls_params(ui, p),
        Method::Ccd => {
            ui.checkbox(&mut p.ccd_extrapolate, "extrapolate")
                .on_hover_text("jump along the last two sweeps when their steps line up and shrink (CCD's slow tail)");
        }
        Method::Fabrik => {
            ui.checkbox(&mut p.fabrik_extrapolate, "extrapolate")
                .on_hover_text(
                    "jump along the last two iterations when their steps line up and shrink",
                );
        }
        Method::TwoBone => {
            ui.weak("No parameters: the chain comes from the goal's effector; a pole goal (the pole button in Goals) picks the elbow's side.");
        }
    }
}

/// The parameters of `lm`.
fn lm_params(ui: &mut egui::Ui, p: &mut SolverParams) {
    log_slider(
        ui,
        &mut p.lm.initial_damping,
        1e-6..=1.0,
        "initial damping",
        "λ relative to the Jacobian's scale when a search starts; it then adapts (gain-ratio rule)",
    );
    slider(
        ui,
        &mut p.lm.rest_bias,
        0.0..=1.0,
        "rest bias",
        "pull towards the rest pose in the null space of the goals, so redundant chains stay natural (0 = off; on, each iteration takes the task-priority step)",
    );
    slider(
        ui,
        &mut p.lm.max_step,
        0.05..=3.0,
        "max step",
        "largest change of any joint in one iteration (rad, or m for prisms)",
    );
    ui.checkbox(&mut p.lm.line_search, "line search")
        .on_hover_text(
            "after a refused step, try once the minimiser of the cost parabola along it",
        );
    ui.checkbox(&mut p.lm.scale_columns, "Marquardt scaling")
        .on_hover_text(
            "damp λ·diag(JᵀJ) instead of λ·I: every joint damped alike whatever its lever arm",
        );
    log_slider(
        ui,
        &mut p.lm.orientation_weight,
        0.01..=10.0,
        "orientation weight",
        ORIENTATION_TIP,
    );
}

/// The parameters of `dls`.
fn dls_params(ui: &mut egui::Ui, p: &mut SolverParams) {
    let mut adaptive = matches!(p.dls.damping, Damping::Adaptive { .. });
    ui.horizontal(|ui| {
        ui.radio_value(&mut adaptive, true, "adaptive λ")
            .on_hover_text("λ is 0 away from singularities and grows as the smallest singular value falls below the threshold; it fades again as the residual falls below the threshold (fast convergence next to a solution)");
        ui.radio_value(&mut adaptive, false, "fixed λ")
            .on_hover_text("the same λ everywhere: robust, but slow near solutions");
    });
    match (&mut p.dls.damping, adaptive) {
        (Damping::Adaptive { max, threshold }, true) => {
            log_slider(ui, max, 1e-4..=1.0, "λ max", "damping at a singularity (m)");
            log_slider(
                ui,
                threshold,
                1e-4..=1.0,
                "threshold",
                "smallest singular value below which damping starts",
            );
        }
        (Damping::Fixed(l), false) => {
            log_slider(ui, l, 1e-4..=1.0, "λ", "the damping (m)");
        }
        (d, true) => *d = crate::ik::DlsSettings::default().damping,
        (d, false) => *d = Damping::Fixed(0.05),
    }
    slider(
        ui,
        &mut p.dls.null_space_gain,
        0.0..=1.0,
        "null-space gain",
        "secondary task in the null space: keep joints away from their limits and balls near rest (0 = off)",
    );
    slider(
        ui,
        &mut p.dls.max_step,
        0.05..=2.0,
        "max step",
        "largest change of any joint in one iteration",
    );
    log_slider(
        ui,
        &mut p.dls.orientation_weight,
        0.01..=10.0,
        "orientation weight",
        ORIENTATION_TIP,
    );
    ui.checkbox(&mut p.dls.clamping_loop, "clamping loop")
        .on_hover_text(CLAMPING_TIP);
}

/// The parameters of `jt`.
fn jt_params(ui: &mut egui::Ui, p: &mut SolverParams) {
    slider(
        ui,
        &mut p.jt.max_step,
        0.05..=2.0,
        "max step",
        "largest change of any joint in one iteration; the step length itself minimises the linear model",
    );
    log_slider(
        ui,
        &mut p.jt.orientation_weight,
        0.01..=10.0,
        "orientation weight",
        ORIENTATION_TIP,
    );
    let rules = [
        (JtStepRule::ConjugateGradient, "conjugate directions", "Jᵀe plus a multiple of the last step (Hestenes–Stiefel β⁺), then the step that minimises the linear model along it: remembers the valley's direction instead of zig-zagging across it — a quadratic is finished in as many iterations as there are joints (falls back to plain steepest descent when refused; the default)"),
        (JtStepRule::BarzilaiBorwein, "Barzilai–Borwein", "step length sᵀy/yᵀy from the last step and the change of the gradient it caused: a secant estimate of the curvature, far faster than the model step along ill-conditioned valleys (falls back to the model's step when refused)"),
        (JtStepRule::DaiYuan, "Dai–Yuan", "two model (Cauchy) steps, then two of Yuan's steps built from the last two: monotone, a little faster than Barzilai–Borwein on pose goals, but slower to settle when the goal is out of reach"),
        (JtStepRule::Model, "model minimiser", "the step length that minimises the linear model along Jᵀe (Buss): plain steepest descent, linear convergence"),
    ];
    let current = rules
        .iter()
        .find(|r| r.0 == p.jt.step_rule)
        .map_or("", |r| r.1);
    egui::ComboBox::from_label("step rule")
        .selected_text(current)
        .show_ui(ui, |ui| {
            for (rule, name, tip) in rules {
                ui.selectable_value(&mut p.jt.step_rule, rule, name)
                    .on_hover_text(tip);
            }
        })
        .response
        .on_hover_text("which way and how far to go from Jᵀe in each iteration");
    ui.checkbox(&mut p.jt.clamping_loop, "clamping loop")
        .on_hover_text(CLAMPING_TIP);
}

/// The parameters of `pinv`.
fn pinv_params(ui: &mut egui::Ui, p: &mut SolverParams) {
    log_slider(
        ui,
        &mut p.pinv.cutoff,
        1e-8..=1e-1,
        "σ cut-off",
        "singular values below this fraction of the largest count as zero (larger: steadier near singularities, less exact)",
    );
    slider(
        ui,
        &mut p.pinv.null_space_gain,
        0.0..=1.0,
        "null-space gain",
        "secondary task in the null space I − J⁺J: joint-limit avoidance and balls towards rest (0 = off)",
    );
    slider(
        ui,
        &mut p.pinv.max_step,
        0.05..=2.0,
        "max step",
        "largest change of any joint in one iteration",
    );
    log_slider(
        ui,
        &mut p.pinv.orientation_weight,
        0.01..=10.0,
        "orientation weight",
        ORIENTATION_TIP,
    );
    ui.checkbox(&mut p.pinv.clamping_loop, "clamping loop")
        .on_hover_text(CLAMPING_TIP);
    ui.add(egui::Slider::new(&mut p.pinv.nonmonotone, 1..=10).text("non-monotone memory"))
        .on_hover_text("a step is accepted when it lowers the worst of the last N costs, not necessarily the current one (Grippo, Lampariello & Lucidi): it lets the pseudo-inverse out of a two-cycle next to a singular pose; the solve still ends on the best pose it saw (1 = monotone, 2 = the default). It acts within a solve (the race's timings, the CLI's bench and solve); the chase here, and track, take budgeted steps, which are monotone so that they settle on an unreachable goal");
}

/// The parameters of `sdls`.
fn sdls_params(ui: &mut egui::Ui, p: &mut SolverParams) {
    slider(
        ui,
        &mut p.sdls.gamma_max,
        0.05..=std::f64::consts::PI,
        "γ max",
        "largest joint change per singular direction and step (π/4 in Buss & Kim)",
    );
    log_slider(
        ui,
        &mut p.sdls.orientation_weight,
        0.01..=10.0,
        "orientation weight",
        ORIENTATION_TIP,
    );
    ui.checkbox(&mut p.sdls.clamping_loop, "clamping loop")
        .on_hover_text(CLAMPING_TIP);
    slider(
        ui,
        &mut p.sdls.nonmonotone_eta,
        0.0..=0.99,
        "non-monotone η",
        "a step is accepted when it lowers a running average of the costs so far, not necessarily the current one (Zhang & Hager; η is how slowly older costs fade from it): it lets SDLS's clamped steps rise a little on the way rather than pressing a chain into a joint-limit corner early; the solve still ends on the best pose it saw (0 = monotone, 0.85 = the default). It acts within a solve (the race's timings, the CLI's bench and solve); the chase here, and track, take budgeted steps, which are monotone so that they settle on an unreachable goal",
    );
}

/// Draws the solver panel.
pub fn show(ui: &mut egui::Ui, settings: &SolverSettings, doc: &Document, out: &mut Vec<Command>) {
    ui.heading("Solver");
    let mut s = settings.clone();
    egui::ComboBox::from_label("method")
        .selected_text(s.method.name())
        .show_ui(ui, |ui| {
            let refused = refusals(doc, settings, &Method::ALL);
            for (m, why) in Method::ALL.into_iter().zip(&refused) {
                let tip = match why {
                    Some(w) => format!("{}\n\ncannot solve these goals: {w}", m.description()),
                    None => m.description().to_string(),
                };
                ui.add_enabled_ui(why.is_none(), |ui| {
                    ui.selectable_value(&mut s.method, m, m.name())
                        .on_hover_text(tip.as_str())
                        .on_disabled_hover_text(tip.as_str());
                });
            }
        })
        .response
        .on_hover_text(settings.method.description());
    if let Some(Some(why)) = refusals(doc, settings, &[settings.method]).pop() {
        ui.colored_label(
            egui::Color32::from_rgb(230, 150, 60),
            format!("{} cannot solve these goals: {why}", settings.method),
        );
    }
    ui.add(
        egui::Slider::new(&mut s.iterations_per_frame, 1..=MAX_ITERATIONS_PER_FRAME)
            .logarithmic(true)
            .text("iterations / frame"),
    )
    .on_hover_text("IK iterations run each frame while a goal is not met");
    let method = s.method;
    method_params(ui, method, &mut s.params);
    ui.add(
        egui::Slider::new(&mut s.tolerance_mm, 0.001..=10.0)
            .logarithmic(true)
            .suffix(" mm")
            .text("tolerance"),
    )
    .on_hover_text("a goal counts as reached within this distance");
    if ui
        .small_button("defaults")
        .on_hover_text("this method's parameters back to their defaults")
        .clicked()
    {
        let d = SolverParams::default();
        match method {
            Method::Lm => s.params.lm = d.lm,
            Method::Dls => s.params.dls = d.dls,
            Method::Jt => s.params.jt = d.jt,
            Method::Pinv => s.params.pinv = d.pinv,
            Method::Sdls => s.params.sdls = d.sdls,
            Method::Ccd => s.params.ccd_extrapolate = d.ccd_extrapolate,
            Method::Fabrik => s.params.fabrik_extrapolate = d.fabrik_extrapolate,
            Method::TwoBone => {}
        }
    }
    if s != *settings {
        out.push(Command::SetSolverSettings(s));
    }
    ui.horizontal(|ui| {
        if settings.playing {
            if ui
                .button("Pause")
                .on_hover_text("stop chasing the goals")
                .clicked()
            {
                out.push(Command::SetPlaying(false));
            }
        } else if ui
            .button("Play")
            .on_hover_text("chase the goals every frame")
            .clicked()
        {
            out.push(Command::SetPlaying(true));
        }
        if ui
            .add_enabled(!settings.playing, egui::Button::new("Step"))
            .on_hover_text("one frame's iterations")
            .clicked()
        {
            out.push(Command::StepOnce);
        }
    });
}
