#!/usr/bin/env bash
# `raylit dataset` of 100 small meshes (the bundled suzanne, teapot, spot and colour
# sphere in turn) x 8 orbit views at 512x512, `--threads 1` and `--threads 2` alternately
# (REPS rounds, default 3), each into a fresh folder: wall times, the median of each thread
# count, their ratio, views per second and per CPU-second, the load average, and the
# `--verbose` shares of the last run of each.
#
#   scripts/dataset-threads.sh [RAYLIT] [REPS]     # RAYLIT default: target/release/raylit
set -euo pipefail
cd "$(dirname "$0")/.."
raylit=$(realpath "${1:-target/release/raylit}")
reps=${2:-3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
meshes=(suzanne.obj teapot.obj spot.obj colour-sphere.ply)
for i in $(seq 0 99); do
    printf '{"id": "m%03d", "mesh": "%s"}\n' "$i" "$PWD/scenes/models/${meshes[i % 4]}"
done > "$work/m.jsonl"
run() {
    rm -rf "$work/out"
    local start end
    start=$(date +%s.%N)
    "$raylit" dataset "$work/m.jsonl" --out "$work/out" --threads "$1" --verbose \
        2> "$work/log-$1"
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
echo "median of $reps: threads 1 $m1 s ($(echo "scale=1; 800 / $m1" | bc) views/s per CPU-second)," \
    "threads 2 $m2 s ($(echo "scale=1; 800 / $m2" | bc) views/s), ratio $(echo "scale=3; $m1 / $m2" | bc)x"
for t in 1 2; do
    echo "threads $t: $(grep '^time in' "$work/log-$t")"
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
