"""Renders in a Python loop, as a pyrender user writes them: 20 views of the bunny at 640x480
(depth, normal, ids), one `Scene.render` call a view.

    python python/benchmarks/render_loop.py [--threads N] [--rounds 5]

Prints the median milliseconds a render, over the rounds, of the loop over one scene (each
render after the first rebases the tree of the one before) and of the same loop with a new
scene a view (each render builds its tree; the scene's arrays are copied and checked too).
"""

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import raylit

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python" / "tests"))
from conftest import read_obj  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    v, f = read_obj(ROOT / "scenes" / "models" / "stanford-bunny.obj")
    outputs = ("depth", "normal", "geometry_id", "primitive_id")
    cams = [raylit.Camera.look_at([0.3 * np.sin(a), 0.15, 0.3 * np.cos(a)], [-0.017, 0.11, 0],
                                  width=640, height=480)
            for a in np.linspace(0, 2 * np.pi, 20, endpoint=False)]

    def one_scene():
        scene = raylit.Scene()
        scene.add_mesh(v, f)
        for cam in cams:
            scene.render(cam, outputs=outputs, threads=args.threads)

    def new_scenes():
        for cam in cams:
            scene = raylit.Scene()
            scene.add_mesh(v, f)
            scene.render(cam, outputs=outputs, threads=args.threads)

    times = {one_scene: [], new_scenes: []}
    for _ in range(args.rounds):
        for loop, seconds in times.items():
            started = time.perf_counter()
            loop()
            seconds.append(time.perf_counter() - started)
    one, new = (statistics.median(times[k]) * 1e3 / len(cams) for k in (one_scene, new_scenes))
    print(f"20 renders 640x480 (depth, normal, ids), {args.threads} thread(s), load average "
          f"{os.getloadavg()[0]:.2f}: one scene {one:.1f} ms a render, a new scene a render "
          f"{new:.1f} ms")


if __name__ == "__main__":
    main()
