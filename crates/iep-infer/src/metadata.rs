//! The model contract's metadata, parsed.

use serde::{Deserialize, Serialize};

/// What `metadata()` of an exported model says (see `docs/MODEL_CONTRACT.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metadata {
    /// The contract's format version.
    pub format: i64,
    /// The pose code's length P.
    pub pose_dim: usize,
    /// The training data and vertex count (and, for untrained exports, `"trained": false`).
    pub training: serde_json::Value,
    /// How the model normalises its inputs.
    pub normalisation: Normalisation,
    /// The evaluation figures.
    #[serde(default)]
    pub evaluation: serde_json::Value,
    /// Principal directions of the training set's pose codes.
    pub pose_pca: PosePca,
    /// The network's configuration.
    #[serde(default)]
    pub config: serde_json::Value,
}

/// The normalisation the model applies inside.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalisation {
    /// How each mesh is centred (`"bounding_box"`).
    pub centre: String,
    /// The stored scale factor.
    pub scale: f64,
}

/// Principal directions of the training set's pose codes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PosePca {
    /// The mean code, `P` values.
    pub mean: Vec<f32>,
    /// `K` unit directions of `P` values each, by falling variance.
    pub components: Vec<Vec<f32>>,
    /// The standard deviation along each direction, `K` values.
    pub std: Vec<f32>,
}

impl Metadata {
    /// Parses the metadata JSON and checks its sizes against each other.
    pub fn parse(json: &str) -> Result<Self, String> {
        let meta: Metadata = serde_json::from_str(json).map_err(|e| e.to_string())?;
        let pca = &meta.pose_pca;
        if pca.mean.len() != meta.pose_dim {
            return Err(format!(
                "pose_pca.mean has {} values, pose_dim is {}",
                pca.mean.len(),
                meta.pose_dim
            ));
        }
        if pca.components.len() != pca.std.len() {
            return Err(format!(
                "pose_pca has {} components but {} std values",
                pca.components.len(),
                pca.std.len()
            ));
        }
        if let Some(k) = pca.components.iter().position(|c| c.len() != meta.pose_dim) {
            return Err(format!(
                "pose_pca.components[{k}] has {} values, pose_dim is {}",
                pca.components[k].len(),
                meta.pose_dim
            ));
        }
        Ok(meta)
    }
}
