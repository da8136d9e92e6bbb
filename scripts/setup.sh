#!/usr/bin/env bash
# One-step, idempotent set-up of a fresh clone (fast when already done):
#   - the Debian packages the build and the tests need (apt-get, only those missing);
#   - .venv/ with torch==2.15.0 (the version tch 0.27 expects), python-train (editable, with
#     its dev tools) and the iep_geom binding (built by maturin);
#   - .libtorch -> the venv's torch, which .cargo/config.toml points torch-sys at.
# After it, plain `cargo build`, `cargo test`, `cargo bench` work.
set -euo pipefail
cd "$(dirname "$0")/.."

say() { printf '\033[1msetup:\033[0m %s  (at %d s)\n' "$*" "$SECONDS"; }

# --- Debian packages -------------------------------------------------------------------------
# Compilers for torch-sys's C++ shim; Mesa's software Vulkan driver, Xvfb (with xauth, which
# xvfb-run needs) and the X11 libraries winit loads at run time, for the viewer.
packages=(build-essential pkg-config mesa-vulkan-drivers libvulkan1 xvfb xauth
    libx11-6 libx11-xcb1 libxcursor1 libxi6 libxrandr2 libxkbcommon0 libxkbcommon-x11-0)
missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
    sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    say "installing ${missing[*]}"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
        "${missing[@]}" >/dev/null
fi

# --- Rust components -------------------------------------------------------------------------
if command -v rustup >/dev/null; then
    rustup component list --installed 2>/dev/null | grep -q '^clippy' || rustup component add clippy
    rustup component list --installed 2>/dev/null | grep -q '^rustfmt' || rustup component add rustfmt
fi

# --- The virtual environment -----------------------------------------------------------------
python=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    say "creating .venv with $($python --version)"
    "$python" -m venv .venv
fi
# The iep_geom binding is built while pip installs (it needs maturin alone, the rest needs no
# Rust): two minutes of download and unpacking beside four of compiling, on a fresh clone. It
# is rebuilt every time the Rust changed (incremental: a second or two when nothing did).
if [ ! -x .venv/bin/maturin ]; then
    # The binding's own build requirement (crates/iep-geom-py/pyproject.toml).
    maturin=$(sed -n 's/^requires = \["\(maturin[^"]*\)"\]/\1/p' crates/iep-geom-py/pyproject.toml)
    .venv/bin/python -m pip install -q --upgrade pip "$maturin"
fi
wheels=$(mktemp -d)
trap 'rm -rf "$wheels"' EXIT
say "building the iep_geom binding"
(
    .venv/bin/maturin build --release --quiet -m crates/iep-geom-py/Cargo.toml \
        --interpreter .venv/bin/python --out "$wheels" 2>&1 | { grep -v '^📦\|^✏️\|^🛠\|^🔗' || true; }
) &
binding=$!
# Reinstall only when what decides the environment changed.
stamp=.venv/.iep-setup
want=$(cat python-train/pyproject.toml crates/iep-geom-py/pyproject.toml scripts/setup.sh | sha256sum)
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
    say "installing torch==2.15.0 and python-train[dev] into .venv (about 3 GB the first time)"
    .venv/bin/python -m pip install -q -e "python-train[dev]"
    echo "$want" >"$stamp"
fi
wait "$binding" || { echo "setup: the iep_geom binding did not build" >&2; exit 1; }
.venv/bin/python -m pip install -q --no-deps --force-reinstall "$wheels"/iep_geom-*.whl

# --- libtorch for tch ------------------------------------------------------------------------
torch_dir=$(ls -d .venv/lib/python3*/site-packages/torch | head -n 1)
[ "$(readlink .libtorch 2>/dev/null)" = "$torch_dir" ] || ln -sfn "$torch_dir" .libtorch

.venv/bin/python -c "import iep_geom, torch" || { echo "setup: .venv is broken" >&2; exit 1; }
say "ready"
