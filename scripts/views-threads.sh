#!/usr/bin/env bash
# 64 views of the bunny at 320x240 through `raylit render --views`, `--threads 1` and
# `--threads 2` alternately (REPS rounds, default 5): each run's wall time, then the median
# of each thread count, their ratio and the load average before and after.
#
#   scripts/views-threads.sh [RAYLIT] [REPS]     # RAYLIT default: target/release/raylit
set -euo pipefail
cd "$(dirname "$0")/.."
raylit=${1:-target/release/raylit}
reps=${2:-5}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$raylit" views orbit scenes/bunny.toml --count 64 > "$work/v.jsonl"
mkdir "$work/out"
run() {
    local start end
    start=$(date +%s.%N)
    "$raylit" render scenes/bunny.toml --width 320 --height 240 --views "$work/v.jsonl" \
        -o "$work/out/{index:04}.png" --threads "$1" -q
    end=$(date +%s.%N)
    echo "$end - $start" | bc
}
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
one=() two=()
for _ in $(seq "$reps"); do
    one+=("$(run 1)")
    two+=("$(run 2)")
    echo "threads 1: ${one[-1]} s   threads 2: ${two[-1]} s"
done
median() { printf '%s\n' "$@" | sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
m1=$(median "${one[@]}")
m2=$(median "${two[@]}")
echo "median of $reps: threads 1 $m1 s, threads 2 $m2 s, ratio $(echo "scale=3; $m1 / $m2" | bc)x"
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
