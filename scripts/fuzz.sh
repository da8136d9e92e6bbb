#!/usr/bin/env bash
# Fuzzes iep-geom's readers and mesh checks: each target of crates/iep-geom/fuzz for SECONDS
# seconds (default 60) with cargo-fuzz on the nightly toolchain, from a seed corpus of our
# assets and test files. Findings land in crates/iep-geom/fuzz/artifacts/TARGET/; each one
# becomes a small file under tests/corpus/ that the stable suite reads
# (crates/iep-geom/src/io/corpus_tests.rs).
#   scripts/fuzz.sh 900        # 15 minutes a target
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
rustup toolchain list | grep -q nightly || rustup toolchain install nightly --profile minimal

fuzz=crates/iep-geom/fuzz
seed() {  # seed TARGET FILES...: copies files into the target's corpus (once)
    local dir=$fuzz/corpus/$1
    shift
    mkdir -p "$dir"
    for f in "$@"; do
        [ -e "$dir/$(basename "$f")" ] || head -c 65536 "$f" >"$dir/$(basename "$f")"
    done
}
seed obj tests/corpus/*.obj assets/hands/a.obj
seed ply tests/corpus/*.ply
[ -n "$(ls "$fuzz/corpus/ply")" ] || .venv/bin/python -c "
import iep_geom, sys; v, f = iep_geom.load_mesh('assets/hands/a.obj')
iep_geom.save_mesh('$fuzz/corpus/ply/hand.ply', v, f)"
seed mesh

for target in obj ply mesh; do
    echo "fuzz: $target for ${seconds}s"
    (cd "$fuzz" && cargo +nightly fuzz run "$target" -- -max_total_time="$seconds" \
        -max_len=65536 -print_final_stats=1 2>&1 | grep -E "^(stat::|#[0-9]+ *DONE|==|SUMMARY|Done)" || true)
done
echo "fuzz: findings (if any) in $fuzz/artifacts/"
