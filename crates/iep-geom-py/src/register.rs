//! Test-time registration: the `Registration` class.

use iep_geom::{RegisterOptions, Registration, Surface};
use numpy::PyArray2;
use pyo3::prelude::*;

use crate::convert::*;

/// Registration(S, F, rounds=None, iterations=None, weights=None, min_normal_cos=None,
/// outlier=None, reverse=None, match_area=None): a model's result fitted onto the pose source's surface with
/// the shape source (S, F) as the ARAP rest shape; its systems are factored here, once, for
/// every `fit`. Each option left None is iep-geom's default (`RegisterOptions::default()`, the
/// one `iep` uses); iep-geom's `register` module documents the steps and the options.
#[pyclass(name = "Registration", frozen)]
pub(crate) struct PyRegistration {
    registration: Registration,
}

#[pymethods]
impl PyRegistration {
    #[new]
    #[pyo3(signature = (s, f, rounds = None, iterations = None, weights = None,
        min_normal_cos = None, outlier = None, reverse = None, match_area = None))]
    #[allow(clippy::too_many_arguments)] // the options, each a keyword in Python
    fn new(
        py: Python<'_>,
        s: Positions<'_>,
        f: Faces<'_>,
        rounds: Option<usize>,
        iterations: Option<usize>,
        weights: Option<Vec<f64>>,
        min_normal_cos: Option<f32>,
        outlier: Option<f32>,
        reverse: Option<bool>,
        match_area: Option<bool>,
    ) -> PyResult<Self> {
        let shape = mesh(&s, &f)?;
        let default = RegisterOptions::default();
        let options = RegisterOptions {
            rounds: rounds.unwrap_or(default.rounds),
            iterations: iterations.unwrap_or(default.iterations),
            weights: weights.unwrap_or(default.weights),
            min_normal_cos: min_normal_cos.unwrap_or(default.min_normal_cos),
            outlier: outlier.unwrap_or(default.outlier),
            reverse: reverse.unwrap_or(default.reverse),
            match_area: match_area.unwrap_or(default.match_area),
        };
        let registration = py
            .detach(|| Registration::new(&shape, options))
            .map_err(to_py_err)?;
        Ok(Self { registration })
    }

    /// fit(X, P, FP=None) -> float32[n,3]: X (the shape source's faces) fitted onto the mesh
    /// (P, FP), or with FP None onto the point set P, in X's place.
    #[pyo3(signature = (x, p, fp = None))]
    fn fit<'py>(
        &self,
        py: Python<'py>,
        x: Positions<'py>,
        p: Positions<'py>,
        fp: Option<Faces<'py>>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let x = positions(&x, "X")?;
        let onto = match fp {
            Some(fp) => Surface::of_mesh(&mesh(&p, &fp)?),
            None => Surface::of_points(&positions(&p, "P")?),
        };
        let fitted = py
            .detach(|| self.registration.fit(&x, &onto))
            .map_err(to_py_err)?;
        Ok(vec3_array(py, &fitted))
    }
}
