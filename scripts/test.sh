#!/usr/bin/env bash
# Every test of the project, Rust and Python, on a fresh clone: set-up, formatting (rustfmt
# and ruff first: they fail in seconds), lints and docs, the Rust test suites (unit, property,
# doc), the benchmarks once each as a smoke test, the binding's type stubs, and pytest over
# python-train and the end-to-end tests.
set -euo pipefail
cd "$(dirname "$0")/.."
# Each step's heading says when it started (seconds since this script did): a run's profile.
step() { printf '\n\033[1m== %s\033[0m  (at %d s)\n' "$*" "$SECONDS"; }

step "set-up"
scripts/setup.sh
# Mesa's software Vulkan driver wants a private runtime folder (the window tests make their own).
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
chmod 700 "$XDG_RUNTIME_DIR"

step "cargo fmt --check"
cargo fmt --all --check
step "ruff"
.venv/bin/ruff check python-train tests crates/iep-infer/tests
.venv/bin/ruff format --check python-train tests crates/iep-infer/tests
# The Python half needs .venv and the binding but none of cargo's builds, so it runs in the
# background beside clippy, the docs and the Rust tests, which leave a core idle much of the
# time (rustdoc and the test runs are mostly one thread): anny's cache, the Python benchmarks
# once, the binding's stubs, and pytest over python-train on one worker. Its output is shown
# when it is waited for, after the Rust tests.
python_half() {
    step "anny's cache (about 40 s the first time)"
    .venv/bin/python -m iep_train.data cache
    step "the transfer against numpy/scipy and libigl (one repeat)"
    .venv/bin/python python-train/benchmarks/transfer_vs_peers.py --repeats 1
    step "the intrinsic loss: path trees against the incidence matrix (one repeat)"
    .venv/bin/python python-train/benchmarks/intrinsic_loss.py --repeats 1
    step "the binding's type stubs against the built module (stubtest)"
    .venv/bin/python -m mypy.stubtest iep_geom --allowlist crates/iep-geom-py/stubtest-allowlist.txt
    # One torch thread: most tests are a single thread of Python or a subprocess, and OpenMP
    # threads spin against whatever else has the cores.
    step "pytest python-train (one worker, beside cargo)"
    OMP_NUM_THREADS=1 .venv/bin/python -m pytest python-train --durations=10
}
python_log=$(mktemp)
python_half >"$python_log" 2>&1 &
python=$!
trap 'pkill -TERM -P "$python" 2>/dev/null || true; rm -f "$python_log"' EXIT

step "cargo clippy -D warnings"
cargo clippy --workspace --all-targets -- -D warnings
step "cargo doc (warnings are errors)"
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --workspace --quiet
# Every target in one build (units, integration tests, binaries, examples, benchmarks), so the
# benchmarks compile beside the tests; criterion runs each benchmark once under `cargo test`: a
# smoke test built with the tests' own dependencies, not a second, optimised build of wgpu and
# libtorch's bindings. The doc tests (which `--all-targets` leaves out) after it.
step "cargo test --all-targets (each benchmark once)"
cargo test --workspace --all-targets
step "cargo test --doc"
cargo test --workspace --doc
step "the Python half (in the background since clippy began)"
status=0
wait "$python" || status=$?
cat "$python_log"
((status == 0)) || { echo "test: the Python half failed (above)" >&2; exit 1; }
# The end-to-end tests run cargo's executables: two workers, a test file each at a time (so a
# file's fixtures are made once), one torch thread each (two workers of two OpenMP threads on
# two cores spin against each other, slower than one worker).
step "pytest tests (end to end, two workers)"
OMP_NUM_THREADS=1 .venv/bin/python -m pytest tests -n 2 --dist loadfile --durations=10
step "done"
