//! The geodesic cost of IEP-GAN (the paper's Table 1) on the bundled 6,890-vertex body:
//! global all-pairs geodesics, regional geodesics around random seeds, regional adaptive
//! (distortion ranking + 4 patches of 300 vertices), and Laplacian construction.
//!
//! `cargo bench -p iep-geom`; the peers script `python-train/benchmarks/geodesic_vs_peers.py`
//! times the same work through the Python binding and scipy in one run.

use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use iep_geom::{
    Connectivity, DEFAULT_ALL_PAIRS_BUDGET, DEFAULT_PATCH_SIZE, DEFAULT_SEEDS, GeodesicGraph, Mesh,
    PathTrees, cotan_laplacian, distortion_ranking, load_mesh, mass_matrix, regional_batch, top_n,
    uniform_laplacian,
};
use rand::SeedableRng;
use rand::seq::index::sample;
use rand_chacha::ChaCha8Rng;

fn body() -> Mesh {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/body_6890.obj");
    load_mesh(path).expect("the bundled benchmark body")
}

fn random_seeds(n: usize, seed: u64) -> Vec<u32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    sample(&mut rng, n, DEFAULT_SEEDS)
        .into_iter()
        .map(|v| v as u32)
        .collect()
}

fn regional_adaptive(mesh: &Mesh, graph: &GeodesicGraph) -> usize {
    let seeds = top_n(&distortion_ranking(mesh), DEFAULT_SEEDS);
    graph.regional(&seeds, DEFAULT_PATCH_SIZE).unwrap().len()
}

fn geodesics(c: &mut Criterion) {
    let mesh = body();
    let mut group = c.benchmark_group("geodesic");
    for connectivity in [Connectivity::Edges, Connectivity::EdgesAndOpposite] {
        let graph = GeodesicGraph::new(&mesh, connectivity);
        let mode = format!("{connectivity:?}");
        group.bench_function(format!("single_source/{mode}"), |b| {
            b.iter(|| graph.single_source(0).unwrap());
        });
        let patch = graph.nearest(0, DEFAULT_PATCH_SIZE).unwrap();
        group.bench_function(format!("patch_300x300/{mode}"), |b| {
            b.iter(|| graph.patch_geodesics(&patch).unwrap());
        });
        let seeds = random_seeds(mesh.vertex_count(), 7);
        group.bench_function(format!("regional_random_4x300/{mode}"), |b| {
            b.iter(|| graph.regional(&seeds, DEFAULT_PATCH_SIZE).unwrap());
        });
        group.bench_function(format!("regional_adaptive_4x300/{mode}"), |b| {
            b.iter(|| regional_adaptive(&mesh, &graph));
        });
    }
    group.finish();

    let mut global = c.benchmark_group("geodesic_global");
    global
        .sample_size(10)
        .measurement_time(Duration::from_secs(20));
    let graph = GeodesicGraph::new(&mesh, Connectivity::Edges);
    global.bench_function("all_pairs/Edges", |b| {
        b.iter(|| graph.all_pairs(DEFAULT_ALL_PAIRS_BUDGET).unwrap());
    });
    global.finish();
}

fn laplacians(c: &mut Criterion) {
    let mesh = body();
    let mut group = c.benchmark_group("laplacian");
    group.bench_function("topology", |b| {
        b.iter(|| Mesh::new(mesh.positions().to_vec(), mesh.faces().to_vec()).unwrap());
    });
    group.bench_function("uniform", |b| b.iter(|| uniform_laplacian(&mesh)));
    group.bench_function("cotangent", |b| b.iter(|| cotan_laplacian(&mesh)));
    group.bench_function("mass", |b| b.iter(|| mass_matrix(&mesh)));
    group.bench_function("ranking", |b| b.iter(|| distortion_ranking(&mesh)));
    group.finish();
}

/// What the intrinsic loss costs a training iteration of batch 4 on the bundled body: the
/// shortest-path trees of 4 × 300-vertex top-ranked patches of each of 4 meshes, then the
/// paths measured on other link lengths (forward) and the gradient back (backward).
fn intrinsic(c: &mut Criterion) {
    let mesh = body();
    let graph = GeodesicGraph::new(&mesh, Connectivity::Edges);
    let seeds = top_n(&distortion_ranking(&mesh), DEFAULT_SEEDS);
    let poses: Vec<GeodesicGraph> = (0..4)
        .map(|_| graph.with_positions(mesh.positions()).unwrap())
        .collect();
    let batch: Vec<(&GeodesicGraph, &[u32])> = poses.iter().map(|g| (g, &seeds[..])).collect();
    let mut group = c.benchmark_group("intrinsic");
    group.bench_function("path_trees/1x4x300", |b| {
        b.iter(|| PathTrees::regional(&batch[..1], DEFAULT_PATCH_SIZE).unwrap());
    });
    group.bench_function("path_trees/4x4x300", |b| {
        b.iter(|| PathTrees::regional(&batch, DEFAULT_PATCH_SIZE).unwrap());
    });
    group.bench_function("regional_batch/4x4x300", |b| {
        b.iter(|| regional_batch(&batch, DEFAULT_PATCH_SIZE).unwrap());
    });
    let trees = PathTrees::regional(&batch, DEFAULT_PATCH_SIZE).unwrap();
    let (p, n) = (mesh.positions(), mesh.vertex_count() as u32);
    let lengths: Vec<f32> = trees
        .links()
        .iter()
        .map(|&[a, b]| p[(a % n) as usize].distance(p[(b % n) as usize]))
        .collect();
    group.bench_function("path_lengths/4x4x300", |b| {
        b.iter(|| trees.path_lengths(&lengths).unwrap());
    });
    let grad = vec![1.0; trees.pair_count()];
    group.bench_function("backward/4x4x300", |b| {
        b.iter(|| trees.backward(&grad).unwrap());
    });
    group.finish();
}

criterion_group!(benches, geodesics, intrinsic, laplacians);
criterion_main!(benches);
