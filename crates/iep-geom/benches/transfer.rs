//! The pose transfer through vertex correspondence on the bundled 6,890-vertex bodies
//! (`assets/a.obj` in its pose onto `assets/b.obj`): one transfer with the shape source's
//! factorisation reused ([`ShapeTransfer::transfer`]) and with it included
//! ([`correspondence_transfer`]), and its parts, on one thread and on all of them.
//!
//! `cargo bench -p iep-geom --bench transfer`; `python-train/benchmarks/transfer_vs_peers.py`
//! times the same transfer through the binding beside numpy/scipy and libigl in one run.

use criterion::{Criterion, criterion_group, criterion_main};
use iep_geom::{Mesh, ShapeTransfer, TransferOptions, correspondence_transfer, load_mesh};

fn asset(name: &str) -> Mesh {
    let path = format!("{}/../../assets/{name}", env!("CARGO_MANIFEST_DIR"));
    load_mesh(path).expect("the bundled sample meshes")
}

fn transfer(c: &mut Criterion) {
    let (pose, shape) = (asset("a.obj"), asset("b.obj"));
    let options = TransferOptions::default();
    for threads in [1, rayon::current_num_threads()] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool");
        let mut group = c.benchmark_group(format!("transfer_6890/{threads}_thread(s)"));
        // Each call runs inside the pool, so rayon's parallel loops get `threads` threads.
        let run = |f: &(dyn Fn() + Sync)| pool.install(f);
        let prefactored = ShapeTransfer::new(&shape, options).unwrap();
        let rotations = prefactored.rotations(&pose).unwrap();
        group.bench_function("factorisation reused", |b| {
            b.iter(|| run(&|| drop(prefactored.transfer(&pose).unwrap())));
        });
        group.bench_function("factorisation included", |b| {
            b.iter(|| run(&|| drop(correspondence_transfer(&pose, &shape, &options).unwrap())));
        });
        group.bench_function("factorisation alone", |b| {
            b.iter(|| run(&|| drop(ShapeTransfer::new(&shape, options).unwrap())));
        });
        group.bench_function("local step (rotations)", |b| {
            b.iter(|| run(&|| drop(prefactored.rotations(&pose).unwrap())));
        });
        group.bench_function("global step (solve)", |b| {
            b.iter(|| run(&|| drop(prefactored.solve_blend(&pose, &rotations, 1.0).unwrap())));
        });
        group.finish();
    }
}

criterion_group!(benches, transfer);
criterion_main!(benches);
