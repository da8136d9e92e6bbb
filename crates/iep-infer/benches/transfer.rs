//! `transfer` of a 6,890-vertex pose source onto a 6,890-vertex shape source on the CPU, and
//! the same forward in Python (`torch.jit.load`) timed in the same run, reported as a ratio.
//!
//! `cargo bench -p iep-infer --bench transfer`. It runs the freshly initialised `cpu` network
//! that `crates/iep-infer/tests/make_fixtures.py` exports, which costs what a trained one does.

use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use criterion::Criterion;
use iep_geom::Mesh;
use iep_infer::{Device, Model};

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
const ROUNDS: usize = 8;
const CALLS: usize = 5;

fn python() -> String {
    format!("{ROOT}/.venv/bin/python")
}

fn model_file() -> PathBuf {
    let dir = PathBuf::from(ROOT).join("target/iep-infer-bench");
    let status = Command::new(python())
        .arg(format!("{ROOT}/crates/iep-infer/tests/make_fixtures.py"))
        .arg(&dir)
        .status()
        .expect("python-train's venv (run scripts/setup.sh)");
    assert!(status.success(), "make_fixtures.py failed");
    dir.join("model.pt")
}

/// A Python process holding the same model and inputs, which times `calls` forwards each
/// time it reads a line, and answers with their durations in milliseconds.
struct PythonPeer {
    child: std::process::Child,
    stdout: std::io::BufReader<std::process::ChildStdout>,
}

impl PythonPeer {
    /// With `tuned`, glibc keeps freed memory as [`iep_geom::keep_freed_memory`] makes it.
    fn start(model: &Path, tuned: bool) -> Self {
        let script = format!(
            r#"
import sys, time, warnings
import iep_geom, torch
warnings.simplefilter("ignore")
model = torch.jit.load({model:?})
pose = torch.from_numpy(iep_geom.load_mesh("{ROOT}/assets/a.obj")[0])[None]
shape = torch.from_numpy(iep_geom.load_mesh("{ROOT}/assets/b.obj")[0])[None]
with torch.no_grad():
    for _ in range(3):
        model(pose, shape)
    print("ready", flush=True)
    for line in sys.stdin:
        times = []
        for _ in range(int(line)):
            start = time.perf_counter()
            model(pose, shape)
            times.append(1000 * (time.perf_counter() - start))
        print(" ".join(map(str, times)), flush=True)
"#
        );
        let mut command = Command::new(python());
        if tuned {
            command.env(
                "GLIBC_TUNABLES",
                "glibc.malloc.trim_threshold=1073741824:glibc.malloc.mmap_threshold=1073741824",
            );
        }
        let mut child = command
            .arg("-c")
            .arg(script)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("python-train's venv");
        let mut stdout = std::io::BufReader::new(child.stdout.take().unwrap());
        let mut line = String::new();
        stdout.read_line(&mut line).unwrap();
        assert_eq!(line.trim(), "ready", "the Python peer did not start");
        Self { child, stdout }
    }

    fn time(&mut self, calls: usize) -> Vec<f64> {
        writeln!(self.child.stdin.as_mut().unwrap(), "{calls}").unwrap();
        let mut line = String::new();
        self.stdout.read_line(&mut line).unwrap();
        line.split_whitespace()
            .map(|t| t.parse().unwrap())
            .collect()
    }
}

fn median_ms(mut times: Vec<f64>) -> f64 {
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn time_rust(model: &Model, pose: &Mesh, shape: &Mesh, calls: usize) -> Vec<f64> {
    (0..calls)
        .map(|_| {
            let start = Instant::now();
            model.transfer(pose, shape).unwrap();
            start.elapsed().as_secs_f64() * 1000.0
        })
        .collect()
}

fn main() {
    let path = model_file();
    let model = Model::load(&path, Device::Cpu).unwrap();
    let pose = iep_geom::load_mesh(format!("{ROOT}/assets/a.obj")).unwrap();
    let shape = iep_geom::load_mesh(format!("{ROOT}/assets/b.obj")).unwrap();

    // Side by side in one run, taking turns CALLS forwards at a time, so that all see the
    // same machine (this one's timings drift between runs): Rust with glibc's defaults, then
    // (irreversibly) with freed memory kept as the `iep` binary keeps it, against Python with
    // glibc's defaults and with the same setting.
    let mut python_default = PythonPeer::start(&path, false);
    let mut python_tuned = PythonPeer::start(&path, true);
    let mut times: [Vec<f64>; 4] = Default::default();
    for phase in 0..2 {
        if phase == 1 {
            iep_geom::keep_freed_memory();
        }
        time_rust(&model, &pose, &shape, CALLS);
        for _ in 0..ROUNDS {
            times[phase].extend(time_rust(&model, &pose, &shape, CALLS));
            times[2].extend(python_default.time(CALLS));
            times[3].extend(python_tuned.time(CALLS));
        }
    }
    let [rust_default, rust, python, python_same] = times.map(median_ms);

    let mut criterion = Criterion::default().configure_from_args();
    criterion.bench_function("transfer_6890_to_6890_cpu", |b| {
        b.iter(|| model.transfer(&pose, &shape).unwrap());
    });
    criterion.final_summary();

    println!("\n| transfer, 6,890 → 6,890 vertices, CPU, one run | median |");
    println!("|---|---|");
    println!("| iep-infer, as the `iep` binary runs it (freed memory kept) | {rust:.1} ms |");
    println!("| iep-infer, glibc's defaults | {rust_default:.1} ms |");
    println!("| Python torch.jit.load, glibc's defaults | {python:.1} ms |");
    println!("| Python torch.jit.load, freed memory kept | {python_same:.1} ms |");
    println!("| Python (defaults) / iep-infer | {:.2}× |", python / rust);
    println!(
        "| Python / iep-infer, both keeping freed memory | {:.2}× |",
        python_same / rust
    );
}
