#!/usr/bin/env bash
# raylit's frames against their peers on the same camera rays, 1920x1080, one sample per pixel,
# raylit and the peer run alternately (ROUNDS times each) so that both see the same load:
#   MESH-depth   raylit's `depth` frame against Embree's rtcIntersect16, Mrays/s;
#   MESH-lit     raylit's `lit` frame (embree-bench's 4 lights) against `embree-bench --lit 16
#                --smooth`, Mrays/s;
#   sphere80k-lit  raylit's lit sphere against Mesa llvmpipe drawing it, frames/s.
# MESH: bunny, dragon, terrain2m. Prints each run and one table of the medians and their
# ratio (raylit / peer). See README.md.
#
#   benches/peers/run.sh [ROW...]    ROW: MESH-depth, MESH-lit, MESH (both), sphere80k-lit
#                                    (default: every MESH-depth and MESH-lit, then sphere80k-lit)
#
# Environment: EMBREE_BENCH (embree-bench's `run` script; for the MESH rows), LLVMPIPE_BENCH
# (llvmpipe-bench's `run` script; for sphere80k-lit), DRAGON (the file
# stanford-dragon-res2.obj, for dragon), RAYLIT (default target/release/raylit), ROUNDS (default
# 3), THREADS (default 1; the sphere row always 2, as its target), QUIET_WAIT (if set: the most
# seconds each peer waits for a quiet machine before a timing; else the peers' defaults).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
raylit=${RAYLIT:-$repo/target/release/raylit}
rounds=${ROUNDS:-3}
threads=${THREADS:-1}
rows=()
for a in "${@:-bunny dragon terrain2m sphere80k-lit}"; do
  for r in $a; do
    case $r in
      bunny | dragon | terrain2m) rows+=("$r-depth" "$r-lit") ;;
      bunny-depth | dragon-depth | terrain2m-depth | bunny-lit | dragon-lit | terrain2m-lit | sphere80k-lit)
        rows+=("$r") ;;
      *)
        echo "run.sh: unknown row $r: MESH-depth, MESH-lit or MESH (MESH bunny, dragon, terrain2m), or sphere80k-lit" >&2
        exit 2
        ;;
    esac
  done
done
has() { [[ " ${rows[*]} " == *" $1"* ]]; }
if has bunny- || has dragon- || has terrain2m-; then
  : "${EMBREE_BENCH:?set EMBREE_BENCH to the run script of embree-bench}"
fi
mkdir -p "$here/models"
if has dragon-; then
  : "${DRAGON:?set DRAGON to stanford-dragon-res2.obj}"
  ln -sf "$(realpath "$DRAGON")" "$here/models/stanford-dragon-res2.obj"
fi
terrain=$repo/scenes/models/generated/terrain2m.obj
if has terrain2m- && [ ! -f "$terrain" ]; then
  mkdir -p "$(dirname "$terrain")"
  (cd "$repo" && cargo run -q --release --example terrain -- "$terrain" --cells 1000)
fi
if has sphere80k-lit; then
  : "${LLVMPIPE_BENCH:?set LLVMPIPE_BENCH to the run script of llvmpipe-bench}"
  [ -f "$here/models/sphere80k.obj" ] || "$LLVMPIPE_BENCH" sphere80k --write-obj "$here/models/sphere80k.obj"
fi
embree_wait=() llvmpipe_env=()
if [ -n "${QUIET_WAIT:-}" ]; then
  embree_wait=(--quiet-wait "$QUIET_WAIT")
  llvmpipe_env=(RAYLIT_PEERS_QUIET_WAIT="$QUIET_WAIT")
fi
median() { sort -g | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
png=/tmp/raylit-peers-$$.png
# raylit's median of 5 renders (as embree-bench's of its 5 reps) of SCENE on THREADS threads:
# the summary line's Mrays/s (render time without the BVH build), or with `fps` 1 / render time.
raylit_rate() {
  local scene=$1 n=$2 unit=${3:-mrays}
  for _ in 1 2 3 4 5; do
    "$raylit" render "$here/$scene.toml" --threads "$n" -o "$png" 2>&1 |
      if [ "$unit" = fps ]; then
        sed -n 's/.*render \([0-9.]*\) s,.*/\1/p' | awk '{printf "%.2f\n", 1 / $1}'
      else
        sed -n 's/.*render [0-9.]* s, \([0-9.]*\) Mrays\/s.*/\1/p'
      fi
  done | median
}
summary=()
for row in "${rows[@]}"; do
  mesh=${row%-*} kind=${row##*-}
  n=$threads unit="Mrays/s"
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
    n=2 unit="frames/s"
  fi
  if [ "$kind" = depth ]; then
    peer="Embree rtcIntersect16"
    methods=(--methods 16 --lit "")
  else
    peer="embree-bench --lit 16 --smooth"
    methods=(--methods "" --lit 16 --smooth)
  fi
  [ "$mesh" = sphere80k ] && peer="llvmpipe, 2 threads"
  ours=() theirs=()
  for ((k = 1; k <= rounds; k++)); do
    if [ "$mesh" = sphere80k ]; then
      e=$(env "${llvmpipe_env[@]}" "$LLVMPIPE_BENCH" sphere80k --lp-threads 2 |
        sed -n 's/.*"fps": \([0-9.e+-]*\).*/\1/p' | awk '{printf "%.2f\n", $1}')
      r=$(raylit_rate "$row" 2 fps)
    else
      e=$("$EMBREE_BENCH" "$obj" "${cam[@]}" --up 0 1 0 --fov 45 --size 1920 1080 --threads "$n" \
        "${methods[@]}" --qualities high --reps 5 "${embree_wait[@]}" |
        awk '/^(TRACE|LIT)/ {for (i = 1; i < NF; i++) if ($(i + 1) == "Mrays/s") print $i}')
      r=$(raylit_rate "$row" "$n")
    fi
    echo "$row round $k: raylit $r $unit, $peer $e $unit"
    ours+=("$r") theirs+=("$e")
  done
  mo=$(printf '%s\n' "${ours[@]}" | median)
  mt=$(printf '%s\n' "${theirs[@]}" | median)
  summary+=("$(printf '| %s | %s | %s %s | %s | %s %s | %.2f |' "$row" "$n" "$mo" "$unit" "$peer" "$mt" "$unit" \
    "$(echo "$mo / $mt" | bc -l)")")
done
rm -f "$png"
echo
echo "| frame | threads | raylit | peer | peer's rate | raylit / peer |"
echo "| --- | ---: | ---: | --- | ---: | ---: |"
printf '%s\n' "${summary[@]}"
