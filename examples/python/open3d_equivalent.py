"""The same 100 views with Open3D's RaycastingScene, beside raylit's, and how they compare.

    python examples/python/open3d_equivalent.py [MESH.obj] [--size 640x480]

Open3D gives `t_hit` (z-depth for its pinhole rays), the geometric normal and the
triangle id; raylit's render gives z-depth, the shading normal, geometry and primitive
ids, and `cast_rays` gives Open3D's own keys on the same rays.
"""

import argparse
import time

import numpy as np
import open3d as o3d

import raylit
from render_views import ROOT, _bounds, orbit


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mesh", nargs="?", default=str(ROOT / "scenes" / "models" / "stanford-bunny.obj"))
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--views", type=int, default=100)
    args = ap.parse_args()
    width, height = map(int, args.size.split("x"))
    lo, hi = _bounds(args.mesh)
    center, size = (lo + hi) / 2, np.linalg.norm(hi - lo)
    fy = 1.2 * height
    k = np.array([[fy, 0, width / 2], [0, fy, height / 2], [0, 0, 1]])
    poses = orbit(center, 1.6 * size, args.views)

    # Open3D: a legacy mesh into a tensor scene, then rays per view.
    mesh = o3d.t.geometry.TriangleMesh.from_legacy(o3d.io.read_triangle_mesh(args.mesh))
    o3d_scene = o3d.t.geometry.RaycastingScene()
    o3d_scene.add_triangles(mesh)
    started = time.perf_counter()
    theirs = []
    for pose in poses:
        rays = o3d.t.geometry.RaycastingScene.create_rays_pinhole(
            o3d.core.Tensor(k), o3d.core.Tensor(np.linalg.inv(pose)), width, height
        )
        hits = o3d_scene.cast_rays(rays)
        theirs.append((hits["t_hit"].numpy(), hits["primitive_normals"].numpy(), hits["primitive_ids"].numpy()))
    o3d_time = time.perf_counter() - started

    # raylit: the same cameras (K and the camera-to-world pose, OpenCV axes).
    scene = raylit.Scene()
    scene.add_file(args.mesh)
    started = time.perf_counter()
    cameras = [raylit.Camera.from_intrinsics(k, width, height, p) for p in poses]
    ours = scene.render_batch(cameras, outputs=("depth", "normal", "primitive_id"))
    raylit_time = time.perf_counter() - started

    t_hit = np.stack([t for t, _, _ in theirs])
    both = np.isfinite(t_hit) & np.isfinite(ours["depth"])
    coverage = (np.isfinite(t_hit) != np.isfinite(ours["depth"])).mean()
    depth = np.abs(ours["depth"][both] - t_hit[both]) / t_hit[both]
    print(f"Open3D  {args.views} views: {o3d_time:.2f} s")
    print(f"raylit  {args.views} views: {raylit_time:.2f} s ({o3d_time / raylit_time:.1f}x)")
    print(f"coverage differs on {coverage:.3%} of pixels; depth within {depth.max():.1e} (relative)")


if __name__ == "__main__":
    main()
