#!/bin/sh
# Frame time of a whole headless bot run against the number of fireflies.
#   example_game/scripts/lights_table.sh [WIDTHxHEIGHT] [LEVEL] [N ...]
# Builds the release binary, plays LEVEL (default 1) once per N, and prints a
# Markdown table of the medians (p99 in brackets) that the run printed.
set -eu
size=${1:-640x360}
level=${2:-1}
shift 2 2>/dev/null || shift $#
counts=${*:-0 1000 10000 100000}
w=${size%x*}
h=${size#*x}
cargo build --release -q -p example_game --bin example_game
bin=${CARGO_TARGET_DIR:-target}/release/example_game
echo "| fireflies | outcome | frames | visible (peak) | kept (peak) | dropped (peak) | visible / kept / pairs (median) | frames dropping a path light | cull | rank | assign | pack | objects | render (CPU) | frame |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
for n in $counts; do
    out=$("$bin" --headless --level "$level" --lights "$n" --no-frames --width "$w" --height "$h" || true)
    echo "$out" | awk -v n="$n" '
        function cell(name) { return sprintf("%.3f (%.3f)", med[name], p99[name]) }
        /^outcome:/ { split($0, a, ";"); sub(/^outcome: /, "", a[1]); outcome = a[1]; split(a[2], b, " "); frames = b[1] }
        /^  peaks:/ { visible = $2; kept = $4; dropped = $6 }
        /^  medians:/ { pairs = $2 " / " $4 " / " $6 }
        /^  path lights in view/ { path = $NF }
        /^(cull|rank|assign|pack|objects|frame) / { med[$1] = $2; p99[$1] = $3 }
        /^render \(CPU\)/ { med["render"] = $3; p99["render"] = $4 }
        END {
            printf "| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |\n", n, outcome, frames, visible, kept, dropped, pairs, path,
                cell("cull"), cell("rank"), cell("assign"), cell("pack"), cell("objects"), cell("render"), cell("frame")
        }'
done
