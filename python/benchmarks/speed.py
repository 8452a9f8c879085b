"""raylit from Python against Open3D and against the CLI, measured side by side (each
round runs every contender once, in turn; the medians are reported).

    python python/benchmarks/speed.py [--rounds 5] [--threads N]

Wall times, medians over the rounds; the load average is printed before and after (the
ratios hold under load only because each round runs both contenders back to back).

1. cast_rays of 1920x1080 pinhole rays on the bunny: raylit vs Open3D's
   RaycastingScene.cast_rays, the same rays and thread count (both BVHs built before).
2. render of scenes/bunny.toml from Python (BVH build + render + arrays: the first render of
   a loaded scene) vs the CLI's own "bvh + render" times for the same render; and a render
   again of that scene, which rebases the tree of the one before.
3. render_batch of 100 views of the bunny at 640x480 (depth, normal, ids) vs Open3D's
   create_rays_pinhole + cast_rays loop over the same poses, after a first call of each
   (printed apart: raylit's first call fills fresh memory and builds the tree, the next ones
   use its pool's memory and rebase the tree, as Open3D's scene keeps its BVH).
"""

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import raylit

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python" / "tests"))
from conftest import read_obj  # noqa: E402

K = np.array([[1400.0, 0.0, 960.0], [0.0, 1400.0, 540.0], [0.0, 0.0, 1.0]])


def look_at_pose(eye, target, up=(0.0, 1.0, 0.0)):
    """Camera-to-world, OpenCV axes."""
    eye, target, up = (np.asarray(x, dtype=np.float64) for x in (eye, target, up))
    z = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    pose[:3, 3] = eye
    return pose


def timed(f):
    t = time.perf_counter()
    f()
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--cli", default=str(ROOT / "target" / "release" / "raylit"))
    args = ap.parse_args()
    import open3d as o3d

    threads = args.threads
    print(f"threads {threads} (raylit's pool and Open3D's nthreads), rounds {args.rounds}, "
          f"load average {os.getloadavg()[0]:.2f}")
    v, f = read_obj(ROOT / "scenes" / "models" / "stanford-bunny.obj")
    target = [-0.017, 0.11, 0.0]
    pose = look_at_pose([0.05, 0.15, 0.3], target)

    # 1. cast_rays.
    o3d_scene = o3d.t.geometry.RaycastingScene(nthreads=threads)
    o3d_scene.add_triangles(o3d.core.Tensor(v.astype(np.float32)), o3d.core.Tensor(f.astype(np.uint32)))
    rays = o3d.t.geometry.RaycastingScene.create_rays_pinhole(
        o3d.core.Tensor(K), o3d.core.Tensor(np.linalg.inv(pose)), 1920, 1080
    )
    rays_np = rays.numpy()
    scene = raylit.Scene()
    scene.add_mesh(v, f)
    scene.cast_rays(rays_np[:1], threads=threads)  # builds the BVH
    o3d_scene.cast_rays(rays[:1, :1])  # Open3D commits its scene
    ours, theirs = [], []
    for _ in range(args.rounds):
        ours.append(timed(lambda: scene.cast_rays(rays_np, threads=threads)))
        theirs.append(timed(lambda: o3d_scene.cast_rays(rays, nthreads=threads)))
    n = 1920 * 1080
    a, b = statistics.median(ours), statistics.median(theirs)
    print(f"cast_rays 1920x1080 bunny, {threads} threads: raylit {n / a / 1e6:.1f} Mrays/s "
          f"({a * 1e3:.1f} ms), Open3D {n / b / 1e6:.1f} Mrays/s ({b * 1e3:.1f} ms): {b / a:.2f}x")

    # 2. render from Python vs the CLI.
    py, again, cli = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.rounds):
            bunny = raylit.Scene.load(ROOT / "scenes" / "bunny.toml")
            bunny.camera  # loads the mesh (as the CLI's load, outside its bvh + render)
            py.append(timed(lambda: bunny.render(outputs=("color",), threads=threads)))
            again.append(timed(lambda: bunny.render(outputs=("color",), threads=threads)))
            line = subprocess.run(
                [args.cli, "render", str(ROOT / "scenes" / "bunny.toml"), "-o", f"{tmp}/b.png",
                 "--threads", str(threads)],
                capture_output=True, text=True, check=True,
            ).stderr
            m = re.search(r"bvh \w+ ([\d.]+) s, render ([\d.]+) s", line)
            cli.append(float(m.group(1)) + float(m.group(2)))
    a, b = statistics.median(py), statistics.median(cli)
    print(f"render scenes/bunny.toml (640x640, 4 spp), {threads} threads: Python {a:.3f} s, "
          f"CLI bvh + render {b:.3f} s: Python / CLI = {a / b:.3f}; "
          f"rendered again (the tree rebased) {statistics.median(again):.3f} s")

    # 3. render_batch of 100 views vs Open3D's loop.
    w, h = 640, 480
    k = np.array([[600.0, 0.0, 320.0], [0.0, 600.0, 240.0], [0.0, 0.0, 1.0]])
    poses = [look_at_pose([0.3 * np.sin(t), 0.15, 0.3 * np.cos(t)], target)
             for t in np.linspace(0, 2 * np.pi, 100, endpoint=False)]
    cams = [raylit.Camera.from_intrinsics(k, w, h, p) for p in poses]

    def open3d_loop():
        for p in poses:
            r = o3d.t.geometry.RaycastingScene.create_rays_pinhole(
                o3d.core.Tensor(k), o3d.core.Tensor(np.linalg.inv(p)), w, h)
            out = o3d_scene.cast_rays(r, nthreads=threads)
            out["t_hit"].numpy(), out["primitive_normals"].numpy(), out["primitive_ids"].numpy()

    outputs = ("depth", "normal", "geometry_id", "primitive_id")
    # A first call of each, untimed in the ratio (raylit's builds its tree, as Open3D's
    # scene built its BVH in 1.): raylit's arrays then come from its pool
    # of freed output memory as Open3D's come from malloc's (its loop frees each view's).
    first = timed(lambda: scene.render_batch(cams, outputs=outputs, threads=threads))
    first_o3d = timed(open3d_loop)
    print(f"100 views, first calls: raylit render_batch {first:.3f} s (fresh memory, tree built), "
          f"Open3D loop {first_o3d:.3f} s")
    ours, theirs = [], []
    for _ in range(args.rounds):
        ours.append(timed(lambda: scene.render_batch(cams, outputs=outputs, threads=threads)))
        theirs.append(timed(open3d_loop))
    a, b = statistics.median(ours), statistics.median(theirs)
    print(f"100 views 640x480 (depth, normal, ids), {threads} threads: raylit render_batch "
          f"{a:.3f} s, Open3D create_rays_pinhole + cast_rays loop {b:.3f} s: {b / a:.2f}x")


    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
