//! `iep_geom`: the Python binding of iep-geom, over numpy arrays.
//!
//! Positions `V` are `float[n, 3]` and faces `F` are `int[m, 3]` (any float or integer dtype;
//! they are converted). Positions and geodesic distances come back as `float32` (iep-geom's
//! storage), vertex indices as `int64`, Laplacians as `scipy.sparse.csr_matrix` of `float64`.
//! Every function that does more than a pass over its arrays releases the GIL while the Rust
//! work runs. Bad input raises `ValueError`
//! (a file that cannot be read or written: `OSError`) with iep-geom's message, which names the
//! file, line or element. The paper's defaults are module constants (`DEFAULT_SEEDS`,
//! `DEFAULT_PATCH_SIZE`, `DEFAULT_LAMBDA`, `MAX_SMOOTHING_ITERATIONS`, …), and `iep_geom.pyi`
//! beside this crate gives editors and type checkers every signature.

mod arap;
mod convert;
mod frame;
mod functions;
mod geodesic;
mod gltf;
mod register;
mod trees;

use iep_geom::TransferOptions;
use pyo3::prelude::*;

/// The geometry of IEP-GAN pose transfer (iep-geom), over numpy arrays.
#[pymodule]
#[pyo3(name = "iep_geom")]
fn iep_geom_py(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // The paper's defaults and the refinement's options, so that Python does not retype them.
    m.add("DEFAULT_SEEDS", iep_geom::DEFAULT_SEEDS)?;
    m.add("DEFAULT_PATCH_SIZE", iep_geom::DEFAULT_PATCH_SIZE)?;
    m.add("DEFAULT_LAMBDA", iep_geom::DEFAULT_LAMBDA)?;
    m.add(
        "MAX_SMOOTHING_ITERATIONS",
        *iep_geom::smoothing::GROUP_ITERATIONS.end(),
    )?;
    m.add(
        "DEFAULT_DISTORTION_SAMPLES",
        iep_geom::DEFAULT_DISTORTION_SAMPLES,
    )?;
    m.add("REFINE_ITERATIONS", TransferOptions::REFINE.iterations)?;
    m.add(
        "REFINE_POSITION_WEIGHT",
        TransferOptions::REFINE.position_weight,
    )?;
    m.add("REFINE_LINK_PARTS", TransferOptions::REFINE.link_parts)?;
    m.add_class::<geodesic::PyGeodesicGraph>()?;
    m.add_class::<trees::PyPathTrees>()?;
    m.add_class::<arap::PyArap>()?;
    m.add_class::<arap::PyMappedTransfer>()?;
    m.add_class::<register::PyRegistration>()?;
    m.add_class::<gltf::PyGltfScene>()?;
    m.add_function(wrap_pyfunction!(arap::correspondence_transfer, m)?)?;
    m.add_function(wrap_pyfunction!(arap::route, m)?)?;
    m.add_function(wrap_pyfunction!(frame::frame_rotation, m)?)?;
    m.add_function(wrap_pyfunction!(frame::unit_factor, m)?)?;
    m.add_function(wrap_pyfunction!(frame::nearest_pose, m)?)?;
    m.add_function(wrap_pyfunction!(functions::edge_length_error, m)?)?;
    m.add_function(wrap_pyfunction!(functions::surface_area, m)?)?;
    m.add_function(wrap_pyfunction!(functions::area_scale, m)?)?;
    m.add_function(wrap_pyfunction!(functions::load_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(functions::load_points, m)?)?;
    m.add_function(wrap_pyfunction!(functions::save_mesh_py, m)?)?;
    m.add_function(wrap_pyfunction!(functions::validate, m)?)?;
    m.add_function(wrap_pyfunction!(functions::uniform_laplacian, m)?)?;
    m.add_function(wrap_pyfunction!(functions::cotan_laplacian, m)?)?;
    m.add_function(wrap_pyfunction!(functions::mass_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(functions::smooth, m)?)?;
    m.add_function(wrap_pyfunction!(functions::smoothing_group, m)?)?;
    m.add_function(wrap_pyfunction!(functions::distortion_ranking, m)?)?;
    m.add_function(wrap_pyfunction!(functions::distortion_ranking_pair, m)?)?;
    m.add_function(wrap_pyfunction!(functions::top_n, m)?)?;
    m.add_function(wrap_pyfunction!(functions::keep_freed_memory, m)?)?;
    m.add_function(wrap_pyfunction!(functions::edges, m)?)?;
    m.add_function(wrap_pyfunction!(geodesic::dijkstra, m)?)?;
    m.add_function(wrap_pyfunction!(geodesic::patch, m)?)?;
    m.add_function(wrap_pyfunction!(geodesic::patch_geodesics, m)?)?;
    m.add_function(wrap_pyfunction!(geodesic::all_pairs_geodesics, m)?)?;
    m.add_function(wrap_pyfunction!(geodesic::path_incidence, m)?)?;
    m.add_function(wrap_pyfunction!(functions::geodesic_distortion, m)?)?;
    m.add_function(wrap_pyfunction!(functions::pmd, m)?)?;
    m.add_function(wrap_pyfunction!(functions::disentanglement_error, m)?)?;
    Ok(())
}
