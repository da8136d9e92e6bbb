//! The latent-code controls: the blend slider between b's pose and a's, and steps along the
//! pose codes' principal directions.

use iep_infer::{PoseCode, PosePca};

/// The latent-code controls.
#[derive(Debug, Clone, PartialEq)]
pub struct Controls {
    /// 0: b's own pose, 1: a's; [−0.5, 1.5] extrapolates. With the model it blends the pose
    /// codes, with the geometric method the per-vertex rotations.
    pub blend: f32,
    /// Steps along each principal direction of the pose codes, in standard deviations.
    pub pca: Vec<f32>,
}

impl Controls {
    /// The blend slider's range.
    pub const BLEND_RANGE: std::ops::RangeInclusive<f32> = -0.5..=1.5;
    /// Each PCA slider's range, in standard deviations.
    pub const PCA_RANGE: std::ops::RangeInclusive<f32> = -3.0..=3.0;

    /// Full transfer (blend 1), no PCA steps.
    pub fn reset(directions: usize) -> Self {
        Controls {
            blend: 1.0,
            pca: vec![0.0; directions],
        }
    }

    /// Whether the controls are as [`Controls::reset`] leaves them: the full transfer, where
    /// the result is the command line's.
    ///
    /// ```
    /// use iep_viewer::controls::Controls;
    /// assert!(Controls::reset(2).at_rest());
    /// assert!(!Controls { pca: vec![0.0, 0.5], ..Controls::reset(2) }.at_rest());
    /// assert!(!Controls { blend: 0.9, ..Controls::reset(2) }.at_rest());
    /// ```
    pub fn at_rest(&self) -> bool {
        self.blend == 1.0 && self.pca.iter().all(|&s| s == 0.0)
    }

    /// The pose code these controls ask for: `lerp(z_b, z_a, blend)`, then moved along each
    /// principal direction.
    ///
    /// ```
    /// use iep_infer::{PoseCode, PosePca};
    /// use iep_viewer::controls::Controls;
    /// let pca = PosePca { mean: vec![0.0; 2], components: vec![vec![0.0, 1.0]], std: vec![2.0] };
    /// let controls = Controls { blend: 0.5, pca: vec![1.0] };
    /// let z = controls.code(&PoseCode(vec![2.0, 0.0]), &PoseCode(vec![0.0, 0.0]), &pca);
    /// assert_eq!(z, PoseCode(vec![1.0, 2.0]));
    /// ```
    pub fn code(&self, pose: &PoseCode, shape: &PoseCode, pca: &PosePca) -> PoseCode {
        let blended = shape.lerp(pose, self.blend);
        self.pca
            .iter()
            .enumerate()
            .filter(|(_, s)| **s != 0.0)
            .fold(blended, |z, (k, s)| z.along(pca, k, *s))
    }
}
