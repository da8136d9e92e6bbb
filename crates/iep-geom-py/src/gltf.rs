//! glTF scenes: a character (or animal) at rest, and posed by its own animations.

use std::path::PathBuf;

use iep_geom::Mesh;
use iep_geom::io::GltfScene;
use numpy::{PyArray2, PyArray3};
use pyo3::prelude::*;

use crate::convert::*;

/// GltfScene(path): a glTF 2.0 file (.glb, or .gltf with its buffers beside it) read as one
/// mesh: every mesh instance of its scene a part, each part's vertices welded where the file
/// repeats a position, parts kept apart, in the file's coordinates (glTF: y up, facing +z,
/// metres). `rest()` is the mesh at rest (a skinned part in its bind pose); `clips` names
/// its animations; `posed(clip, t)` skins it at t seconds of one, `motion(name, fps)` samples a
/// whole one. Every pose has the rest mesh's vertex order and faces.
#[pyclass(name = "GltfScene", frozen)]
pub(crate) struct PyGltfScene {
    scene: GltfScene,
}

#[pymethods]
impl PyGltfScene {
    #[new]
    fn new(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let scene = py.detach(|| GltfScene::read(&path)).map_err(to_py_err)?;
        Ok(Self { scene })
    }

    /// rest() -> (V float32[n,3], F int64[m,3]): the scene at rest.
    fn rest<'py>(&self, py: Python<'py>) -> MeshArrays<'py> {
        mesh_arrays(py, self.scene.rest())
    }

    /// The animations' names, in the file's order (`animation {k}` for an unnamed one).
    #[getter]
    fn clips(&self) -> Vec<String> {
        self.scene
            .clip_names()
            .into_iter()
            .map(str::to_owned)
            .collect()
    }

    /// posed(clip, t) -> V float32[n,3]: the scene at `t` seconds of animation `clip` (its
    /// index in `clips`; a channel holds its ends outside its keys).
    fn posed<'py>(
        &self,
        py: Python<'py>,
        clip: usize,
        t: f32,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let mesh = py.detach(|| self.scene.posed(clip, t)).map_err(to_py_err)?;
        Ok(vec3_array(py, mesh.positions()))
    }

    /// motion(name=None, fps=None) -> (frames float32[k,n,3], fps): the animation `name` (the
    /// first where None) sampled from its first key to its last at `fps` frames a second (its
    /// own rate where None).
    #[pyo3(signature = (name = None, fps = None))]
    fn motion<'py>(
        &self,
        py: Python<'py>,
        name: Option<&str>,
        fps: Option<f32>,
    ) -> PyResult<(Bound<'py, PyArray3<f32>>, f32)> {
        let motion = py
            .detach(|| self.scene.motion(name, fps))
            .map_err(to_py_err)?;
        let n = self.scene.rest().vertex_count();
        let frames = poses_array(py, n, motion.frames().iter().map(Mesh::positions));
        let rate = motion.fps().expect("a glTF motion has its rate");
        Ok((frames, rate))
    }
}
