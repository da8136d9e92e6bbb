//! Which method puts a pose on a body: the one policy every front end follows (the `iep`
//! command line and the viewer through iep-infer's pipeline, Python through the binding).
//! The geometric transfer through vertex correspondence needs a pose source with the shape
//! source's faces; the learned model (outside this crate) takes any two meshes, or a point
//! set as the pose source.

use std::fmt;
use std::str::FromStr;

use crate::error::{GeomError, Result};
use crate::mesh::Mesh;

/// How a pose is put on a body.
///
/// ```
/// use iep_geom::Method;
/// assert_eq!("auto".parse::<Method>().unwrap(), Method::Auto);
/// assert_eq!(Method::Geometric.to_string(), "geometric");
/// assert!("fast".parse::<Method>().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Method {
    /// Through vertex correspondence ([`crate::ShapeTransfer`]): the meshes must share faces;
    /// no model.
    Geometric,
    /// The learned model: any two meshes, or a point set as the pose source.
    Model,
    /// Geometric where the meshes share faces, the model otherwise.
    #[default]
    Auto,
}

impl Method {
    /// Every method, in the order the help lists them.
    pub const ALL: [Method; 3] = [Method::Geometric, Method::Model, Method::Auto];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Geometric => "geometric",
            Method::Model => "model",
            Method::Auto => "auto",
        }
    }

    /// The route this method takes for `pose` (`None`: a point set, without faces) on
    /// `shape`. The geometric method on a pose source without the shape source's faces is an
    /// error saying how they differ.
    ///
    /// ```
    /// use iep_geom::{Method, Route};
    /// let sphere = iep_geom::primitives::icosphere(1);
    /// let other = iep_geom::primitives::icosphere(2);
    /// assert_eq!(Method::Auto.route(Some(&sphere), &sphere).unwrap(), Route::Geometric);
    /// assert_eq!(Method::Auto.route(Some(&other), &sphere).unwrap(), Route::Model);
    /// assert_eq!(Method::Auto.route(None, &sphere).unwrap(), Route::Model);
    /// assert_eq!(Method::Model.route(Some(&sphere), &sphere).unwrap(), Route::Model);
    /// assert!(Method::Geometric.route(Some(&other), &sphere).is_err());
    /// ```
    pub fn route(self, pose: Option<&Mesh>, shape: &Mesh) -> Result<Route> {
        let shared = match pose {
            Some(pose) => shape.same_topology(pose).map_err(|e| e.to_string()),
            None => Err("it is a point set, without faces".to_string()),
        };
        match (self, shared) {
            (Method::Model, _) | (Method::Auto, Err(_)) => Ok(Route::Model),
            (Method::Geometric | Method::Auto, Ok(())) => Ok(Route::Geometric),
            (Method::Geometric, Err(why)) => Err(GeomError::NeedsSharedFaces(why)),
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = GeomError;

    fn from_str(name: &str) -> Result<Method> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                GeomError::InvalidArgument(format!("{name:?}: methods are geometric, model, auto"))
            })
    }
}

impl From<Route> for Method {
    /// The method that always takes this route.
    fn from(route: Route) -> Method {
        match route {
            Route::Geometric => Method::Geometric,
            Route::Model => Method::Model,
        }
    }
}

/// The path one transfer takes, as [`Method::route`] chooses it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Route {
    /// The geometric transfer through vertex correspondence.
    Geometric,
    /// The learned model (its result refined onto the shape source unless told otherwise).
    Model,
}

impl Route {
    /// A name for selectors and messages.
    pub fn name(self) -> &'static str {
        match self {
            Route::Geometric => "geometric (shared faces)",
            Route::Model => "model",
        }
    }
}
