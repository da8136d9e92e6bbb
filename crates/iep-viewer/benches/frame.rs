//! The viewer's costs on whatever adapter wgpu gives (on a machine without a GPU: Mesa's
//! software rasteriser), with the bundled 6,890-vertex meshes and the bundled model:
//!
//! - `frame`: drawing the three views (1200×600 pixels in all), waited for on the GPU;
//! - `slider to result`: a new pose code decoded by the model, uploaded and drawn (the
//!   window adds one thread hop and egui's own frame);
//! - `slider to result (geometric)`: a new rotation blend solved by the geometric transfer
//!   (factored once for the pair), uploaded and drawn;
//! - `motion frame (geometric)`: one step of a playing motion: the next frame (a's body
//!   moving from its pose to b's) retargeted onto b with b's factorisations kept, and the
//!   pose and result views uploaded and drawn;
//! - `motion frame (model, mapped)`: the same step onto b with its vertices reordered (so
//!   that the model's route runs): the frame through the first frame's correspondence, as the
//!   window plays it ([`Retarget`]: the first frame's whole path made before timing), a placed
//!   as the window draws it ([`Scene::drawn`]), uploaded and drawn.
//!
//! `cargo bench -p iep-viewer --bench frame`

use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use iep_infer::{Device, Model, Retarget, Route};
use iep_viewer::camera::OrbitCamera;
use iep_viewer::controls::Controls;
use iep_viewer::inference::{pipeline, result_for};
use iep_viewer::offscreen::Offscreen;
use iep_viewer::role::{PerRole, Role};
use iep_viewer::scene::{Loaded, Scene};

const ASSETS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets");

fn bench(c: &mut Criterion) {
    let read = |name: &str| Loaded::read(&Path::new(ASSETS).join(name)).unwrap();
    let mut scene = Scene {
        pose: read("a.obj"),
        shape: read("b.obj"),
        result: None,
    };
    let model = Model::load(Path::new(ASSETS).join("model.pt"), Device::Cpu).unwrap();
    let pca = model.metadata().pose_pca.clone();
    let mut raw = pipeline(
        scene.shape.mesh.clone(),
        Some(Arc::new(model)),
        false,
        Default::default(),
    );
    let codes = raw.codes(&scene.pose.mesh).unwrap();
    let mut offscreen = Offscreen::new(400, 600).unwrap();
    eprintln!("adapter: {}", offscreen.adapter.name);
    scene.result = Some(Arc::new(raw.decode(&codes.pose).unwrap()));
    offscreen.set_scene(&scene, PerRole::default(), Default::default());
    let (min, max) = scene.bounds(Default::default());
    let camera = OrbitCamera::fit(min, max, 400.0 / 600.0);
    let wait = |o: &Offscreen| {
        o.device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    };

    let mut group = c.benchmark_group("viewer");
    group.sample_size(20);
    group.bench_function("frame (three 6890-vertex views)", |b| {
        b.iter(|| {
            let o = &offscreen;
            o.views
                .draw(&o.renderer, &o.device, &o.queue, &camera, false);
            wait(o);
        });
    });
    // One slider step: the next blend's result, uploaded and drawn.
    let mut slider = |name: &str, result_of: &mut dyn FnMut(f32) -> iep_geom::Mesh| {
        let mut blend = 0.0f32;
        group.bench_function(name, |b| {
            b.iter(|| {
                blend = if blend >= 1.0 { 0.0 } else { blend + 0.1 };
                let result = result_of(blend);
                let o = &mut offscreen;
                let colours = vec![iep_viewer::colormap::PLAIN; result.vertex_count()];
                o.views
                    .set_mesh(&o.device, &o.queue, Role::Result, Some((&result, &colours)));
                o.views
                    .draw(&o.renderer, &o.device, &o.queue, &camera, false);
                wait(o);
                black_box(result);
            });
        });
    };
    let controls = |blend| Controls {
        blend,
        ..Controls::reset(0)
    };
    slider("slider to result", &mut |blend| {
        let code = controls(blend).code(&codes.pose, &codes.shape, &pca);
        raw.decode(&code).unwrap()
    });
    // The geometric slider: a's rotations once, then a blend a step (as the worker does).
    let mut onto_b = pipeline(scene.shape.mesh.clone(), None, true, Default::default());
    let rotations = onto_b.rotations(&scene.pose.mesh).unwrap();
    slider("slider to result (geometric)", &mut |blend| {
        onto_b
            .blend(&scene.pose.mesh, &rotations, f64::from(blend))
            .unwrap()
    });
    let mut onto_a = pipeline(scene.pose.mesh.clone(), None, true, Default::default());
    let motion: Vec<Arc<iep_geom::Mesh>> = (0..=10)
        .map(|k| {
            let towards_b = controls(k as f32 / 10.0);
            Arc::new(
                result_for(&mut onto_a, &scene.shape.mesh, Route::Geometric, &towards_b).unwrap(),
            )
        })
        .collect();
    let mut frame = 0;
    group.bench_function("motion frame (geometric)", |b| {
        b.iter(|| {
            frame = (frame + 1) % motion.len();
            let pose = &motion[frame];
            let result = result_for(&mut onto_b, pose, Route::Geometric, &controls(1.0)).unwrap();
            let o = &mut offscreen;
            let colours = vec![iep_viewer::colormap::PLAIN; result.vertex_count()];
            for (role, mesh) in [(Role::Pose, &**pose), (Role::Result, &result)] {
                o.views
                    .set_mesh(&o.device, &o.queue, role, Some((mesh, &colours)));
            }
            o.views
                .draw(&o.renderer, &o.device, &o.queue, &camera, false);
            wait(o);
        });
    });
    // b with its vertices in reverse order: no shared faces, so the model's route.
    let n = scene.shape.mesh.vertex_count() as u32;
    let reversed = iep_geom::Mesh::new(
        scene.shape.mesh.positions().iter().rev().copied().collect(),
        scene
            .shape
            .mesh
            .faces()
            .iter()
            .map(|f| f.map(|v| n - 1 - v))
            .collect(),
    )
    .unwrap();
    let mut onto_reversed = pipeline(
        Arc::new(reversed.clone()),
        raw.model().ok(),
        true,
        Default::default(),
    );
    let mut retarget = Retarget::new(0, motion[0].as_ref().clone());
    retarget.frame(&mut onto_reversed, 0, &motion[0]).unwrap();
    let mut playing = Scene {
        shape: Loaded {
            mesh: Arc::new(reversed),
            path: "b reversed".into(),
        },
        ..scene.clone()
    };
    group.bench_function("motion frame (model, mapped)", |b| {
        b.iter(|| {
            frame = frame % (motion.len() - 1) + 1;
            let pose = &motion[frame];
            let result = retarget.frame(&mut onto_reversed, frame, pose).unwrap();
            playing.pose.mesh = pose.clone();
            let drawn = playing.drawn(Role::Pose, Default::default()).unwrap();
            let o = &mut offscreen;
            let colours = vec![iep_viewer::colormap::PLAIN; result.vertex_count()];
            for (role, mesh) in [(Role::Pose, &*drawn), (Role::Result, &result)] {
                o.views
                    .set_mesh(&o.device, &o.queue, role, Some((mesh, &colours)));
            }
            o.views
                .draw(&o.renderer, &o.device, &o.queue, &camera, false);
            wait(o);
        });
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
