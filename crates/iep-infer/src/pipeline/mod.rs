//! One transfer pipeline for every front end (the `iep` command line, the viewer): which
//! method puts a pose on a body, the frames and units the model reads its inputs in, the
//! refinement of the model's results, and the shape source's factorisations, computed the
//! first time they are needed and kept for every pose put on it.

use std::sync::Arc;

use iep_geom::glam::{DMat3, Vec3};
use iep_geom::{
    Mesh, Method, RegisterOptions, Registration, Route, ShapeTransfer, Surface, TransferOptions,
};

mod motion;
mod placement;
mod settings;

pub use motion::{MAPPED_POSITION_WEIGHT, Motion, Retarget};
use placement::{Placed, Placement};
pub use settings::{Codes, Settings};

use crate::assets::bundled;
use crate::error::{InferError, Result};
use crate::source::{ModelSource, PoseSource};
use crate::{Model, PoseCode};

/// One shape source and the means to put poses on it: the geometric transfer and the
/// refinement, each factored for the shape source the first time it is needed, and the model,
/// loaded the first time a pose needs it. It answers many poses (a folder, a motion, a slider
/// drag) with one factorisation.
///
/// ```
/// use iep_infer::{ModelSource, Pipeline, PoseSource, Settings};
/// let body = iep_geom::primitives::icosphere(2);
/// let settings = Settings { model: ModelSource::None, ..Settings::default() };
/// let mut pipeline = Pipeline::new(body.clone(), settings);
/// // The same faces: the geometric transfer, no model needed; b in its own pose is b.
/// let same = pipeline.transfer(&PoseSource::from(body.clone())).unwrap();
/// assert!(same.positions().iter().zip(body.positions()).all(|(a, b)| a.distance(*b) < 1e-4));
/// // Other faces need the model, and there is none.
/// let other = PoseSource::from(iep_geom::primitives::icosphere(1));
/// assert!(pipeline.transfer(&other).unwrap_err().to_string().contains("needs the model"));
/// ```
pub struct Pipeline {
    shape: Arc<Mesh>,
    settings: Settings,
    model: Option<Arc<Model>>,
    geometric: Option<ShapeTransfer>,
    refiner: Option<ShapeTransfer>,
    /// The registration onto the shape source as the model reads it.
    registration: Option<Registration>,
    /// How the shape source is put into the model's frame, and the shape source put there.
    canonical: Option<(Placement, Arc<Mesh>)>,
}

impl Pipeline {
    /// A pipeline onto `shape`; nothing is computed or loaded yet.
    pub fn new(shape: impl Into<Arc<Mesh>>, settings: Settings) -> Pipeline {
        let model = settings.model.clone();
        let mut pipeline = Pipeline {
            shape: shape.into(),
            settings,
            model: None,
            geometric: None,
            refiner: None,
            registration: None,
            canonical: None,
        };
        pipeline.set_model(model);
        pipeline
    }

    /// A pipeline onto another shape source with these settings, sharing the model if it is
    /// loaded.
    pub fn onto(&self, shape: impl Into<Arc<Mesh>>) -> Pipeline {
        let mut settings = self.settings.clone();
        if let Some(model) = &self.model {
            settings.model = ModelSource::Loaded(model.clone());
        }
        Pipeline::new(shape, settings)
    }

    /// The shape source.
    pub fn shape(&self) -> &Arc<Mesh> {
        &self.shape
    }

    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The model from now on (the shape source's factorisations are kept, but for those in
    /// the model's units).
    pub fn set_model(&mut self, model: ModelSource) {
        self.model = match &model {
            ModelSource::Loaded(model) => Some(model.clone()),
            _ => None,
        };
        self.settings.model = model;
        self.canonical = None;
        self.registration = None;
    }

    /// Whether the model's results are refined from now on.
    pub fn set_refine(&mut self, refine: bool) {
        self.settings.refine = refine;
    }

    /// The route `pose` takes (see [`Method::route`], the one policy).
    pub fn route(&self, pose: &PoseSource) -> Result<Route> {
        self.settings
            .method
            .route(pose.mesh(), &self.shape)
            .map_err(InferError::Geom)
    }

    /// The model, loaded from the settings' source the first time.
    pub fn model(&mut self) -> Result<Arc<Model>> {
        if self.model.is_none() {
            let path = match &self.settings.model {
                ModelSource::Bundled => bundled("model.pt")?,
                ModelSource::File(path) => path.clone(),
                ModelSource::Loaded(model) => return Ok(model.clone()),
                ModelSource::None => return Err(InferError::NoModel),
            };
            self.model = Some(Arc::new(Model::load(path, self.settings.device)?));
        }
        Ok(self.model.clone().expect("just loaded"))
    }

    /// `pose` put on the shape source by the route the method chooses: the geometric transfer,
    /// or the model's result, refined and registered onto the pose source unless the settings
    /// say otherwise.
    pub fn transfer(&mut self, pose: &PoseSource) -> Result<Mesh> {
        match (self.route(pose)?, pose) {
            (Route::Geometric, PoseSource::Mesh(mesh)) => self
                .geometric()?
                .transfer(mesh)
                .map_err(InferError::Transfer),
            (Route::Geometric, PoseSource::Points(_)) => unreachable!("routed by shared faces"),
            (Route::Model, pose) => {
                let model = self.needed_model()?;
                let placed = self.placed(pose, &model)?;
                let code = placed.encode(&model)?;
                if !self.settings.refine {
                    return self.decode(&code); // raw: the network's alone
                }
                let surface = placed.surface();
                let code = if self.settings.fit {
                    self.fit_onto(&model, &code, &surface)?
                } else {
                    code
                };
                let result = self.decode(&code)?;
                self.register(&model, result, &surface)
            }
        }
    }

    /// `code` fitted to `pose`'s surface ([`Model::fit_pose`], the pose source matched at the
    /// shape source's area), whatever the settings: the code a front end that moves codes
    /// (the viewer's sliders) starts from, where [`Pipeline::transfer`] fits as the settings
    /// say.
    pub fn fit(&mut self, code: &PoseCode, pose: &PoseSource) -> Result<PoseCode> {
        let model = self.needed_model()?;
        let surface = self.placed(pose, &model)?.surface();
        self.fit_onto(&model, code, &surface)
    }

    /// `code` decoded onto the shape source, refined and registered onto `pose`'s surface as
    /// the settings say: the last steps of [`Pipeline::transfer`] for a code given (a fitted
    /// one, [`Pipeline::fit`]).
    pub fn decode_onto(&mut self, code: &PoseCode, pose: &PoseSource) -> Result<Mesh> {
        let result = self.decode(code)?;
        if !self.registers() {
            return Ok(result);
        }
        let model = self.needed_model()?;
        let surface = self.placed(pose, &model)?.surface();
        self.register(&model, result, &surface)
    }

    /// `code` fitted to the pose source's `surface` where `model` reads it.
    fn fit_onto(&mut self, model: &Model, code: &PoseCode, surface: &Surface) -> Result<PoseCode> {
        let (_, shape) = self.canonical(model)?;
        let scale = surface.scale_to(shape.area());
        model.fit_pose(code, &shape, surface.vertices(), scale)
    }

    /// The model's pose code of `pose`.
    pub fn encode(&mut self, pose: &PoseSource) -> Result<PoseCode> {
        let model = self.needed_model()?;
        self.placed(pose, &model)?.encode(&model)
    }

    /// The pose codes of `pose` and of the shape source, in one batch where the vertex counts
    /// agree.
    pub fn codes(&mut self, pose: &Mesh) -> Result<Codes> {
        let model = self.needed_model()?;
        let pose = self.canonical_pose(pose, &model)?;
        let (_, shape) = self.canonical(&model)?;
        let mut codes = model.encode_poses(&[&pose, &shape])?;
        let shape = codes.pop().expect("two codes");
        let pose = codes.pop().expect("two codes");
        Ok(Codes { pose, shape })
    }

    /// The shape source re-posed by `code` through the model, refined unless the settings say
    /// otherwise.
    pub fn decode(&mut self, code: &PoseCode) -> Result<Mesh> {
        let model = self.needed_model()?;
        let (placement, shape) = self.canonical(&model)?;
        let raw = model.decode(code, &shape)?;
        self.finish(self.back(placement, &raw)?)
    }

    /// The geometric transfer's per-vertex rotations of `pose` (which must share the shape
    /// source's faces), for [`Pipeline::blend`].
    pub fn rotations(&mut self, pose: &Mesh) -> Result<Vec<DMat3>> {
        Method::Geometric
            .route(Some(pose), &self.shape)
            .map_err(InferError::Geom)?;
        self.geometric()?
            .rotations(pose)
            .map_err(InferError::Transfer)
    }

    /// The shape source with `rotations` (of `pose`, [`Pipeline::rotations`]) blended from
    /// none (0) to all (1); outside [0, 1] extrapolates.
    pub fn blend(&mut self, pose: &Mesh, rotations: &[DMat3], t: f64) -> Result<Mesh> {
        self.geometric()?
            .solve_blend(pose, rotations, t)
            .map_err(InferError::Transfer)
    }

    /// The model for a pose that needs it, or why there is none.
    fn needed_model(&mut self) -> Result<Arc<Model>> {
        let why = match self.settings.method {
            Method::Model => "the model method was asked for",
            _ => "the pose source does not share the shape source's faces",
        };
        self.model().map_err(|source| InferError::ModelNeeded {
            why,
            source: Box::new(source),
        })
    }

    /// How the shape source is put where `model` reads it, and the shape source put there,
    /// the first time.
    fn canonical(&mut self, model: &Model) -> Result<(Placement, Arc<Mesh>)> {
        if self.canonical.is_none() {
            let frame = self
                .settings
                .axes
                .frame_of(&self.shape)
                .map_err(InferError::Geom)?;
            let placement = Placement::new(frame, self.shape.positions(), model);
            let placed = self
                .shape
                .with_positions(placement.to_model(self.shape.positions()))?;
            self.canonical = Some((placement, Arc::new(placed)));
        }
        Ok(self.canonical.clone().expect("just made"))
    }

    /// How a pose source mesh is put where `model` reads it (its own frame given or detected).
    fn pose_placement(&self, pose: &Mesh, model: &Model) -> Result<Placement> {
        let frame = self
            .settings
            .axes
            .frame_of(pose)
            .map_err(InferError::Geom)?;
        Ok(Placement::new(frame, pose.positions(), model))
    }

    /// A pose source mesh where `model` reads it.
    fn canonical_pose(&self, pose: &Mesh, model: &Model) -> Result<Mesh> {
        let placement = self.pose_placement(pose, model)?;
        Ok(pose.with_positions(placement.to_model(pose.positions()))?)
    }

    /// A pose source where `model` reads it: a mesh in its own frame (given or detected), a
    /// point set in the frame the axes give.
    fn placed(&self, pose: &PoseSource, model: &Model) -> Result<Placed> {
        Ok(match pose {
            PoseSource::Mesh(mesh) => Placed::Mesh(self.canonical_pose(mesh, model)?),
            PoseSource::Points(points) => {
                let frame = self
                    .settings
                    .axes
                    .frame_of_points()
                    .map_err(InferError::Geom)?;
                Placed::Points(Placement::new(frame, points, model).to_model(points))
            }
        })
    }

    /// Whether the settings register a model's result (only a refined one).
    fn registers(&self) -> bool {
        self.settings.refine && self.settings.register
    }

    /// A refined result registered onto the pose source's `surface` (where
    /// `model` reads it) and refined again, as the settings say. The registration runs where
    /// the model reads the shape source (so that it turns and scales with its inputs), and is
    /// factored for the shape source placed there the first time.
    fn register(&mut self, model: &Model, result: Mesh, surface: &Surface) -> Result<Mesh> {
        if !self.registers() {
            return Ok(result);
        }
        let (placement, placed) = self.canonical(model)?;
        if self.registration.is_none() {
            let registration = Registration::new(&placed, RegisterOptions::default())
                .map_err(InferError::Transfer)?;
            self.registration = Some(registration);
        }
        let registration = self.registration.as_ref().expect("just made");
        let fitted: Vec<Vec3> = registration
            .fit(&placement.to_model(result.positions()), surface)
            .map_err(InferError::Transfer)?;
        self.finish(
            self.shape
                .with_positions(placement.back_from_model(&fitted))?,
        )
    }

    /// A result where the model reads the shape source put back into the shape source's frame
    /// and units.
    fn back(&self, placement: Placement, result: &Mesh) -> Result<Mesh> {
        Ok(self
            .shape
            .with_positions(placement.back_from_model(result.positions()))?)
    }

    /// A model's result, refined when the settings say so.
    fn finish(&mut self, raw: Mesh) -> Result<Mesh> {
        if !self.settings.refine {
            return Ok(raw);
        }
        factored(&mut self.refiner, &self.shape, TransferOptions::REFINE)?
            .transfer(&raw)
            .map_err(InferError::Transfer)
    }

    fn geometric(&mut self) -> Result<&ShapeTransfer> {
        factored(&mut self.geometric, &self.shape, TransferOptions::default())
    }
}

/// The transfer onto `shape` with `options`, factored into `cell` the first time.
fn factored<'c>(
    cell: &'c mut Option<ShapeTransfer>,
    shape: &Mesh,
    options: TransferOptions,
) -> Result<&'c ShapeTransfer> {
    if cell.is_none() {
        *cell = Some(ShapeTransfer::new(shape, options).map_err(InferError::Transfer)?);
    }
    Ok(cell.as_ref().expect("just built"))
}
