#!/usr/bin/env bash
# raylit's `depth` frame against Embree's rtcIntersect16 on the same camera rays, one thread,
# 1920x1080, the two run alternately (ROUNDS times each) so that both see the same load.
# Prints each run's Mrays/s and, per mesh, the medians and their ratio. See README.md.
#
#   benches/peers/run.sh [MESH...]          MESH: bunny, dragon, terrain2m (default: all)
#
# Environment: EMBREE_BENCH (embree-bench's `run` script; required), DRAGON (the file
# stanford-dragon-res2.obj, for `dragon`), RAYLIT (default target/release/raylit),
# ROUNDS (default 3), THREADS (default 1).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
raylit=${RAYLIT:-$repo/target/release/raylit}
rounds=${ROUNDS:-3}
threads=${THREADS:-1}
: "${EMBREE_BENCH:?set EMBREE_BENCH to the run script of embree-bench}"
meshes=("$@")
[ ${#meshes[@]} -gt 0 ] || meshes=(bunny dragon terrain2m)
mkdir -p "$here/models"
if [[ " ${meshes[*]} " == *" dragon "* ]]; then
  : "${DRAGON:?set DRAGON to stanford-dragon-res2.obj}"
  ln -sf "$(realpath "$DRAGON")" "$here/models/stanford-dragon-res2.obj"
fi
terrain=$repo/scenes/models/generated/terrain2m.obj
if [[ " ${meshes[*]} " == *" terrain2m "* && ! -f $terrain ]]; then
  mkdir -p "$(dirname "$terrain")"
  (cd "$repo" && cargo run -q --release --example terrain -- "$terrain" --cells 1000)
fi
median() { sort -g | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
summary=()
for mesh in "${meshes[@]}"; do
  if [ "$mesh" = bunny ]; then
    obj=$repo/scenes/models/stanford-bunny.obj
    cam=(--eye -0.017 0.11 0.22 --at -0.017 0.11 0)
  elif [ "$mesh" = dragon ]; then
    obj=$here/models/stanford-dragon-res2.obj
    cam=(--eye -0.006 0.125 0.22 --at -0.006 0.125 0)
  elif [ "$mesh" = terrain2m ]; then
    obj=$terrain
    cam=(--eye 0 0.9 0.6 --at 0 0 0)
  else
    echo "run.sh: unknown mesh $mesh: bunny, dragon or terrain2m" >&2
    exit 2
  fi
  ours=() theirs=()
  for ((k = 1; k <= rounds; k++)); do
    e=$("$EMBREE_BENCH" "$obj" "${cam[@]}" --up 0 1 0 --fov 45 --size 1920 1080 --threads "$threads" \
      --methods 16 --lit "" --qualities high --reps 5 | awk '/^TRACE/ {for (i = 1; i < NF; i++) if ($(i + 1) == "Mrays/s") print $i}')
    # raylit's median of 5 renders, as embree-bench's of its 5 reps.
    r=$(for _ in 1 2 3 4 5; do
      "$raylit" render "$here/$mesh-depth.toml" --threads "$threads" -o /tmp/raylit-peers-$$.png 2>&1 |
        sed -n 's/.*render [0-9.]* s, \([0-9.]*\) Mrays\/s.*/\1/p'
    done | median)
    echo "$mesh round $k: raylit $r Mrays/s, Embree rtcIntersect16 $e Mrays/s"
    ours+=("$r") theirs+=("$e")
  done
  mo=$(printf '%s\n' "${ours[@]}" | median)
  mt=$(printf '%s\n' "${theirs[@]}" | median)
  summary+=("$(printf '| %s | %s | %s | %.2f |' "$mesh" "$mo" "$mt" "$(echo "$mo / $mt" | bc -l)")")
done
rm -f /tmp/raylit-peers-$$.png
echo
echo "| mesh | raylit depth, Mrays/s | Embree rtcIntersect16, Mrays/s | ratio |"
echo "| --- | ---: | ---: | ---: |"
printf '%s\n' "${summary[@]}"
