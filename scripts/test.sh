#!/usr/bin/env bash
# Every test of the project, Rust and Python, on a fresh clone: set-up, formatting (rustfmt
# and ruff first: they fail in seconds), lints and docs, the Rust test suites (unit, property,
# doc), the benchmarks once each as a smoke test, the binding's type stubs, and pytest over
# python-train and the end-to-end tests.
set -euo pipefail
cd "$(dirname "$0")/.."
# Each step's heading says when it started (seconds since this script did): a run's profile.
step() { printf '\n\033[1m== %s\033[0m  (at %d s)\n' "$*" "$SECONDS"; }

# No incremental caches for the workspace's crates: a whole run compiles them once, and
# without them iep-geom's optimised library and unit tests build in 52 and 70 s, not 62 and 85
# (CARGO_INCREMENTAL=1 keeps them).
export CARGO_INCREMENTAL="${CARGO_INCREMENTAL:-0}"

step "set-up"
scripts/setup.sh
# Mesa's software Vulkan driver wants a private runtime folder (the window tests make their own).
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
chmod 700 "$XDG_RUNTIME_DIR"

# anny's cache (its topology and skinning kernel: about 40 s, the first time) builds beside
# the cargo steps; the Python steps wait for it.
cache_log=$(mktemp)
.venv/bin/python -m iep_train.data cache >"$cache_log" 2>&1 &
cache=$!
trap 'kill "$cache" 2>/dev/null || true; rm -f "$cache_log"' EXIT

step "cargo fmt --check"
cargo fmt --all --check
step "ruff"
.venv/bin/ruff check python-train tests crates/iep-infer/tests
.venv/bin/ruff format --check python-train tests crates/iep-infer/tests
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
step "anny's cache (built in the background since the set-up)"
wait "$cache" || { cat "$cache_log" >&2; echo "test: anny's cache did not build" >&2; exit 1; }
tail -n 1 "$cache_log"
step "the transfer against numpy/scipy and libigl (one repeat)"
.venv/bin/python python-train/benchmarks/transfer_vs_peers.py --repeats 1
step "the intrinsic loss: path trees against the incidence matrix (one repeat)"
.venv/bin/python python-train/benchmarks/intrinsic_loss.py --repeats 1
step "the binding's type stubs against the built module (stubtest)"
.venv/bin/python -m mypy.stubtest iep_geom --allowlist crates/iep-geom-py/stubtest-allowlist.txt
# Two workers, a test file each at a time (so a file's fixtures are made once), and one torch
# thread each: most tests are a single thread of Python or a subprocess, and two workers of two
# OpenMP threads each on two cores spin against each other (slower than one worker);
# a serial run of two threads takes about 1.6× as long as this on the 2-core machine.
step "pytest (two workers)"
OMP_NUM_THREADS=1 .venv/bin/python -m pytest python-train tests -n 2 --dist loadfile --durations=15
step "done"
