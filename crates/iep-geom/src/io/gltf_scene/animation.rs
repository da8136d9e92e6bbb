//! A glTF scene's animations: their channels read, and each sampled at a time (step, linear
//! with rotations slerped, or cubic-spline, as its sampler says; its ends held outside its
//! keys).

use glam::Quat;
use gltf::animation::util::ReadOutputs;
use gltf::animation::{Interpolation, Property};

use crate::error::{GeomError, Result};

/// An animation: its name and channels.
#[derive(Debug, Clone)]
pub(super) struct Clip {
    pub(super) name: String,
    pub(super) channels: Vec<Channel>,
}

/// One animated property of one node.
#[derive(Debug, Clone)]
pub(super) struct Channel {
    pub(super) node: usize,
    pub(super) property: Property,
    pub(super) interpolation: Interpolation,
    pub(super) times: Vec<f32>,
    /// The outputs, `width` values a key (three times as many for a cubic spline: in-tangent,
    /// value, out-tangent).
    pub(super) values: Vec<f32>,
    pub(super) width: usize,
}

/// The animation `a`'s channels, read.
pub(super) fn read_clip<'s>(
    a: &gltf::Animation,
    get: impl Clone + Fn(gltf::Buffer) -> Option<&'s [u8]>,
    invalid: &impl Fn(String) -> GeomError,
) -> Result<Clip> {
    let name = a
        .name()
        .map_or_else(|| format!("animation {}", a.index()), str::to_owned);
    let mut channels = Vec::new();
    for channel in a.channels() {
        let reader = channel.reader(get.clone());
        let bad = |m: &str| {
            invalid(format!(
                "animation {name:?}, channel {}: {m}",
                channel.index()
            ))
        };
        let times: Vec<f32> = reader
            .read_inputs()
            .ok_or_else(|| bad("no key times"))?
            .collect();
        let (values, width): (Vec<f32>, usize) =
            match reader.read_outputs().ok_or_else(|| bad("no values"))? {
                ReadOutputs::Translations(t) => (t.flatten().collect(), 3),
                ReadOutputs::Scales(s) => (s.flatten().collect(), 3),
                ReadOutputs::Rotations(r) => (r.into_f32().flatten().collect(), 4),
                ReadOutputs::MorphTargetWeights(w) => {
                    let all: Vec<f32> = w.into_f32().collect();
                    let width = if times.is_empty() {
                        0
                    } else {
                        all.len() / times.len()
                    };
                    (all, width)
                }
            };
        let interpolation = channel.sampler().interpolation();
        let per_key = if interpolation == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        let width = if matches!(channel.target().property(), Property::MorphTargetWeights) {
            width / per_key
        } else {
            width
        };
        if times.is_empty() || values.len() != times.len() * width * per_key {
            return Err(bad(&format!(
                "{} values for {} keys of {width}",
                values.len(),
                times.len()
            )));
        }
        if !times.iter().all(|t| t.is_finite()) || times.windows(2).any(|w| w[1] < w[0]) {
            return Err(bad("key times that do not increase"));
        }
        channels.push(Channel {
            node: channel.target().node().index(),
            property: channel.target().property(),
            interpolation,
            times,
            values,
            width,
        });
    }
    Ok(Clip { name, channels })
}

/// A clip's own frame rate: that of its densest channel (keys over time), or 30 where no
/// channel spans any time.
pub(super) fn own_rate(clip: &Clip) -> f32 {
    let rate = clip
        .channels
        .iter()
        .filter_map(|c| {
            let span = c.times[c.times.len() - 1] - c.times[0];
            (span > 0.0).then(|| (c.times.len() - 1) as f32 / span)
        })
        .fold(0.0, f32::max);
    if rate > 0.0 {
        // Key times are stored in f32: 23.9999 is 24.
        let round = rate.round();
        if (rate - round).abs() < 1e-2 {
            round
        } else {
            rate
        }
    } else {
        30.0
    }
}

impl Channel {
    /// The channel's value at `t` (its ends held outside its keys).
    pub(super) fn sample(&self, t: f32) -> Vec<f32> {
        let w = self.width;
        let cubic = self.interpolation == Interpolation::CubicSpline;
        // The value of key k (its middle third for a cubic spline).
        let value = |k: usize| -> &[f32] {
            if cubic {
                &self.values[(3 * k + 1) * w..(3 * k + 2) * w]
            } else {
                &self.values[k * w..(k + 1) * w]
            }
        };
        let last = self.times.len() - 1;
        if t <= self.times[0] {
            return value(0).to_vec();
        }
        if t >= self.times[last] {
            return value(last).to_vec();
        }
        let k = self.times.partition_point(|&key| key <= t) - 1;
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let dt = t1 - t0;
        let s = if dt > 0.0 { (t - t0) / dt } else { 0.0 };
        let (a, b) = (value(k), value(k + 1));
        match self.interpolation {
            Interpolation::Step => a.to_vec(),
            Interpolation::Linear if self.property == Property::Rotation => {
                let (qa, qb) = (Quat::from_slice(a), Quat::from_slice(b));
                qa.slerp(qb, s).to_array().to_vec()
            }
            Interpolation::Linear => a.iter().zip(b).map(|(a, b)| a + (b - a) * s).collect(),
            Interpolation::CubicSpline => {
                let out_a = &self.values[(3 * k + 2) * w..(3 * k + 3) * w];
                let in_b = &self.values[(3 * (k + 1)) * w..(3 * (k + 1) + 1) * w];
                let (s2, s3) = (s * s, s * s * s);
                (0..w)
                    .map(|i| {
                        (2.0 * s3 - 3.0 * s2 + 1.0) * a[i]
                            + (s3 - 2.0 * s2 + s) * dt * out_a[i]
                            + (-2.0 * s3 + 3.0 * s2) * b[i]
                            + (s3 - s2) * dt * in_b[i]
                    })
                    .collect()
            }
        }
    }
}
