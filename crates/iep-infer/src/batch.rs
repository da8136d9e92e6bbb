//! Writing many results into one folder (a folder of pose sources, the frames of a motion):
//! each atomically as `{name}.obj`, resumable, with an optional glTF file that plays them.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use iep_geom::Mesh;

use crate::error::{InferError, Result};

/// One result to make: its name (the output is `{name}.obj`) and where its pose comes from,
/// for messages.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Job {
    /// The output's name, without `.obj`.
    pub name: String,
    /// The pose source's file, or a motion's frame.
    pub origin: String,
}

/// Where and how a batch is written.
#[derive(Debug, Clone, Copy)]
pub struct Batch<'a> {
    /// The folder (made when missing).
    pub out: &'a Path,
    /// Leave results that already exist as they are (each was written whole, atomically), so
    /// that an interrupted run finishes the rest.
    pub skip_existing: bool,
    /// Also write every result, in order, as one glTF 2.0 binary file (the frames as morph
    /// targets, with an animation at this many frames a second).
    pub glb: Option<(&'a Path, f32)>,
}

/// What a batch did, besides the results.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Written {
    /// Each job's output, in the jobs' order.
    pub paths: Vec<PathBuf>,
    /// Results that existed already and were kept.
    pub kept: usize,
    /// Partial files a killed run had left, removed first.
    pub removed: usize,
}

impl Batch<'_> {
    /// Makes `make(k)` for each job `k` and writes it to `out/{name}.obj`, atomically;
    /// `progress(done, todo)` after each. Two jobs of one name (`x.obj` and `x.ply` in one
    /// folder) are an error before anything is made. `make`'s errors are the caller's own
    /// type, which takes this crate's.
    ///
    /// ```
    /// use iep_infer::{Batch, Job};
    /// let dir = tempfile::tempdir()?;
    /// let jobs = ["x.obj", "x.ply"].map(|f| Job { name: "x".into(), origin: f.into() });
    /// let batch = Batch { out: dir.path(), skip_existing: false, glb: None };
    /// let make = |_| -> iep_infer::Result<iep_geom::Mesh> { unreachable!() };
    /// let error = batch.write(&jobs, make, |_, _| ()).unwrap_err();
    /// assert!(error.to_string().contains("x.obj and x.ply would both be written to"));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn write<E: From<InferError>>(
        &self,
        jobs: &[Job],
        mut make: impl FnMut(usize) -> std::result::Result<Mesh, E>,
        mut progress: impl FnMut(usize, usize),
    ) -> std::result::Result<Written, E> {
        let paths: Vec<PathBuf> = jobs
            .iter()
            .map(|j| self.out.join(format!("{}.obj", j.name)))
            .collect();
        let mut seen = HashMap::new();
        for (job, path) in jobs.iter().zip(&paths) {
            if let Some(first) = seen.insert(path, &job.origin) {
                return Err(InferError::SameOutput {
                    first: first.clone(),
                    second: job.origin.clone(),
                    path: path.clone(),
                }
                .into());
            }
        }
        std::fs::create_dir_all(self.out).map_err(|error| InferError::Folder {
            path: self.out.to_path_buf(),
            error,
        })?;
        let removed = iep_geom::fs::remove_partial_files(self.out).map_err(InferError::Geom)?;
        let todo: Vec<usize> = (0..jobs.len())
            .filter(|&k| !(self.skip_existing && paths[k].exists()))
            .collect();
        // The glTF file wants every result: those made now are kept, those kept from an earlier
        // run are read back.
        let mut made: Vec<Option<Mesh>> = vec![None; jobs.len()];
        for (done, &k) in todo.iter().enumerate() {
            let result = make(k)?;
            iep_geom::save_mesh(&paths[k], &result).map_err(InferError::Geom)?;
            if self.glb.is_some() {
                made[k] = Some(result);
            }
            progress(done + 1, todo.len());
        }
        if let Some((glb, fps)) = self.glb {
            write_glb(glb, fps, jobs, &paths, made)?;
        }
        Ok(Written {
            kept: jobs.len() - todo.len(),
            removed,
            paths,
        })
    }
}

/// Every result as one glTF file: `made` where a result was made now, else read back from
/// its path (kept from an earlier run).
fn write_glb(
    glb: &Path,
    fps: f32,
    jobs: &[Job],
    paths: &[PathBuf],
    made: Vec<Option<Mesh>>,
) -> Result<()> {
    let frames = made
        .into_iter()
        .zip(paths)
        .map(|(mesh, path)| match mesh {
            Some(mesh) => Ok(mesh),
            None => iep_geom::load_mesh(path).map_err(InferError::Geom),
        })
        .collect::<Result<Vec<_>>>()?;
    let names: Vec<String> = jobs.iter().map(|j| j.name.clone()).collect();
    iep_geom::io::write_motion_glb(glb, &frames, &names, fps).map_err(InferError::Geom)
}
