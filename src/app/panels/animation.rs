//! The file's animations as starting poses: pick a clip and a time, apply.

use crate::app::command::Command;
use crate::app::document::Document;

/// Draws the animation panel (`pick`: the chosen clip, by position in the list, and time).
pub fn show(ui: &mut egui::Ui, doc: &Document, pick: &mut (usize, f64), out: &mut Vec<Command>) {
    ui.heading("Animation");
    let clips = &doc.clips;
    if pick.0 >= clips.len() {
        *pick = (0, 0.0);
    }
    let Some(clip) = clips.get(pick.0) else {
        return;
    };
    egui::ComboBox::from_label("clip")
        .selected_text(clip.name.as_str())
        .show_ui(ui, |ui| {
            for (k, c) in clips.iter().enumerate() {
                ui.selectable_value(&mut pick.0, k, c.name.as_str())
                    .on_hover_text(format!(
                        "{:.2} s, {} channels on the rig",
                        c.duration, c.channels
                    ));
            }
        });
    let clip = &clips[pick.0];
    ui.add(
        egui::Slider::new(&mut pick.1, 0.0..=clip.duration.max(0.0))
            .suffix(" s")
            .text("time"),
    )
    .on_hover_text("the moment of the clip to take the pose from");
    if ui
        .button("Use as pose")
        .on_hover_text("pose the rig as the clip at this time; the goals move onto their effectors")
        .clicked()
    {
        out.push(Command::PoseFromAnimation {
            clip: clip.index,
            time: pick.1,
        });
    }
}
