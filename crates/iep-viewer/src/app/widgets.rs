//! The side panel's widgets: a path field with its buttons, and a colour map's legend.

use super::*;

/// A labelled path field showing `path` of `field`, with its action button (`action`) and a
/// "…" button for the file dialog (`pick`); pushes what was edited or clicked.
pub(super) fn path_row(
    ui: &mut egui::Ui,
    label: &str,
    (field, path): (PathField, &str),
    (action, pick): (&str, Action),
    done: Action,
    actions: &mut Vec<Action>,
) {
    let label = ui.small(label);
    let mut edited = path.to_string();
    ui.horizontal(|ui| {
        if ui
            .text_edit_singleline(&mut edited)
            .labelled_by(label.id)
            .changed()
        {
            actions.push(Action::SetPath(field, edited.clone()));
        }
        if ui.button(action).clicked() {
            actions.push(done);
        }
        if ui.button("…").clicked() {
            actions.push(pick);
        }
    });
}

/// A legend: a viridis bar with its ends, or named swatches.
pub(super) fn legend_ui(ui: &mut egui::Ui, legend: &Legend) {
    let swatch = |c: [f32; 3]| {
        egui::Color32::from_rgb(
            (c[0] * 255.0) as u8,
            (c[1] * 255.0) as u8,
            (c[2] * 255.0) as u8,
        )
    };
    match legend {
        Legend::Scale { title, min, max } => {
            ui.small(title.as_str());
            let (rect, _) = ui.allocate_exact_size(egui::vec2(200.0, 10.0), egui::Sense::hover());
            let steps = 32;
            for s in 0..steps {
                let t0 = s as f32 / steps as f32;
                let x0 = rect.left() + rect.width() * t0;
                let x1 = rect.left() + rect.width() * (s + 1) as f32 / steps as f32;
                let r = egui::Rect::from_x_y_ranges(x0..=x1, rect.y_range());
                ui.painter()
                    .rect_filled(r, 0.0, swatch(crate::colormap::viridis(t0)));
            }
            ui.small(format!("{min:.4} … {max:.4}"));
        }
        Legend::Categories { title, entries } => {
            ui.small(title.as_str());
            for (name, colour) in entries {
                ui.horizontal(|ui| {
                    let (rect, _) =
                        ui.allocate_exact_size(egui::vec2(10.0, 10.0), egui::Sense::hover());
                    ui.painter().rect_filled(rect, 2.0, swatch(*colour));
                    ui.small(name.as_str());
                });
            }
        }
    }
}
