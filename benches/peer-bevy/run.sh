#!/usr/bin/env bash
# Builds (release) and runs the Lantern-vs-Bevy clustering comparison in both
# feature variants: Bevy single-threaded (default) and Bevy `multi_threaded`.
#
#   benches/peer-bevy/run.sh [extra args for the binary, e.g. --frames 400]
#
# CARGO_TARGET_DIR defaults to benches/peer-bevy/target (git-ignored).
# Output goes to stdout and to $OUT_DIR (default: $CARGO_TARGET_DIR/peer-bevy-results).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$here"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$here/target}"
out_dir="${OUT_DIR:-$CARGO_TARGET_DIR/peer-bevy-results}"
mkdir -p "$out_dir" "$CARGO_TARGET_DIR/peer-bevy-bins"

build() { # $1 = variant name, rest = cargo flags
    local name="$1"; shift
    cargo build --release "$@"
    cp "$CARGO_TARGET_DIR/release/lantern-peer-bevy" "$CARGO_TARGET_DIR/peer-bevy-bins/$name"
}
build single
build multi_threaded --features multi_threaded

stamp="$(date -u +%Y-%m-%dT%H:%M:%SZ)"
# Runs per build: Bevy on Lantern's grid; the same with Lantern's assignment
# on one thread (Lantern's default is the machine's parallelism); the same with
# exact cells; Bevy with its default ClusterConfig; the level scenes; the sweep.
runs=("matched:--bevy-config matched" "matched-lantern1t:--bevy-config matched --lantern-threads 1" "matched-exact:--bevy-config matched --exact-cells" "default:--bevy-config default" "levels:--levels" "sweep:")
for variant in single multi_threaded; do
    for run in "${runs[@]}"; do
        config="${run%%:*}"
        read -r -a flags <<< "${run#*:}"
        if [ "$config" = sweep ]; then
            flags=(--sweep "$out_dir/cost-vs-lights-$variant.svg")
        fi
        log="$out_dir/$variant-$config.txt"
        {
            echo "# $(date -u +%Y-%m-%dT%H:%M:%SZ) (run.sh started $stamp)  nproc=$(nproc)  variant=$variant  run=$config  $(uname -srm)"
            echo "# lantern at $(git -C "$here" rev-parse --short HEAD 2>/dev/null || echo '?'), uncommitted files under plugin/: $(git -C "$here" status --porcelain -- ../../plugin 2>/dev/null | wc -l)"
            echo "# load before: $(cut -d' ' -f1-3 /proc/loadavg)"
            "$CARGO_TARGET_DIR/peer-bevy-bins/$variant" "${flags[@]}" "$@"
            echo "# load after: $(cut -d' ' -f1-3 /proc/loadavg)"
        } | tee "$log"
    done
done
echo "results in $out_dir"
