//! `--window-screenshot`: measure some frames, capture the whole window once the result is
//! shown, save it and close.

use super::*;

/// Frames measured by `--window-screenshot` before it captures.
const MEASURED_FRAMES: u32 = 30;

/// `--window-screenshot`'s frame count and summed frame times.
#[derive(Default)]
pub(super) struct Measure {
    frames: u32,
    seconds: f32,
}

impl ViewerApp {
    /// `--window-screenshot`: once the views show what they will show, measure
    /// [`MEASURED_FRAMES`] frames and one more (warm) slider-to-result round trip with the same
    /// controls, print them, and capture the window.
    pub(super) fn automatic_screenshot(&mut self, ctx: &egui::Context) {
        let Some(path) = self.capture.window_screenshot.clone() else {
            return;
        };
        ctx.request_repaint();
        let settled = match (self.transfer.route, &self.transfer.model) {
            (Route::Geometric, _) | (Route::Model, ModelState::Ready { .. }) => {
                self.scene.result.is_some()
            }
            (Route::Model, ModelState::Missing(_)) => true,
            (Route::Model, ModelState::Loading(_)) => false,
        };
        let colouring = self.colourer.busy() || self.view.outdated.iter().any(|(_, &o)| o);
        if !settled || self.capture.screenshot_requested || colouring {
            return;
        }
        if self.capture.measure.frames == 0 {
            self.request_result(); // a warm round trip, timed like a slider change
        } else {
            self.capture.measure.seconds += ctx.input(|i| i.unstable_dt);
        }
        self.capture.measure.frames += 1;
        let answered = self.transfer.requests.shown_id == self.transfer.requests.next_id;
        if self.capture.measure.frames <= MEASURED_FRAMES || !answered {
            return;
        }
        self.capture.screenshot_requested = true;
        let frames = self.capture.measure.frames - 1;
        eprintln!(
            "window: mean frame {:.1} ms over {frames} frames; {}",
            self.capture.measure.seconds / frames as f32 * 1e3,
            self.timings(ctx)
        );
        let ctx2 = ctx.clone();
        ctx.request_screenshot(move |image| {
            let [w, h] = image.size;
            let pixels = image
                .pixels
                .iter()
                .flat_map(egui::Color32::to_array)
                .collect();
            let outcome = image::RgbaImage::from_raw(w as u32, h as u32, pixels)
                .ok_or_else(|| "screenshot size mismatch".to_string())
                .and_then(|img| crate::save_png(&path, &img).map_err(|e| e.to_string()));
            match outcome {
                Ok(()) => eprintln!("{}: window screenshot", path.display()),
                Err(e) => eprintln!("error: {e}"),
            }
            ctx2.send_viewport_cmd(egui::ViewportCommand::Close);
        });
        ctx.request_repaint();
    }
}
