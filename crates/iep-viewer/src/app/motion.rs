//! A motion as the pose source: the timeline (play and pause, frame, speed, loop), stepping
//! through the frames, and the results of frames already computed, cached until the controls,
//! the method or b change.

use std::collections::HashMap;

use iep_geom::Sequence;

use super::*;

/// Frames a second the timeline starts at.
pub(super) const DEFAULT_FPS: f32 = 12.0;

/// The motion played as a, its clock and its results so far.
pub(super) struct Motion {
    pub(super) sequence: Arc<Sequence>,
    /// The frame on screen as a.
    pub(super) frame: usize,
    pub(super) playing: bool,
    /// Frames a second while playing.
    pub(super) fps: f32,
    pub(super) looping: bool,
    /// Time played since the frame on screen came, in seconds.
    clock: f32,
    /// Results of frames computed with the current controls, method and b.
    pub(super) cache: HashMap<usize, Arc<Mesh>>,
}

impl Motion {
    pub(super) fn new(sequence: Sequence) -> Motion {
        Motion {
            sequence: Arc::new(sequence),
            frame: 0,
            playing: false,
            fps: DEFAULT_FPS,
            looping: true,
            clock: 0.0,
            cache: HashMap::new(),
        }
    }

    /// Advances the clock by `dt` seconds; returns the frame to show if it changed.
    fn tick(&mut self, dt: f32) -> Option<usize> {
        if !self.playing {
            return None;
        }
        self.clock += dt;
        let steps = (self.clock * self.fps) as usize;
        if steps == 0 {
            return None;
        }
        self.clock -= steps as f32 / self.fps;
        let last = self.sequence.len() - 1;
        let next = self.frame + steps;
        Some(if next <= last {
            next
        } else if self.looping {
            next % self.sequence.len()
        } else {
            self.playing = false;
            last
        })
    }
}

impl ViewerApp {
    /// Opens the motion `spec` (a folder of frames, or `FILE.hdf5:KEY`) as a.
    pub(super) fn open_motion(&mut self, spec: &str) {
        match Sequence::open(spec) {
            Ok(sequence) => {
                let frames = sequence.len();
                let motion = Motion::new(sequence);
                self.scene.pose = Loaded::frame(&motion.sequence, 0);
                self.motion = Some(motion);
                self.fit();
                self.new_pair();
                self.status.message = Some(format!("opened the motion {spec} ({frames} frames)"));
            }
            Err(e) => self.status.error = Some(e.into()),
        }
    }

    /// The frame of a's motion on screen (0 without one).
    pub(super) fn frame(&self) -> usize {
        self.motion.as_ref().map_or(0, |m| m.frame)
    }

    /// Shows frame `frame` as a: its cached result at once, or asks the worker for it.
    pub(super) fn show_frame(&mut self, frame: usize) {
        let Some(motion) = &mut self.motion else {
            return;
        };
        motion.frame = frame;
        self.scene.pose = Loaded::frame(&motion.sequence, frame);
        self.view.outdate(Role::Pose);
        let cached = motion.cache.get(&frame).cloned();
        let mapped = self.maps_frames();
        self.worker.send(Job::Frame {
            generation: self.transfer.requests.generation,
            frame,
            pose: self.scene.pose.mesh.clone(),
            encode: !mapped,
        });
        // With the model's codes the result waits for the frame's (handle_replies asks then).
        self.transfer.codes = None;
        self.transfer.codes_asked = !mapped;
        match cached {
            Some(mesh) => self.set_result(mesh),
            None if self.transfer.route == Route::Geometric || mapped => self.request_result(),
            None => {}
        }
    }

    /// Whether the frames of a's motion are answered through its anchor's correspondence
    /// ([`Request::Mapped`], as `iep retarget` does): with the model loaded, refined, the
    /// controls at rest.
    pub(super) fn maps_frames(&self) -> bool {
        self.motion.is_some()
            && self.transfer.route == Route::Model
            && matches!(self.transfer.model, ModelState::Ready { .. })
            && self.transfer.refine
            && self.transfer.controls.at_rest()
    }

    /// Results computed so far no longer hold (the controls, the method or b changed): the
    /// cache is emptied, and results asked for before now are not cached when they come.
    pub(super) fn forget_frames(&mut self) {
        self.transfer.requests.epoch += 1;
        if let Some(motion) = &mut self.motion {
            motion.cache.clear();
        }
    }

    /// One frame of the timeline's clock.
    pub(super) fn play(&mut self, ctx: &egui::Context) {
        let Some(motion) = &mut self.motion else {
            return;
        };
        if !motion.playing {
            return;
        }
        ctx.request_repaint();
        let dt = ctx.input(|i| i.stable_dt).min(0.25);
        if let Some(frame) = motion.tick(dt) {
            self.show_frame(frame);
        }
    }

    /// Plays the motion or pauses it; playing a motion that stopped at its end starts it
    /// again.
    pub(super) fn set_playing(&mut self, on: bool) {
        let Some(motion) = &mut self.motion else {
            return;
        };
        let restart = on && !motion.looping && motion.frame + 1 == motion.sequence.len();
        motion.playing = on;
        if restart {
            self.show_frame(0);
        }
    }

    /// The timeline in the side panel.
    pub(super) fn timeline_ui(&self, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
        let Some(motion) = &self.motion else {
            return;
        };
        let last = motion.sequence.len() - 1;
        ui.heading("Motion");
        ui.small(motion.sequence.source());
        ui.horizontal(|ui| {
            let label = if motion.playing { "pause" } else { "play" };
            if ui.button(label).clicked() {
                actions.push(Action::SetPlaying(!motion.playing));
            }
            let mut looping = motion.looping;
            if ui.checkbox(&mut looping, "loop").changed() {
                actions.push(Action::SetLooping(looping));
            }
        });
        let mut frame = motion.frame;
        if ui
            .add(egui::Slider::new(&mut frame, 0..=last).text("frame"))
            .changed()
            && frame != motion.frame
        {
            actions.push(Action::ShowFrame(frame));
        }
        let mut fps = motion.fps;
        let rate = egui::Slider::new(&mut fps, 1.0..=60.0)
            .text("frames a second")
            .logarithmic(true);
        if ui.add(rate).changed() {
            actions.push(Action::SetFps(fps));
        }
        ui.small(format!(
            "frame {} of {} ({}); {} computed",
            motion.frame + 1,
            last + 1,
            motion.sequence.names()[motion.frame],
            motion.cache.len()
        ));
        ui.separator();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn motion(frames: usize) -> Motion {
        let sphere = iep_geom::primitives::icosphere(1);
        let names = (0..frames).map(|k| k.to_string()).collect();
        let sequence = Sequence::new("test".into(), vec![sphere; frames], names).unwrap();
        Motion::new(sequence)
    }

    #[test]
    fn the_clock_steps_frames_at_the_rate_and_loops_or_stops() {
        let mut m = motion(4);
        assert_eq!(m.tick(1.0), None, "paused");
        m.playing = true;
        m.fps = 10.0;
        assert_eq!(m.tick(0.05), None);
        m.frame = m.tick(0.06).unwrap();
        assert_eq!(m.frame, 1);
        m.frame = m.tick(0.25).unwrap();
        assert_eq!(m.frame, 3);
        assert_eq!(m.tick(0.1), Some(0), "loops");
        m.looping = false;
        m.frame = 2;
        assert_eq!(m.tick(0.5), Some(3));
        assert!(!m.playing, "stops at the end");
    }
}
