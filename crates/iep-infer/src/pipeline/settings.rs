//! What a [`super::Pipeline`] is asked to do ([`Settings`]: the method, the model and where it
//! runs, the refinement, fit and registration, the inputs' frames) and the pose codes of a
//! pair ([`Codes`]).

use iep_geom::{Axes, Method};

use crate::source::ModelSource;
use crate::{Device, PoseCode};

/// How a pipeline puts poses on its shape source.
#[derive(Debug, Clone)]
pub struct Settings {
    /// Which method.
    pub method: Method,
    /// Whether the model's results are refined onto the shape source
    /// ([`iep_geom::TransferOptions::REFINE`]: its own edges, the result's pose).
    pub refine: bool,
    /// Whether [`super::Pipeline::transfer`] first fits the model's pose code to the pose source's
    /// surface ([`crate::Model::fit_pose`], the pose source matched at the shape source's area by
    /// [`iep_geom::Surface::scale_to`]) and decodes that code. A raw result (`refine` off) is the
    /// network's alone: never fitted.
    pub fit: bool,
    /// Whether a refined result of [`super::Pipeline::transfer`] is then registered onto the pose
    /// source's surface ([`iep_geom::Registration`], b as the rest shape) and refined again. A raw
    /// result (`refine` off) is never registered.
    pub register: bool,
    /// Where the model comes from.
    pub model: ModelSource,
    /// Where the model runs when the pipeline loads it.
    pub device: Device,
    /// The inputs' up and front where known; the model reads both inputs turned into its
    /// canonical frame (detected where not given, [`Axes`]) and scaled into its units (a power
    /// of ten, [`iep_geom::unit_factor`]), and the result is put back into the shape source's.
    pub axes: Axes,
}

impl Default for Settings {
    /// What the command line does without options: auto, fitted, refined and registered, the
    /// bundled model on the best device, frames detected.
    fn default() -> Settings {
        Settings {
            method: Method::Auto,
            refine: true,
            fit: true,
            register: true,
            model: ModelSource::Bundled,
            device: Device::best_available(),
            axes: Axes::default(),
        }
    }
}

/// The pose codes of a pair.
#[derive(Debug, Clone, PartialEq)]
pub struct Codes {
    /// The pose source's.
    pub pose: PoseCode,
    /// The shape source's own.
    pub shape: PoseCode,
}
