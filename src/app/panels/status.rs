//! The status bar: residual, iterations, IK time, frame CPU time, FPS, the chase's state, the
//! snapping grid while Ctrl-dragging.

use crate::app::Stats;

/// Draws the status bar.
pub fn show(ui: &mut egui::Ui, stats: &Stats) {
    ui.horizontal(|ui| {
        ui.label(format!("residual {:.3} mm", stats.residual_mm));
        ui.separator();
        ui.label(format!("iterations {}", stats.iterations));
        ui.separator();
        ui.label(format!("IK {:.1} µs", stats.ik_us));
        ui.separator();
        ui.label(format!("frame CPU {:.2} ms", stats.frame_cpu_ms));
        ui.separator();
        ui.label(format!("{:.0} FPS", stats.fps));
        ui.separator();
        ui.label(if !stats.playing {
            "paused"
        } else if stats.converged {
            "converged (idle)"
        } else if stats.stalled {
            "settled: a goal is out of reach"
        } else {
            "solving"
        });
        if let Some(step) = stats.snap {
            ui.separator();
            ui.label(format!("snapping to a {step} grid"));
        }
        ui.separator();
        ui.weak("F1: help");
    });
}
