#!/usr/bin/env bash
# Soaks the viewer: the window under Xvfb (software Vulkan), the blend slider moved every frame
# for SECONDS (default 120) on the bundled a and b, with the bundled model (the geometric method,
# a and b sharing faces), then with the model's method, then playing a sample motion as a
# (`python -m iep_train.data motion`, 24 frames); each run prints its requests, frame time and
# its resident memory at start and end, and this script fails where a request is left
# unanswered or memory grew by more than MAX_GROWTH_MIB (default 64).
#   scripts/soak.sh 120
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-120}
max_growth=${MAX_GROWTH_MIB:-64}
cargo build --release -p iep-viewer
runtime=$(mktemp -d)
trap 'rm -rf "$runtime"' EXIT
status=0
.venv/bin/python -m iep_train.data motion --out "$runtime/motion" >/dev/null 2>&1
for method in geometric model motion; do
    case $method in
        motion) args=(--motion "$runtime/motion" assets/b.obj) ;;
        *) args=(--method "$method") ;;
    esac
    report=$(XDG_RUNTIME_DIR=$runtime xvfb-run -a -s "-screen 0 1600x900x24" \
        target/release/iep-viewer "${args[@]}" --soak "$seconds" | grep '^soak: ')
    echo "$method: $report"
    # soak: S s, F frames, N requests, U unanswered, rss A -> B MiB, ...
    read -r unanswered start end < <(echo "$report" |
        sed -E 's/.* ([0-9]+) unanswered, rss ([0-9.]+) -> ([0-9.]+) MiB.*/\1 \2 \3/')
    growth=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.1f", b - a }')
    echo "$method: memory grew ${growth} MiB (bound ${max_growth} MiB), ${unanswered} unanswered"
    if [ "$unanswered" != 0 ] || awk -v g="$growth" -v m="$max_growth" 'BEGIN { exit !(g > m) }'; then
        echo "$method: FAILED" >&2
        status=1
    fi
done
exit $status
