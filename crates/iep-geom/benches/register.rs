//! Test-time registration on the bundled 6,890-vertex bodies: `assets/b.obj` fitted onto
//! `assets/a.obj`'s surface with the default options, from b as it is (far from a's pose) and
//! from the geometric transfer's answer (near it, as a model's refined result is), on one
//! thread and on all of them; the factorisation apart.
//!
//! `cargo bench -p iep-geom --bench register`

use criterion::{Criterion, criterion_group, criterion_main};
use iep_geom::{
    Mesh, RegisterOptions, Registration, Surface, TransferOptions, correspondence_transfer,
    load_mesh,
};

fn asset(name: &str) -> Mesh {
    let path = format!("{}/../../assets/{name}", env!("CARGO_MANIFEST_DIR"));
    load_mesh(path).expect("the bundled sample meshes")
}

fn register(c: &mut Criterion) {
    let (pose, shape) = (asset("a.obj"), asset("b.obj"));
    let near = correspondence_transfer(&pose, &shape, &TransferOptions::default()).unwrap();
    let onto = Surface::of_mesh(&pose);
    for threads in [1, rayon::current_num_threads()] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool");
        let mut group = c.benchmark_group(format!("register_6890/{threads}_thread(s)"));
        group.sample_size(10);
        let run = |f: &(dyn Fn() + Sync)| pool.install(f);
        let registration = Registration::new(&shape, RegisterOptions::default()).unwrap();
        group.bench_function("fit, from b", |b| {
            b.iter(|| run(&|| drop(registration.fit(shape.positions(), &onto).unwrap())));
        });
        group.bench_function("fit, from near a's pose", |b| {
            b.iter(|| run(&|| drop(registration.fit(near.positions(), &onto).unwrap())));
        });
        group.bench_function("factorisation", |b| {
            b.iter(|| {
                run(&|| drop(Registration::new(&shape, RegisterOptions::default()).unwrap()));
            });
        });
        group.bench_function("the pose source's surface", |b| {
            b.iter(|| run(&|| drop(Surface::of_mesh(&pose))));
        });
        group.finish();
    }
}

criterion_group!(benches, register);
criterion_main!(benches);
