"""The README's Python picture: colour, depth, normals and geometry ids of one render.

    python examples/python/readme_image.py docs/images/python-outputs.png
"""

import sys
from pathlib import Path

import numpy as np

import raylit
from render_views import look_at_pose

ROOT = Path(__file__).resolve().parents[2]


def main():
    scene = raylit.Scene.load(ROOT / "scenes" / "bunny.toml")
    scene.add_material("red", diffuse=[0.8, 0.15, 0.1], specular=[0.5, 0.5, 0.5], shininess=40)
    scene.add_sphere([0.07, 0.06, -0.02], 0.03, material="red")
    moved = np.eye(4)
    moved[:3, 3] = [-0.13, 0.0, -0.08]
    scene.add_file(ROOT / "scenes" / "models" / "stanford-bunny.obj", material="red", transform=moved)
    w, h = 400, 300
    k = np.array([[430.0, 0, w / 2], [0, 430.0, h / 2], [0, 0, 1]])
    cam = raylit.Camera.from_intrinsics(k, w, h, look_at_pose([0.05, 0.2, 0.42], [-0.04, 0.09, -0.03]))
    out = scene.render(cam, outputs=("color", "depth", "normal", "geometry_id"), samples=4)
    hit = np.isfinite(out["depth"])
    d = out["depth"]
    lo, hi = d[hit].min(), d[hit].max()
    grey = np.where(hit, 1 - (d - lo) / (hi - lo) * 0.85, 0)
    depth = np.dstack([grey, grey, grey, np.ones_like(grey)])
    normal = np.dstack([np.where(hit[..., None], out["normal"] * 0.5 + 0.5, 0), np.ones_like(grey)])
    palette = np.array([[0.9, 0.6, 0.2], [0.2, 0.5, 0.9], [0.3, 0.8, 0.4]])
    ids = out["geometry_id"]
    idc = np.where(hit[..., None], palette[np.clip(ids, 0, 2)], 0)
    ids_rgba = np.dstack([idc, np.ones_like(grey)])
    # Display values (depth, normals, ids) back to linear, so the PNG shows them as they are.
    lin = lambda x: np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)  # noqa: E731
    panels = [out["color"]] + [np.dstack([lin(p[..., :3]), p[..., 3:]]) for p in (depth, normal, ids_rgba)]
    raylit.write({"color": np.hstack(panels).astype(np.float32)}, sys.argv[1])


if __name__ == "__main__":
    main()
