#!/usr/bin/env bash
# Builds (release) and runs the Lantern-vs-Bevy clustering comparison in both
# feature variants: Bevy single-threaded (default) and Bevy `multi_threaded`.
#
#   benches/peer-bevy/run.sh [extra args for the binary, e.g. --frames 400]
#
# CARGO_TARGET_DIR defaults to /work/target-peer (outside the repository).
# Output goes to stdout and to $OUT_DIR (default: $CARGO_TARGET_DIR/peer-bevy-results).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$here"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-/work/target-peer}"
out_dir="${OUT_DIR:-$CARGO_TARGET_DIR/peer-bevy-results}"
mkdir -p "$out_dir" "$CARGO_TARGET_DIR/peer-bevy-bins"

build() { # $1 = variant name, rest = cargo flags
    local name="$1"; shift
    cargo build --release --locked "$@"
    cp "$CARGO_TARGET_DIR/release/lantern-peer-bevy" "$CARGO_TARGET_DIR/peer-bevy-bins/$name"
}
build single
build multi_threaded --features multi_threaded

stamp="$(date -u +%Y-%m-%dT%H:%M:%SZ)"
for variant in single multi_threaded; do
    for config in matched default; do
        log="$out_dir/$variant-$config.txt"
        {
            echo "# $stamp  nproc=$(nproc)  variant=$variant  bevy-config=$config  $(uname -srm)"
            "$CARGO_TARGET_DIR/peer-bevy-bins/$variant" --bevy-config "$config" "$@"
        } | tee "$log"
    done
done
echo "results in $out_dir"
