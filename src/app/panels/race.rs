//! The race: every method from the same start to the same goals — residual curves together,
//! and a table of who converged, in how many iterations and how many µs.

use egui_plot::{HLine, Legend, Line, Plot, PlotPoints};

use super::residual_plot::{decade_label, decade_spacer, format_mm, hover_label, log_mm};
use crate::app::lab::{method_colour, RaceOutcome, RaceResults, RaceState, RACE_TIMING_REPEATS};

/// Largest iteration cap the window offers.
pub const MAX_RACE_ITERATIONS: usize = 5000;

fn colour(c: crate::render::Srgba) -> egui::Color32 {
    egui::Color32::from_rgb(c[0], c[1], c[2])
}

/// Draws the race window's contents; returns whether *Run race* was clicked (the app starts
/// it: the race runs on copies of the document's pose and never changes the document).
#[must_use]
pub fn show(ui: &mut egui::Ui, state: &mut RaceState, goals: usize) -> bool {
    let run = controls(ui, state, goals);
    let Some(results) = &state.results else {
        ui.label("No race yet.");
        return run;
    };
    ui.separator();
    plot(ui, results);
    ui.separator();
    table(ui, results);
    run
}

/// The iteration cap and *Run race*; returns whether it was clicked.
fn controls(ui: &mut egui::Ui, state: &mut RaceState, goals: usize) -> bool {
    let mut run = false;
    ui.horizontal(|ui| {
        ui.add(
            egui::DragValue::new(&mut state.iterations)
                .range(1..=MAX_RACE_ITERATIONS)
                .speed(1.0)
                .prefix("K = "),
        )
        .on_hover_text("iteration cap of every method");
        let can = goals > 0 && !state.is_running();
        if ui
            .add_enabled(can, egui::Button::new("Run race"))
            .on_hover_text(
                "every method from the current pose to the current goals, on copies (the rig does not move)",
            )
            .on_disabled_hover_text(if goals == 0 {
                "no enabled goals to race to"
            } else {
                "a race is running"
            })
            .clicked()
        {
            run = true;
        }
        if state.is_running() {
            ui.spinner();
            ui.label("racing…");
        }
    });
    ui.weak(format!(
        "From the current pose to the current goals, up to K iterations each; µs: the fastest of \
         {RACE_TIMING_REPEATS} separate ik::solve calls (no restarts) from the same start."
    ));
    run
}

/// Every method's residual curve, the tolerance dashed.
fn plot(ui: &mut egui::Ui, results: &RaceResults) {
    let tol = results.tolerance_mm;
    Plot::new("race plot")
        .height(220.0)
        .legend(Legend::default().follow_insertion_order(true))
        .x_axis_label("iteration")
        .y_grid_spacer(decade_spacer)
        .y_axis_formatter(decade_label)
        .label_formatter(hover_label)
        .include_x(0.0)
        .include_y(log_mm(tol) - 0.5)
        .allow_scroll(false)
        .show(ui, |plot| {
            plot.hline(
                HLine::new("", log_mm(tol))
                    .color(egui::Color32::from_rgb(120, 200, 120))
                    .style(egui_plot::LineStyle::dashed_loose()),
            );
            for (i, e) in results.entries.iter().enumerate() {
                if let Some(run) = e.run() {
                    let pts: PlotPoints = run
                        .curve
                        .iter()
                        .enumerate()
                        .map(|(k, &mm)| [k as f64, log_mm(mm)])
                        .collect();
                    plot.line(
                        Line::new(e.method.name(), pts)
                            .color(colour(method_colour(i)))
                            .width(1.8),
                    );
                }
            }
        });
    ui.label(format!(
        "{} goal(s), K = {}, tolerance {} (dashed); race took {:.0} ms",
        results.goals,
        results.iterations,
        format_mm(tol),
        results.elapsed_ms
    ));
}

/// Who converged, in how many iterations and µs, and the final residual.
fn table(ui: &mut egui::Ui, results: &RaceResults) {
    // a narrow window scrolls the table rather than growing over what lies beside it
    egui::ScrollArea::horizontal()
        .id_salt("race table scroll")
        .show(ui, |ui| table_grid(ui, results));
}

fn table_grid(ui: &mut egui::Ui, results: &RaceResults) {
    egui::Grid::new("race table")
        .striped(true)
        .num_columns(5)
        .show(ui, |ui| {
            for h in [
                "method",
                "converged",
                "iterations",
                "µs to converge",
                "final residual",
            ] {
                ui.strong(h);
            }
            ui.end_row();
            for (i, e) in results.entries.iter().enumerate() {
                match &e.outcome {
                    RaceOutcome::Ran(r) => {
                        ui.colored_label(colour(method_colour(i)), e.method.name())
                            .on_hover_text(e.method.description());
                        ui.label(if r.converged { "yes" } else { "no" });
                        ui.label(match (r.iterations, r.stalled_at) {
                            (Some(n), _) => n.to_string(),
                            (None, Some(n)) => format!("stalled after {n}"),
                            (None, None) => format!("> {}", results.iterations),
                        });
                        let us = match r.solve_us {
                            Some(us) => format!("{us:.1}"),
                            None => "–".into(),
                        };
                        ui.label(us).on_hover_text(format!(
                            "timed ik::solve: {} in {} iterations",
                            if r.solve_converged {
                                "converged"
                            } else {
                                "not converged"
                            },
                            r.solve_iterations
                        ));
                        let fin = if r.final_orientation > 0.0 {
                            format!(
                                "{} / {:.1e} rad",
                                format_mm(r.final_mm),
                                r.final_orientation
                            )
                        } else {
                            format_mm(r.final_mm)
                        };
                        ui.label(fin);
                    }
                    RaceOutcome::Unsupported(why) | RaceOutcome::Failed(why) => {
                        ui.add_enabled(false, egui::Label::new(e.method.name()))
                            .on_disabled_hover_text(why.as_str());
                        let what = if matches!(e.outcome, RaceOutcome::Unsupported(_)) {
                            "unsupported"
                        } else {
                            "failed"
                        };
                        ui.add_enabled(false, egui::Label::new(what));
                        ui.add_enabled(false, egui::Label::new(why.as_str()).truncate())
                            .on_disabled_hover_text(why.as_str());
                        ui.label("");
                        ui.label("");
                    }
                }
                ui.end_row();
            }
        });
}
