//! The pose transfer through vertex correspondence on the bundled 6,890-vertex bodies
//! (`assets/a.obj` in its pose onto `assets/b.obj`): one transfer with the shape source's
//! factorisation reused ([`ShapeTransfer::transfer`]) and with it included
//! ([`correspondence_transfer`]), and its parts, on one thread and on all of them; and a
//! motion retargeted frame by frame on one thread (frames a second, criterion's throughput),
//! through shared faces and through a surface map onto b with its vertices reordered
//! ([`MappedTransfer`], what `iep retarget` does after its anchor frame where the faces
//! differ).
//!
//! `cargo bench -p iep-geom --bench transfer`; `python-train/benchmarks/transfer_vs_peers.py`
//! times the same transfer through the binding beside numpy/scipy and libigl in one run.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use iep_geom::{
    MappedTransfer, Mesh, ShapeTransfer, TransferOptions, correspondence_transfer, load_mesh,
};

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

/// Frames of a motion put on b one after the other, as `iep retarget` and the viewer do: b's
/// factorisation once, then each frame's rotations and solve.
fn retarget(c: &mut Criterion) {
    let (pose, shape) = (asset("a.obj"), asset("b.obj"));
    let options = TransferOptions::default();
    // A motion of a's body from b's pose to a's (a's rotations blended in).
    let onto_a = ShapeTransfer::new(&pose, options).unwrap();
    let frames: Vec<Mesh> = (0..8)
        .map(|k| onto_a.transfer_blend(&shape, f64::from(k) / 7.0).unwrap())
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a thread pool");
    let onto_b = ShapeTransfer::new(&shape, options).unwrap();
    let mut group = c.benchmark_group("retarget_6890/1_thread");
    group.throughput(Throughput::Elements(frames.len() as u64));
    group.bench_function("frames, factorisation reused", |b| {
        b.iter(|| {
            pool.install(|| {
                for frame in &frames {
                    drop(onto_b.transfer(frame).unwrap());
                }
            });
        });
    });
    // b with its vertices in reverse order (other faces), known in the first frame's pose.
    let n = shape.vertex_count() as u32;
    let reverse = |p: &[glam::Vec3]| p.iter().rev().copied().collect::<Vec<_>>();
    let faces = shape.faces().iter().map(|f| f.map(|v| n - 1 - v)).collect();
    let reversed = Mesh::new(reverse(shape.positions()), faces).unwrap();
    let posed = reverse(onto_b.transfer(&frames[0]).unwrap().positions());
    let mapped = MappedTransfer::new(&frames[0], &reversed, &posed, options).unwrap();
    group.bench_function("frames through a surface map", |b| {
        b.iter(|| {
            pool.install(|| {
                for frame in &frames {
                    drop(mapped.transfer(frame.positions()).unwrap());
                }
            });
        });
    });
    group.finish();
}

criterion_group!(benches, transfer, retarget);
criterion_main!(benches);
