//! The Jacobian view: J of the current goals at the current pose as a heat map, its singular
//! values and condition number, and the toggles of the 3D views (manipulability ellipsoid and
//! the columns as arrows at the focus effector).

use crate::app::document::Document;
use crate::app::lab::{column_colour, JacobianAnalysis, JacobianState};
use crate::kinematics::JacobianSpace;

/// Side of a heat-map cell (points).
const CELL: f32 = 15.0;

/// The condition number as the view shows it: `∞` when rank-deficient.
#[must_use]
pub fn format_condition(c: f64) -> String {
    if !c.is_finite() {
        "∞ (rank-deficient)".into()
    } else if c < 1e5 {
        format!("{c:.3}")
    } else {
        format!("{c:.3e}")
    }
}

/// A singular value as the view shows it.
#[must_use]
pub fn format_sigma(s: f64) -> String {
    if s != 0.0 && s.abs() < 1e-3 {
        format!("{s:.3e}")
    } else {
        format!("{s:.4}")
    }
}

/// Diverging palette (ColorBrewer RdBu): `t` in [-1, 1], blue negative, white 0, red positive.
#[must_use]
pub fn diverging(t: f64) -> egui::Color32 {
    const NEG: [f32; 3] = [33.0, 102.0, 172.0];
    const MID: [f32; 3] = [247.0, 247.0, 247.0];
    const POS: [f32; 3] = [178.0, 24.0, 43.0];
    let t = if t.is_finite() {
        t.clamp(-1.0, 1.0) as f32
    } else {
        0.0
    };
    let (end, a) = if t < 0.0 { (NEG, -t) } else { (POS, t) };
    let m = |k: usize| (MID[k] + (end[k] - MID[k]) * a).round() as u8;
    egui::Color32::from_rgb(m(0), m(1), m(2))
}

fn colour(c: crate::render::Srgba) -> egui::Color32 {
    egui::Color32::from_rgb(c[0], c[1], c[2])
}

/// Draws the Jacobian window's contents.
pub fn show(ui: &mut egui::Ui, state: &mut JacobianState, doc: &Document) {
    ui.horizontal(|ui| {
        ui.label("columns:");
        ui.radio_value(&mut state.space, JacobianSpace::Coordinates, "coordinates")
            .on_hover_text(
                "∂/∂q of the pose entries: ball joints by their rotation-vector components",
            );
        ui.radio_value(&mut state.space, JacobianSpace::Tangent, "tangent")
            .on_hover_text(
                "ball joints by small rotations about their frame's x/y/z (what the solvers step in)",
            );
    });
    // borrowed out of the state while the widgets below edit the rest of it
    let Some(a) = state.analysis.take() else {
        ui.label("No Jacobian: add or enable a goal whose effector some unlocked joint moves.");
        return;
    };
    show_analysis(ui, state, doc, &a);
    state.analysis = Some(a);
}

fn show_analysis(
    ui: &mut egui::Ui,
    state: &mut JacobianState,
    doc: &Document,
    a: &JacobianAnalysis,
) {
    let space = match a.space {
        JacobianSpace::Coordinates => "coordinates",
        JacobianSpace::Tangent => "tangent",
    };
    ui.label(format!(
        "J = ∂(goal rows)/∂q, {} × {} ({space}), rank {}; rows in m (position) and rad \
         (ω), per rad or m of each DOF",
        a.matrix.nrows(),
        a.matrix.ncols(),
        a.rank
    ));
    ui.label(format!(
        "condition number σmax/σmin = {}",
        format_condition(a.condition)
    ));
    ui.horizontal_wrapped(|ui| {
        ui.label("singular values:");
        for (i, s) in a.singular_values.iter().enumerate() {
            ui.label(format!("σ{} = {}", i + 1, format_sigma(*s)));
        }
    });
    ui.separator();
    egui::ScrollArea::both()
        .id_salt("jacobian heat map")
        .max_height(320.0)
        .show(ui, |ui| heat_map(ui, a, state.show_arrows));
    ui.separator();
    ui.horizontal(|ui| {
        ui.checkbox(&mut state.show_ellipsoid, "manipulability ellipsoid")
            .on_hover_text("axes: left singular vectors of the focus effector's 3 × n position block, scaled by its singular values");
        ui.checkbox(&mut state.show_arrows, "columns as arrows")
            .on_hover_text("how each DOF moves the focus effector: column × arrow scale (colours match the column labels)");
    });
    ui.add(
        egui::Slider::new(&mut state.scale, 0.01..=2.0)
            .logarithmic(true)
            .text("ellipsoid scale"),
    )
    .on_hover_text(
        "the ellipsoid is the set of effector displacements for joint steps of this norm (rad, or m for prisms): semi-axes scale · σᵢ · uᵢ",
    );
    ui.add(
        egui::Slider::new(&mut state.arrow_scale, 0.01..=2.0)
            .logarithmic(true)
            .text("arrow scale"),
    )
    .on_hover_text(
        "arrow j = column j × this: how far the effector moves when DOF j alone moves by this much (rad, or m)",
    );
    match &a.effector {
        Some(b) => {
            ui.label(format!(
                "at {} (select another goal to move them): position-block σ = {}, {}, {} m/rad",
                doc.rig().joint(b.effector).name,
                format_sigma(b.sigma[0]),
                format_sigma(b.sigma[1]),
                format_sigma(b.sigma[2]),
            ));
        }
        None => {
            ui.weak("no focus effector");
        }
    }
}

/// The heat map: one cell per entry coloured by value (diverging, ±max |J|), row labels on the
/// left, column labels (DOF names) on top; hovering a cell shows its value.
fn heat_map(ui: &mut egui::Ui, a: &JacobianAnalysis, colour_columns: bool) {
    let (rows, cols) = (a.matrix.nrows(), a.matrix.ncols());
    let font = egui::FontId::proportional(11.0);
    let text = ui.visuals().text_color();
    let widest = |labels: &[String], least: f32| {
        labels
            .iter()
            .map(|l| {
                ui.painter()
                    .layout_no_wrap(l.clone(), font.clone(), text)
                    .size()
                    .x
            })
            .fold(least, f32::max)
            + 6.0
    };
    let row_w = widest(&a.row_labels, 40.0);
    let col_h = widest(&a.col_labels, 30.0);
    let size = egui::vec2(row_w + cols as f32 * CELL, col_h + rows as f32 * CELL);
    let (rect, response) = ui.allocate_exact_size(size, egui::Sense::hover());
    let painter = ui.painter_at(rect);
    let clip = ui.clip_rect();
    let origin = rect.min + egui::vec2(row_w, col_h);
    let scale = a
        .matrix
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(1e-12);
    for (c, label) in a.col_labels.iter().enumerate() {
        let x = origin.x + c as f32 * CELL;
        if x + CELL < clip.left() || x > clip.right() {
            continue;
        }
        let colour_of = if colour_columns {
            colour(column_colour(c))
        } else {
            text
        };
        let galley = painter.layout_no_wrap(label.clone(), font.clone(), colour_of);
        let h = galley.size().y;
        painter.add(
            egui::epaint::TextShape::new(
                egui::pos2(x + 0.5 * (CELL - h), origin.y - 3.0),
                galley,
                colour_of,
            )
            .with_angle(-std::f32::consts::FRAC_PI_2),
        );
    }
    for (r, label) in a.row_labels.iter().enumerate() {
        let y = origin.y + r as f32 * CELL;
        if y + CELL < clip.top() || y > clip.bottom() {
            continue;
        }
        painter.text(
            egui::pos2(origin.x - 4.0, y + 0.5 * CELL),
            egui::Align2::RIGHT_CENTER,
            label,
            font.clone(),
            text,
        );
        for c in 0..cols {
            let x = origin.x + c as f32 * CELL;
            if x + CELL < clip.left() || x > clip.right() {
                continue;
            }
            let cell = egui::Rect::from_min_size(egui::pos2(x, y), egui::vec2(CELL, CELL));
            painter.rect_filled(cell.shrink(0.5), 1.0, diverging(a.matrix[(r, c)] / scale));
        }
    }
    if let Some(p) = response.hover_pos() {
        hover_cell(&painter, response, a, origin, p);
    }
}

/// The cell under the pointer `p` outlined, its entry shown beside the pointer.
fn hover_cell(
    painter: &egui::Painter,
    response: egui::Response,
    a: &JacobianAnalysis,
    origin: egui::Pos2,
    p: egui::Pos2,
) {
    let rel = p - origin;
    if rel.x < 0.0 || rel.y < 0.0 {
        return;
    }
    let (c, r) = ((rel.x / CELL) as usize, (rel.y / CELL) as usize);
    if r >= a.matrix.nrows() || c >= a.matrix.ncols() {
        return;
    }
    let cell = egui::Rect::from_min_size(
        origin + egui::vec2(c as f32 * CELL, r as f32 * CELL),
        egui::vec2(CELL, CELL),
    );
    painter.rect_stroke(
        cell,
        1.0,
        egui::Stroke::new(1.5, egui::Color32::BLACK),
        egui::StrokeKind::Inside,
    );
    let text = format!(
        "∂({}) / ∂({}) = {:.6}",
        a.row_labels[r],
        a.col_labels[c],
        a.matrix[(r, c)]
    );
    response.on_hover_text_at_pointer(text);
}
