//! One file per panel. Each draws from the app's state and returns [`Command`](super::Command)s. The solver
//! lab's windows (`residual_plot`, `race`, `jacobian`) only show and hold view state: they
//! never change the document.

pub mod allowed;
pub mod animation;
pub mod goals;
pub mod help;
pub mod inspector;
pub mod jacobian_view;
pub mod outliner;
pub mod race;
pub mod residual_plot;
pub mod solver;
pub mod status;

use crate::kinematics::JointKind;

/// Colour of a joint kind, shared by the outliner and the viewport (sRGB).
#[must_use]
pub fn kind_color(kind: &JointKind) -> egui::Color32 {
    let [r, g, b, _] = crate::render::palette::joint(kind);
    egui::Color32::from_rgb(r, g, b)
}

/// A slider that moves at a fixed rate per pixel of drag — `rate` value units per pixel, ten
/// times finer with Shift — rather than by where the pointer is along the track, so a wide
/// range (a full turn) is never coarse on a narrow panel. Drawn as a track filled up to the
/// value, with `text` and the value on it; the accessible label is `text`.
pub fn rate_slider(
    ui: &mut egui::Ui,
    value: &mut f64,
    range: std::ops::RangeInclusive<f64>,
    rate: f64,
    text: &str,
    suffix: &str,
) -> egui::Response {
    let (lo, hi) = (*range.start(), *range.end());
    let width = ui.available_width().clamp(120.0, 360.0);
    let height = ui.spacing().interact_size.y;
    let (rect, mut response) =
        ui.allocate_exact_size(egui::vec2(width, height), egui::Sense::click_and_drag());
    if response.dragged() {
        let fine = ui.input(|i| i.modifiers.shift);
        let dx = f64::from(response.drag_delta().x);
        let step = if fine { rate * 0.1 } else { rate };
        let new = (*value + dx * step).clamp(lo, hi);
        if new != *value {
            *value = new;
            response.mark_changed();
        }
    }
    if response.has_focus() {
        let (left, right) = ui.input(|i| {
            (
                i.key_pressed(egui::Key::ArrowLeft),
                i.key_pressed(egui::Key::ArrowRight),
            )
        });
        let nudge = f64::from(i8::from(right) - i8::from(left)) * rate;
        if nudge != 0.0 {
            *value = (*value + nudge).clamp(lo, hi);
            response.mark_changed();
        }
    }
    let visuals = ui.style().interact(&response);
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 3.0, ui.visuals().extreme_bg_color);
    let t = if hi > lo {
        ((*value - lo) / (hi - lo)).clamp(0.0, 1.0) as f32
    } else {
        0.0
    };
    let filled = egui::Rect::from_min_max(
        rect.min,
        egui::pos2(rect.left() + t * rect.width(), rect.bottom()),
    );
    painter.rect_filled(
        filled,
        3.0,
        ui.visuals().selection.bg_fill.gamma_multiply(0.6),
    );
    painter.rect_stroke(rect, 3.0, visuals.bg_stroke, egui::StrokeKind::Inside);
    painter.text(
        rect.left_center() + egui::vec2(6.0, 0.0),
        egui::Align2::LEFT_CENTER,
        format!("{text}  {value:.2}{suffix}"),
        egui::FontId::proportional(12.0),
        visuals.text_color(),
    );
    let (v, label) = (*value, text.to_string());
    response.widget_info(|| egui::WidgetInfo::slider(ui.is_enabled(), v, label.clone()));
    response.on_hover_ui(|ui| {
        ui.label(format!(
            "drag: {rate}{suffix} per pixel (Shift: a tenth of it); arrow keys step"
        ));
    })
}
