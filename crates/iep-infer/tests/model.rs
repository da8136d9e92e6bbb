//! Model::load against files that python-train's export code writes (tests/make_fixtures.py):
//! the contract's methods agree with each other, batches with single calls, and every way a
//! file can fail the contract is a typed error.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use iep_geom::Mesh;
use iep_infer::{Device, InferError, Model, PoseCode};

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

/// The fixture folder, written once per test run.
fn fixtures() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("iep-infer-fixtures");
        let status = Command::new(format!("{ROOT}/.venv/bin/python"))
            .arg(format!("{ROOT}/crates/iep-infer/tests/make_fixtures.py"))
            .arg(&dir)
            .status()
            .expect("python-train's venv (run scripts/setup.sh)");
        assert!(status.success(), "make_fixtures.py failed");
        dir
    })
}

fn model() -> Model {
    Model::load(fixtures().join("model.pt"), Device::Cpu).unwrap()
}

fn mesh(name: &str) -> Mesh {
    iep_geom::load_mesh(format!("{ROOT}/assets/{name}")).unwrap()
}

/// A shape source of another vertex count than the pose source (642 against 6,890): an
/// icosphere stretched to a body's proportions.
fn small_shape() -> Mesh {
    let sphere = iep_geom::primitives::icosphere(3);
    let scaled = sphere
        .positions()
        .iter()
        .map(|p| *p * iep_geom::glam::Vec3::new(0.3, 0.2, 0.9))
        .collect();
    sphere.with_positions(scaled).unwrap()
}

fn max_difference(a: &Mesh, b: &Mesh) -> f32 {
    a.positions()
        .iter()
        .zip(b.positions())
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0, f32::max)
}

#[test]
fn transfer_is_decode_of_the_pose_code_and_keeps_the_shape_faces() {
    let model = model();
    let (pose, shape) = (mesh("a.obj"), small_shape());
    let code = model.encode_pose(&pose).unwrap();
    assert_eq!(code.0.len(), model.metadata().pose_dim);
    let decoded = model.decode(&code, &shape).unwrap();
    let transferred = model.transfer(&pose, &shape).unwrap();
    assert!(max_difference(&decoded, &transferred) < 1e-5);
    assert_eq!(transferred.faces(), shape.faces());
    assert_eq!(transferred.vertex_count(), shape.vertex_count());
    assert!(
        max_difference(&transferred, &shape) > 1e-3,
        "the model changed nothing"
    );
}

#[test]
fn batches_equal_single_calls() {
    let model = model();
    let (a, b, small) = (mesh("a.obj"), mesh("b.obj"), small_shape());
    let codes = model.encode_poses(&[&a, &b, &small]).unwrap();
    for (code, m) in codes.iter().zip([&a, &b, &small]) {
        let single = model.encode_pose(m).unwrap();
        assert!(
            code.0
                .iter()
                .zip(&single.0)
                .all(|(x, y)| (x - y).abs() < 1e-5)
        );
    }
    let batch = model.transfer_batch(&[&a, &b], &[&b, &a]).unwrap();
    assert!(max_difference(&batch[0], &model.transfer(&a, &b).unwrap()) < 1e-5);
    assert!(max_difference(&batch[1], &model.transfer(&b, &a).unwrap()) < 1e-5);
    let mixed = model.transfer_batch(&[&a, &small], &[&small, &b]).unwrap();
    assert!(max_difference(&mixed[1], &model.transfer(&small, &b).unwrap()) < 1e-5);
    assert!(matches!(
        model.transfer_batch(&[&a], &[&a, &b]),
        Err(InferError::Shape { .. })
    ));
}

#[test]
fn runs_on_a_background_thread() {
    let model = model();
    let (pose, shape) = (mesh("a.obj"), mesh("b.obj"));
    let expected = model.transfer(&pose, &shape).unwrap();
    let got = std::thread::spawn(move || model.transfer(&pose, &shape).unwrap())
        .join()
        .unwrap();
    assert!(max_difference(&got, &expected) < 1e-6);
}

#[test]
fn pose_code_arithmetic_reaches_both_ends() {
    let model = model();
    let shape = mesh("b.obj");
    let (a, b) = (
        model.encode_pose(&mesh("a.obj")).unwrap(),
        model.encode_pose(&mesh("b.obj")).unwrap(),
    );
    let end = model.decode(&a.lerp(&b, 1.0), &shape).unwrap();
    assert!(max_difference(&end, &model.decode(&b, &shape).unwrap()) < 1e-5);
    let pca = &model.metadata().pose_pca;
    let moved = a.along(pca, 0, 1.0);
    let step: f32 = moved
        .0
        .iter()
        .zip(&a.0)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f32>()
        .sqrt();
    assert!((step - pca.std[0]).abs() < 1e-3 * pca.std[0].max(1.0));
    let wrong = PoseCode(vec![0.0; 3]);
    assert!(matches!(
        model.decode(&wrong, &shape),
        Err(InferError::Shape { .. })
    ));
}

#[test]
fn metadata_is_parsed() {
    let model = model();
    let meta = model.metadata();
    assert_eq!(meta.format, iep_infer::FORMAT);
    assert_eq!(meta.normalisation.centre, "bounding_box");
    assert!((meta.normalisation.scale - 0.93).abs() < 1e-9);
    assert_eq!(meta.training["vertex_count"], 6890);
    assert_eq!(meta.pose_pca.mean.len(), meta.pose_dim);
}

#[test]
fn a_missing_file_is_an_io_error() {
    let err = Model::load(fixtures().join("absent.pt"), Device::Cpu).unwrap_err();
    assert!(matches!(err, InferError::Io { .. }), "{err}");
    assert!(err.to_string().contains("absent.pt"));
}

#[test]
fn a_truncated_file_is_not_torchscript() {
    let err = Model::load(fixtures().join("truncated.pt"), Device::Cpu).unwrap_err();
    assert!(matches!(err, InferError::NotTorchScript { .. }), "{err}");
}

#[test]
fn a_module_without_the_contract_is_refused() {
    let err = Model::load(fixtures().join("no_contract.pt"), Device::Cpu).unwrap_err();
    assert!(
        matches!(
            err,
            InferError::MissingMethod {
                method: "metadata",
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn another_format_is_refused() {
    let err = Model::load(fixtures().join("format99.pt"), Device::Cpu).unwrap_err();
    assert!(
        matches!(
            err,
            InferError::Format {
                expected: iep_infer::FORMAT,
                found: 99,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn a_wrong_output_shape_is_refused() {
    let err = Model::load(fixtures().join("bad_output.pt"), Device::Cpu).unwrap_err();
    assert!(matches!(err, InferError::Shape { .. }), "{err}");
    // The fixture's encode_pose returns one value more than its metadata's pose_dim.
    let pose_dim = model().metadata().pose_dim;
    let found = format!("[1, {}]", pose_dim + 1);
    assert!(err.to_string().contains(&found), "{err}");
}

/// The model truncated at every 64th of its length, with bytes flipped (16 files, 1 to 121
/// flips), a state dict, an empty file and a folder: each load is a typed error naming the
/// file, or (a flip that lands where nothing is read) a model; no load panics or aborts.
#[test]
fn every_broken_model_file_is_an_error_naming_it() {
    use rand::{RngExt, SeedableRng};
    let model = std::fs::read(fixtures().join("model.pt")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut cases = vec![
        fixtures().join("state_dict.pt"),
        dir.path().join("folder.pt"),
    ];
    std::fs::create_dir(&cases[1]).unwrap();
    for k in 0..64 {
        let path = dir.path().join(format!("truncated_{k}.pt"));
        std::fs::write(&path, &model[..model.len() * k / 64]).unwrap();
        cases.push(path);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    for k in 0..16 {
        let mut flipped = model.clone();
        for _ in 0..1 + k * 8 {
            flipped[rng.random_range(0..model.len())] ^= 0xFF;
        }
        let path = dir.path().join(format!("flipped_{k}.pt"));
        std::fs::write(&path, flipped).unwrap();
        cases.push(path);
    }
    let mut loaded = Vec::new();
    for path in &cases {
        match Model::load(path, Device::Cpu) {
            Ok(_) => loaded.push(path.clone()),
            Err(err) => {
                let shown = path.display().to_string();
                assert!(err.to_string().contains(&shown), "{shown}: {err}");
            }
        }
    }
    // Truncations 0..64 include the empty file; almost every corruption is noticed.
    assert!(loaded.len() <= 8, "{loaded:?}");
    assert!(!loaded.iter().any(|p| p.ends_with("truncated_0.pt")));
}

/// Inputs at the edges of what a mesh can be: one triangle, a single vertex (one degenerate
/// face), a pose source of another vertex count, and a shape of 200,000 vertices (far above
/// any training set). Each is a finite result with the shape source's vertex count and faces,
/// or a typed error; non-finite or empty meshes cannot be built at all (`Mesh::new` refuses
/// them, tested in iep-geom).
#[test]
fn edge_case_inputs_are_results_or_typed_errors() {
    use iep_geom::glam::Vec3;
    let model = model();
    let triangle = Mesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 2]]).unwrap();
    let single = Mesh::new(vec![Vec3::ONE], vec![[0, 0, 0]]).unwrap();
    let big = iep_geom::primitives::grid(447, 446, 0.01);
    assert!(big.vertex_count() > 200_000);
    let body = mesh("a.obj");
    for (pose, shape, what) in [
        (&triangle, &triangle, "one triangle"),
        (&single, &body, "a single-vertex pose source"),
        (&body, &single, "a single-vertex shape source"),
        (&body, &small_shape(), "another vertex count"),
        (&body, &big, "200,000 vertices"),
    ] {
        match model.transfer(pose, shape) {
            Ok(out) => {
                eprintln!("{what}: a result");
                assert_eq!(out.vertex_count(), shape.vertex_count(), "{what}");
                assert_eq!(out.faces(), shape.faces(), "{what}");
                assert!(out.positions().iter().all(|p| p.is_finite()), "{what}");
            }
            Err(error) => {
                eprintln!("{what}: {error}");
                assert!(what.contains("single"), "{what}: {error}");
                assert!(error.to_string().contains("at least 3 vertices"), "{error}");
            }
        }
    }
}
