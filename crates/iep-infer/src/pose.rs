//! Pose codes and their arithmetic (the viewer's latent sliders).

use crate::metadata::PosePca;

/// A global pose code, as `encode_pose` gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseCode(pub Vec<f32>);

impl PoseCode {
    /// `(1 − t) · a + t · b`: `t = 0` is `a`, `t = 1` is `b`; outside `[0, 1]` it extrapolates.
    ///
    /// ```
    /// use iep_infer::PoseCode;
    /// let (a, b) = (PoseCode(vec![0.0, 2.0]), PoseCode(vec![1.0, 0.0]));
    /// assert_eq!(a.lerp(&b, 0.5), PoseCode(vec![0.5, 1.0]));
    /// assert_eq!(a.lerp(&b, 1.5), PoseCode(vec![1.5, -1.0]));
    /// ```
    pub fn lerp(&self, other: &PoseCode, t: f32) -> PoseCode {
        PoseCode(
            self.0
                .iter()
                .zip(&other.0)
                .map(|(a, b)| a + t * (b - a))
                .collect(),
        )
    }

    /// This code moved `sigmas` standard deviations along principal direction `k` of `pca`
    /// (unchanged when there is no such direction).
    ///
    /// ```
    /// use iep_infer::{PoseCode, PosePca};
    /// let pca = PosePca { mean: vec![0.0; 2], components: vec![vec![1.0, 0.0]], std: vec![0.5] };
    /// let moved = PoseCode(vec![1.0, 1.0]).along(&pca, 0, 2.0);
    /// assert_eq!(moved, PoseCode(vec![2.0, 1.0]));
    /// ```
    pub fn along(&self, pca: &PosePca, k: usize, sigmas: f32) -> PoseCode {
        match (pca.components.get(k), pca.std.get(k)) {
            (Some(direction), Some(&std)) => PoseCode(
                self.0
                    .iter()
                    .zip(direction)
                    .map(|(x, d)| x + sigmas * std * d)
                    .collect(),
            ),
            _ => self.clone(),
        }
    }
}
