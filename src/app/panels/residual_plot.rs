//! The live residual plot: the chase's largest position error per iteration (log scale), the
//! last [`crate::app::lab::HISTORY_LEN`] iterations.

use egui_plot::{GridInput, GridMark, HLine, HoverPosition, Legend, Line, Plot, PlotPoints};

use crate::app::lab::{ResidualHistory, PLOT_FLOOR_MM};

/// The largest residual the plots draw (1e30 mm): larger ones, and infinities, sit on it.
pub const PLOT_CEILING_MM: f64 = 1e30;

/// The most grid lines an axis gets, whatever its range.
const MAX_MARKS: f64 = 100.0;

/// `log10` of a residual in mm, floored at [`PLOT_FLOOR_MM`] (exact zeros have no logarithm)
/// and capped at [`PLOT_CEILING_MM`]; NaN reads as the floor.
#[must_use]
pub fn log_mm(mm: f64) -> f64 {
    if mm.is_nan() {
        return PLOT_FLOOR_MM.log10();
    }
    mm.clamp(PLOT_FLOOR_MM, PLOT_CEILING_MM).log10()
}

/// Formats a residual in mm compactly: `12 mm`, `0.35 mm`, `1e-4 mm`.
#[must_use]
pub fn format_mm(mm: f64) -> String {
    if !mm.is_finite() {
        "–".into()
    } else if mm >= 10.0 {
        format!("{mm:.0} mm")
    } else if mm >= 0.01 {
        format!("{mm:.2} mm")
    } else {
        format!("{mm:.1e} mm")
    }
}

/// Grid of a log10 axis: a line every 1, 2, 5, 10, … decades, as close as leaves room for a
/// label at each (about 30 points apart).
pub fn decade_spacer(input: GridInput) -> Vec<GridMark> {
    let (lo, hi) = input.bounds;
    if !(lo.is_finite() && hi.is_finite() && hi > lo) {
        return Vec::new();
    }
    // `base_step_size` is the plot's smallest grid step: 8 points' worth of plot units
    let per_label = input.base_step_size.abs() * 30.0 / 8.0;
    // never more than MAX_MARKS lines, however wide the range (a zoomed-out or runaway plot)
    let per_label = per_label.max((hi - lo) / MAX_MARKS);
    let mut k = 1.0;
    while k < per_label {
        // 1, 2, 5, 10, 20, 50, …
        let m = k / 10f64.powf(k.log10().floor());
        k *= if (m - 2.0).abs() < 1e-9 { 2.5 } else { 2.0 };
        if !k.is_finite() {
            return Vec::new();
        }
    }
    let (first, last) = ((lo / k).ceil(), (hi / k).floor());
    if !(first.is_finite() && last.is_finite()) || last - first > 2.0 * MAX_MARKS {
        return Vec::new();
    }
    let (first, last) = (first as i64, last as i64);
    (first..=last)
        .map(|i| GridMark {
            value: i as f64 * k,
            step_size: k,
        })
        .collect()
}

/// Axis labels of a log10 axis: only at whole decades, as `10^k` mm.
pub fn decade_label(mark: GridMark, _range: &std::ops::RangeInclusive<f64>) -> String {
    let v = mark.value;
    if (v - v.round()).abs() > 1e-6 {
        return String::new();
    }
    let k = v.round() as i32;
    match k {
        0 => "1 mm".into(),
        1 => "10 mm".into(),
        2 => "100 mm".into(),
        -1 => "0.1 mm".into(),
        -2 => "0.01 mm".into(),
        _ => format!("1e{k} mm"),
    }
}

/// The hover text of the log-scale residual plots: method (if named), iteration, residual.
pub fn hover_label(pos: &HoverPosition<'_>) -> Option<String> {
    let (name, p) = match pos {
        HoverPosition::NearDataPoint {
            plot_name,
            position,
            ..
        } => (*plot_name, position),
        HoverPosition::Elsewhere { position } => ("", position),
    };
    let mm = format_mm(10f64.powf(p.y));
    Some(if name.is_empty() {
        format!("iteration {:.0}\n{mm}", p.x)
    } else {
        format!("{name}\niteration {:.0}\n{mm}", p.x)
    })
}

/// Draws the plot (and a one-line summary above it).
pub fn show(ui: &mut egui::Ui, history: &ResidualHistory, tolerance_mm: f64) {
    ui.horizontal(|ui| {
        ui.label(format!(
            "max position error, last {} iterations",
            history.len()
        ));
        if let Some(last) = history.last() {
            ui.separator();
            ui.label(format!("now {}", format_mm(last)));
        }
    });
    let points: PlotPoints = history.points().map(|[x, y]| [x, log_mm(y)]).collect();
    Plot::new("residual plot")
        .height(ui.available_height().clamp(150.0, 400.0))
        .legend(Legend::default())
        .x_axis_label("iteration of the chase")
        .y_grid_spacer(decade_spacer)
        .y_axis_formatter(decade_label)
        .label_formatter(hover_label)
        .include_y(log_mm(tolerance_mm) - 0.5)
        .include_y(0.0)
        .allow_scroll(false)
        .show(ui, |plot| {
            plot.hline(
                HLine::new("tolerance", log_mm(tolerance_mm))
                    .color(egui::Color32::from_rgb(120, 200, 120))
                    .style(egui_plot::LineStyle::dashed_loose()),
            );
            plot.line(
                Line::new("residual", points)
                    .color(egui::Color32::from_rgb(0xff, 0xd6, 0x3a))
                    .width(1.5),
            );
        });
    if history.is_empty() {
        ui.weak("Move a goal: the plot follows the solver, iteration by iteration.");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plots_never_overflow() {
        for mm in [f64::NAN, f64::INFINITY, f64::MAX, 1e158, -1.0, 0.0] {
            let v = log_mm(mm);
            assert!(v.is_finite() && (-7.0..=30.0).contains(&v), "{mm}: {v}");
        }
        for (lo, hi, step) in [
            (-5.0, 1.7e308, 0.1),
            (-1e300, 1e300, 1e-9),
            (-5.0, 160.0, 0.01),
            (0.0, 1.0, 0.0),
        ] {
            let marks = decade_spacer(GridInput {
                bounds: (lo, hi),
                base_step_size: step,
            });
            assert!(marks.len() <= 201, "({lo}, {hi}): {} marks", marks.len());
        }
    }
}
