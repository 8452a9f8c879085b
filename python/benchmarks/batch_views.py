"""The first N views of speed.py's render_batch (640x480 bunny; depth, normal, ids), one call
on one thread: run under callgrind to count the instructions of a view.

    valgrind --tool=callgrind --callgrind-out-file=/tmp/views-6.cg \
      --toggle-collect=rayon_core::registry::WorkerThread::wait_until_cold \
      python python/benchmarks/batch_views.py 6

and the same with 1; (instructions of 6 - those of 1) / 5 is a view's count without the
BVH's build and the first view's allocations.
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from speed import ROOT, look_at_pose, read_obj  # noqa: E402

import raylit  # noqa: E402


def main():
    n = int(sys.argv[1])
    v, f = read_obj(ROOT / "scenes" / "models" / "stanford-bunny.obj")
    target = [-0.017, 0.11, 0.0]
    k = np.array([[600.0, 0.0, 320.0], [0.0, 600.0, 240.0], [0.0, 0.0, 1.0]])
    poses = [look_at_pose([0.3 * np.sin(t), 0.15, 0.3 * np.cos(t)], target)
             for t in np.linspace(0, 2 * np.pi, 100, endpoint=False)][:n]
    cams = [raylit.Camera.from_intrinsics(k, 640, 480, p) for p in poses]
    scene = raylit.Scene()
    scene.add_mesh(v, f)
    scene.render_batch(cams, outputs=("depth", "normal", "geometry_id", "primitive_id"), threads=1)


if __name__ == "__main__":
    main()
