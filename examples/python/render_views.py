"""Depth, normals and ids of a mesh from 100 poses around it, into one .npz.

    python examples/python/render_views.py [MESH.obj] [--out views.npz] [--size 640x480]

No GL context: raylit traces the rays on the CPU. The BVH is built per view in
eye-relative coordinates; every view equals its single render.
"""

import argparse
from pathlib import Path

import numpy as np

import raylit

ROOT = Path(__file__).resolve().parents[2]


def look_at_pose(eye, target, up=(0.0, 1.0, 0.0)):
    """Camera-to-world in OpenCV's convention (x right, y down, z forward)."""
    eye, target, up = (np.asarray(x, dtype=np.float64) for x in (eye, target, up))
    z = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    pose[:3, 3] = eye
    return pose


def orbit(center, radius, views):
    """`views` poses on a spiral around `center`, looking at it."""
    poses = []
    for k in range(views):
        azimuth = 2 * np.pi * k / views
        elevation = np.radians(-30 + 60 * k / max(1, views - 1))
        eye = center + radius * np.array(
            [np.cos(elevation) * np.sin(azimuth), np.sin(elevation), np.cos(elevation) * np.cos(azimuth)]
        )
        poses.append(look_at_pose(eye, center))
    return np.stack(poses)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mesh", nargs="?", default=str(ROOT / "scenes" / "models" / "stanford-bunny.obj"))
    ap.add_argument("--out", default="views.npz")
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--views", type=int, default=100)
    args = ap.parse_args()
    width, height = map(int, args.size.split("x"))

    scene = raylit.Scene()
    scene.add_file(args.mesh)
    lo, hi = _bounds(args.mesh)
    center, size = (lo + hi) / 2, np.linalg.norm(hi - lo)
    fy = 1.2 * height
    k = np.array([[fy, 0, width / 2], [0, fy, height / 2], [0, 0, 1]])
    poses = orbit(center, 1.6 * size, args.views)
    cameras = [raylit.Camera.from_intrinsics(k, width, height, p) for p in poses]
    out = scene.render_batch(cameras, outputs=("depth", "normal", "geometry_id", "primitive_id"))
    np.savez_compressed(args.out, K=k, poses=poses, **out)
    hit = np.isfinite(out["depth"])
    print(f"{args.out}: {args.views} views {width}x{height}, "
          f"{hit.mean():.1%} of pixels hit, depth {out['depth'][hit].min():.4g}..{out['depth'][hit].max():.4g}")


def _bounds(path):
    """The OBJ's vertex bounds (to frame it)."""
    v = np.array([l.split()[1:4] for l in open(path) if l.startswith("v ")], dtype=np.float64)
    return v.min(axis=0), v.max(axis=0)


if __name__ == "__main__":
    main()
