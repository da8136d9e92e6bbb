//! `--soak SECONDS`: move the blend slider back and forth every frame for that long, as a hand
//! dragging it would (with `--motion`: play the motion, looping), then wait for the last
//! result, print what was asked and answered, the mean frame time and the memory at start and
//! end, and close. `scripts/soak.sh` runs it under Xvfb.

use super::*;

/// One sweep of the slider, low to high and back.
const PERIOD_SECONDS: f32 = 4.0;
/// How long to wait after the sweep for the last request's answer.
const GRACE: Duration = Duration::from_secs(60);

/// The soak's clock and counts.
pub(super) struct Soak {
    duration: Duration,
    /// When the first result was on screen (the sweep starts then).
    start: Option<Instant>,
    /// Resident memory when the sweep started, in bytes.
    rss_at_start: Option<u64>,
    frames: u64,
    reported: bool,
}

impl Soak {
    pub(super) fn new(duration: Duration) -> Soak {
        Soak {
            duration,
            start: None,
            rss_at_start: None,
            frames: 0,
            reported: false,
        }
    }
}

/// The blend at `seconds` into the sweep: a triangle wave over the slider's range.
fn blend_at(seconds: f32) -> f32 {
    let phase = (seconds / PERIOD_SECONDS).fract();
    let up_and_down = 1.0 - (2.0 * phase - 1.0).abs();
    let (lo, hi) = (*Controls::BLEND_RANGE.start(), *Controls::BLEND_RANGE.end());
    lo + up_and_down * (hi - lo)
}

/// This process's resident memory in bytes (Linux: `VmRSS` of `/proc/self/status`).
fn resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

impl ViewerApp {
    /// One frame of `--soak`.
    pub(super) fn soak_frame(&mut self, ctx: &egui::Context) {
        let Some(soak) = &mut self.capture.soak else {
            return;
        };
        ctx.request_repaint();
        if soak.reported || (soak.start.is_none() && self.scene.result.is_none()) {
            return;
        }
        let start = *soak.start.get_or_insert_with(|| {
            soak.rss_at_start = resident_bytes();
            Instant::now()
        });
        let elapsed = start.elapsed();
        if elapsed < soak.duration {
            soak.frames += 1;
            match &mut self.motion {
                Some(motion) => {
                    motion.playing = true;
                    motion.looping = true;
                }
                None => {
                    self.transfer.controls.blend = blend_at(elapsed.as_secs_f32());
                    self.request_result();
                }
            }
            return;
        }
        if let Some(motion) = &mut self.motion {
            motion.playing = false;
        }
        let (sent, unanswered) = (
            self.transfer.requests.next_id,
            self.transfer.requests.sent.len(),
        );
        if unanswered > 0 && elapsed < soak.duration + GRACE {
            return;
        }
        soak.reported = true;
        let mib =
            |b: Option<u64>| b.map_or("unknown".into(), |b| format!("{:.1}", b as f64 / 1048576.0));
        let report = format!(
            "soak: {:.1} s, {} frames (mean {:.1} ms), {sent} requests, {unanswered} unanswered, \
             rss {} -> {} MiB",
            soak.duration.as_secs_f64(),
            soak.frames,
            soak.duration.as_secs_f64() * 1e3 / soak.frames.max(1) as f64,
            mib(soak.rss_at_start),
            mib(resident_bytes()),
        );
        println!("{report}, {}", self.timings(ctx));
        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sweep_covers_the_slider_range_and_returns() {
        let (lo, hi) = (*Controls::BLEND_RANGE.start(), *Controls::BLEND_RANGE.end());
        assert!((blend_at(0.0) - lo).abs() < 1e-6);
        assert!((blend_at(PERIOD_SECONDS / 2.0) - hi).abs() < 1e-5);
        assert!((blend_at(PERIOD_SECONDS * 0.999) - lo).abs() < 0.01);
        assert!((blend_at(PERIOD_SECONDS / 4.0) - (lo + hi) / 2.0).abs() < 1e-5);
    }

    #[test]
    fn resident_memory_is_read_on_linux() {
        let rss = resident_bytes().expect("/proc/self/status has VmRSS");
        assert!(rss > 1 << 20, "{rss} bytes");
    }
}
