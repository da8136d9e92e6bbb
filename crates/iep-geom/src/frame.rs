//! Body frames: which way a mesh's body is up and which way it faces, so that a model trained
//! in one frame can read meshes that come in another (SMPL and FAUST are y-up and face +z; our
//! bodies are z-up and face −y, the **canonical** frame).
//!
//! [`Frame::detect`] reads a human body's frame from its surface:
//! - **up**: the principal axis of largest area-weighted variance (the body's length), pointing
//!   from the feet to the head. The head and feet are found intrinsically: the five geodesic
//!   farthest points of the surface are the head, the hands and the feet, and the head is the
//!   one nearest the other four along the surface, the feet the two farthest;
//! - **front**: the mean of two directions: the torso's least horizontal variance (the
//!   vertices far along the surface from every extremity: the torso is wider than it is deep),
//!   signed the way the toes point and weighted by how much wider than deep the torso is (a
//!   round waist says nothing), and the way the toes point from the rest of each foot, each
//!   toe weighted by how level it is (a foot pointing down says little);
//! - up is then **snapped** to the coordinate axis nearest it when within [`SNAP_DEGREES`],
//!   and the front, where up is an axis, to the nearest of the four axes perpendicular to it,
//!   since files almost always keep the body along their axes: a body that leans in its file
//!   keeps its lean instead of being stood up straight.
//!
//! It can be wrong for a body lying down, sitting or crouching (the length is no longer up),
//! for one-sided poses that make the torso deeper than wide, and for meshes that are not human
//! bodies; [`Frame::detect_with`] takes the up or front a user knows.
//!
//! ```
//! use iep_geom::frame::{Axis, Frame};
//! // SMPL's frame: y up, facing +z. A point a metre up is a metre up in the canonical frame.
//! let smpl = Frame::from_axes(Axis::PosY, Axis::PosZ).unwrap();
//! let canonical = smpl.to_canonical(&[glam::Vec3::Y]);
//! assert!(canonical[0].distance(glam::Vec3::Z) < 1e-6);
//! assert!(smpl.from_canonical(&canonical)[0].distance(glam::Vec3::Y) < 1e-6);
//! ```

use std::fmt;
use std::str::FromStr;

use glam::{DMat3, DVec3, Vec3};

use crate::error::{GeomError, Result};
use crate::mesh::Mesh;
use body::Body;

/// How far (in degrees) a detected axis may be from a coordinate axis and still be taken as it.
pub const SNAP_DEGREES: f64 = 30.0;

/// A direction along a coordinate axis, written `+x`, `-y`, `z` (the same as `+z`)…
///
/// ```
/// use iep_geom::frame::Axis;
/// assert_eq!("-y".parse::<Axis>().unwrap(), Axis::NegY);
/// assert_eq!("z".parse::<Axis>().unwrap().to_string(), "+z");
/// assert!("up".parse::<Axis>().unwrap_err().to_string().contains("+x"));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// `+x`.
    PosX,
    /// `-x`.
    NegX,
    /// `+y`.
    PosY,
    /// `-y`.
    NegY,
    /// `+z`.
    PosZ,
    /// `-z`.
    NegZ,
}

impl Axis {
    /// Every axis, `+x` first.
    pub const ALL: [Axis; 6] = [
        Axis::PosX,
        Axis::NegX,
        Axis::PosY,
        Axis::NegY,
        Axis::PosZ,
        Axis::NegZ,
    ];

    /// The unit vector.
    pub fn vector(self) -> DVec3 {
        match self {
            Axis::PosX => DVec3::X,
            Axis::NegX => DVec3::NEG_X,
            Axis::PosY => DVec3::Y,
            Axis::NegY => DVec3::NEG_Y,
            Axis::PosZ => DVec3::Z,
            Axis::NegZ => DVec3::NEG_Z,
        }
    }

    /// The axis nearest to the direction `v`.
    fn nearest(v: DVec3) -> Axis {
        *Axis::ALL
            .iter()
            .max_by(|a, b| a.vector().dot(v).total_cmp(&b.vector().dot(v)))
            .expect("six axes")
    }
}

impl fmt::Display for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self {
            Axis::PosX => "+x",
            Axis::NegX => "-x",
            Axis::PosY => "+y",
            Axis::NegY => "-y",
            Axis::PosZ => "+z",
            Axis::NegZ => "-z",
        };
        f.write_str(name)
    }
}

impl FromStr for Axis {
    type Err = GeomError;

    fn from_str(s: &str) -> Result<Axis> {
        let axis = match s.trim().to_ascii_lowercase().as_str() {
            "+x" | "x" => Axis::PosX,
            "-x" => Axis::NegX,
            "+y" | "y" => Axis::PosY,
            "-y" => Axis::NegY,
            "+z" | "z" => Axis::PosZ,
            "-z" => Axis::NegZ,
            _ => {
                return Err(GeomError::InvalidArgument(format!(
                    "{s:?} is not an axis: use one of +x, -x, +y, -y, +z, -z"
                )));
            }
        };
        Ok(axis)
    }
}

/// What a user says of their meshes' frames: the up and the front each given, or left to
/// detection (the default). The one policy every front end follows: a mesh's frame is
/// detected where not given ([`Frame::detect_with`]); a point set has no surface to read, so
/// its frame is what is given, and the canonical frame's up (+z) or front (−y) where not.
///
/// ```
/// use iep_geom::frame::{Axes, Axis, Frame};
/// let y_up = Axes { up: Some(Axis::PosY), front: Some(Axis::PosZ) };
/// assert_eq!(y_up.frame_of_points().unwrap(), Frame::from_axes(Axis::PosY, Axis::PosZ).unwrap());
/// assert_eq!(Axes::default().frame_of_points().unwrap(), Frame::CANONICAL);
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Axes {
    /// The body's up, if known.
    pub up: Option<Axis>,
    /// The way the body faces, if known.
    pub front: Option<Axis>,
}

impl Axes {
    /// The frame of a mesh: detected where not given.
    pub fn frame_of(&self, mesh: &Mesh) -> Result<Frame> {
        Frame::detect_with(mesh, self.up, self.front)
    }

    /// An error where both axes are given and lie on one line (no frame has them), so that a
    /// front end can refuse them before any work.
    ///
    /// ```
    /// use iep_geom::frame::{Axes, Axis};
    /// assert!(Axes { up: Some(Axis::PosX), front: Some(Axis::NegX) }.check().is_err());
    /// assert!(Axes { up: Some(Axis::PosX), front: None }.check().is_ok());
    /// ```
    pub fn check(&self) -> Result<()> {
        if let (Some(up), Some(front)) = (self.up, self.front) {
            Frame::from_axes(up, front).map_err(|_| {
                GeomError::InvalidArgument(format!(
                    "up {up} and front {front} lie on one line: the front must be perpendicular to up"
                ))
            })?;
        }
        Ok(())
    }

    /// The frame of a point set: as given, the canonical frame's axes where not.
    pub fn frame_of_points(&self) -> Result<Frame> {
        Frame::from_axes(
            self.up.unwrap_or(Axis::PosZ),
            self.front.unwrap_or(Axis::NegY),
        )
    }
}

/// A body's frame in its mesh's coordinates: its up and the way it faces, both unit and
/// perpendicular. [`Frame::to_canonical`] turns the mesh into the canonical frame (z up,
/// facing −y) about the origin, a proper rotation; [`Frame::from_canonical`] turns back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    up: DVec3,
    front: DVec3,
}

impl Frame {
    /// The canonical frame: z up, facing −y.
    pub const CANONICAL: Frame = Frame {
        up: DVec3::Z,
        front: DVec3::NEG_Y,
    };

    /// The frame with this `up` and `front` (any lengths; `front` is made perpendicular to
    /// `up`). An error where either is zero or not finite, or they are parallel.
    ///
    /// ```
    /// let f = iep_geom::frame::Frame::new(glam::DVec3::Y, glam::DVec3::new(0.0, 0.2, 1.0)).unwrap();
    /// assert!((f.front() - glam::DVec3::Z).length() < 1e-12);
    /// assert!(iep_geom::frame::Frame::new(glam::DVec3::Y, glam::DVec3::Y).is_err());
    /// ```
    pub fn new(up: DVec3, front: DVec3) -> Result<Frame> {
        let up = up.try_normalize().ok_or_else(|| bad_axes(up, front))?;
        let front = (front - up * up.dot(front))
            .try_normalize()
            .filter(|_| front.length() > 0.0 && front.normalize().dot(up).abs() < 0.999)
            .ok_or_else(|| bad_axes(up, front))?;
        Ok(Frame { up, front })
    }

    /// The frame of a file whose body is up along `up` and faces along `front`.
    pub fn from_axes(up: Axis, front: Axis) -> Result<Frame> {
        Frame::new(up.vector(), front.vector())
    }

    /// The frame of `mesh`'s body, detected (see the module's documentation).
    ///
    /// ```
    /// use iep_geom::frame::{Axis, Frame};
    /// // A capsule standing along y with a bump facing +z reads as up y (which end is the
    /// // head is what the body's extremities say; a capsule has none, so only the axis is
    /// // checked here).
    /// let body = iep_geom::primitives::icosphere(3);
    /// let tall = body
    ///     .with_positions(body.positions().iter().map(|p| *p * glam::Vec3::new(0.3, 1.0, 0.15)).collect())
    ///     .unwrap();
    /// let frame = Frame::detect(&tall).unwrap();
    /// assert!(frame.up().y.abs() > 0.99 && frame.front().z.abs() > 0.99);
    /// ```
    pub fn detect(mesh: &Mesh) -> Result<Frame> {
        Frame::detect_with(mesh, None, None)
    }

    /// [`Frame::detect`] with the up or the front (or both) given: only what is not given is
    /// detected, perpendicular to what is.
    pub fn detect_with(mesh: &Mesh, up: Option<Axis>, front: Option<Axis>) -> Result<Frame> {
        if let (Some(up), Some(front)) = (up, front) {
            return Frame::from_axes(up, front);
        }
        let body = Body::read(mesh)?;
        let up = match (up, front) {
            (Some(up), _) => up.vector(),
            (None, Some(front)) => {
                let front = front.vector();
                snap(body.length_axis(Some(front)))
            }
            (None, None) => snap(body.length_axis(None)),
        };
        let front = match front {
            Some(front) => front.vector(),
            None => snap_perpendicular(body.facing(up), up),
        };
        Frame::new(up, front)
    }

    /// Up, a unit vector in the mesh's coordinates.
    pub fn up(&self) -> DVec3 {
        self.up
    }

    /// The way the body faces, a unit vector perpendicular to [`Frame::up`].
    pub fn front(&self) -> DVec3 {
        self.front
    }

    /// The rotation from the mesh's coordinates into the canonical frame.
    pub fn rotation(&self) -> DMat3 {
        // Rows: the canonical x (the body's left, up × back), y (its back), z (its up).
        let back = -self.front;
        DMat3::from_cols(back.cross(self.up), back, self.up).transpose()
    }

    /// `points` turned into the canonical frame (about the origin).
    pub fn to_canonical(&self, points: &[Vec3]) -> Vec<Vec3> {
        turn(self.rotation(), points)
    }

    /// Canonical-frame `points` turned back into the mesh's coordinates.
    pub fn from_canonical(&self, points: &[Vec3]) -> Vec<Vec3> {
        turn(self.rotation().transpose(), points)
    }
}

fn bad_axes(up: DVec3, front: DVec3) -> GeomError {
    GeomError::InvalidArgument(format!(
        "up {up} and front {front} must be non-zero, finite and not parallel"
    ))
}

fn turn(rotation: DMat3, points: &[Vec3]) -> Vec<Vec3> {
    points
        .iter()
        .map(|p| (rotation * p.as_dvec3()).as_vec3())
        .collect()
}

/// `v` snapped to the nearest coordinate axis when within [`SNAP_DEGREES`] of it.
fn snap(v: DVec3) -> DVec3 {
    let axis = Axis::nearest(v).vector();
    if axis.dot(v) >= SNAP_DEGREES.to_radians().cos() {
        axis
    } else {
        v
    }
}

/// `v` made perpendicular to `up`, and where `up` is a coordinate axis, the nearest of the
/// four axes perpendicular to it (a file whose up is an axis has its front on one too).
fn snap_perpendicular(v: DVec3, up: DVec3) -> DVec3 {
    let v = (v - up * up.dot(v)).normalize_or_zero();
    if Axis::nearest(up).vector() != up {
        return v;
    }
    let flat = |a: &&Axis| a.vector().dot(up).abs() < 0.5;
    Axis::ALL
        .iter()
        .filter(flat)
        .max_by(|a, b| a.vector().dot(v).total_cmp(&b.vector().dot(v)))
        .map_or(v, |a| a.vector())
}

mod body;
#[cfg(test)]
mod tests;
