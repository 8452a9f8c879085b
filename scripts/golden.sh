#!/usr/bin/env bash
# Hashes of every bundled scene's renders, to check that a change keeps them bit for bit:
# scenes/*.toml and benches/peers/*.toml (a scene whose mesh is absent prints FAILED), EXR and
# PNG, precisions f32 and f64, presets fast and medium, 1 and 2 threads; and the PNG of a
# render that writes no EXR (whose film keeps 8-bit sRGB alone: the same bytes as the
# `f32 medium 2 png` line's), f32, medium, 2 threads.
#   scripts/golden.sh target/release/raylit > before.txt   # then after the change:
#   scripts/golden.sh target/release/raylit | diff before.txt -
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
bin=$(realpath "${1:?usage: scripts/golden.sh RAYLIT_BINARY}")
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for s in "$repo"/scenes/*.toml "$repo"/benches/peers/*.toml; do
  name=$(basename "$(dirname "$s")")-$(basename "$s" .toml)
  for p in f32 f64; do
    for b in fast medium; do
      for t in 1 2; do
        f=$out/$name-$p-$b-$t
        if "$bin" render "$s" --precision "$p" --bvh "$b" --threads "$t" -q -o "$f.exr" -o "$f.png" 2>/dev/null; then
          for e in exr png; do echo "$name $p $b $t $e $(sha256sum < "$f.$e" | cut -c1-16)"; done
        else
          echo "$name $p $b $t FAILED"
        fi
        rm -f "$f.exr" "$f.png"
      done
    done
  done
  f=$out/$name-png
  if "$bin" render "$s" --bvh medium --threads 2 -q -o "$f.png" 2>/dev/null; then
    echo "$name f32 medium 2 png-only $(sha256sum < "$f.png" | cut -c1-16)"
  else
    echo "$name f32 medium 2 png-only FAILED"
  fi
  rm -f "$f.png"
done
