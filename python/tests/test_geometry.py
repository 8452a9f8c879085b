"""Depth, distance, normal, position and ids against values computed independently: an
analytic sphere in float64 NumPy, and Open3D's RaycastingScene on the bunny."""

import os

import numpy as np
import pytest

import raylit

W, H = 640, 480
# Off-centre principal point, unequal focal lengths.
K = np.array([[520.0, 0.0, 290.3], [0.0, 500.0, 260.7], [0.0, 0.0, 1.0]])


def look_at_pose(eye, target, up=(0.0, 1.0, 0.0), roll_deg=0.0):
    """Camera-to-world, OpenCV (x right, y down, z forward), rolled about its axis."""
    eye, target, up = (np.asarray(x, dtype=np.float64) for x in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    r = np.stack([x, y, z], axis=1)
    a = np.radians(roll_deg)
    roll = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    pose = np.eye(4)
    pose[:3, :3] = r @ roll
    pose[:3, 3] = eye
    return pose


def pixel_rays(k, pose, w, h):
    """World-space ray directions R K^-1 [i + 0.5, j + 0.5, 1] (camera z = 1), float64."""
    i, j = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    pix = np.stack([i, j, np.ones_like(i)], axis=-1)
    cam = pix @ np.linalg.inv(k).T
    return cam @ pose[:3, :3].T


def test_sphere_depth_distance_normal_position_against_the_analytic_sphere():
    center, radius = np.array([0.3, -0.2, 0.5]), 0.8
    pose = look_at_pose([1.5, 0.9, 3.2], center + [0.2, 0.1, 0.0], roll_deg=17.0)
    scene = raylit.Scene()
    gid = scene.add_sphere(center, radius)
    cam = raylit.Camera.from_intrinsics(K, W, H, pose)
    out = scene.render(cam, outputs=("depth", "distance", "normal", "position", "geometry_id", "primitive_id"))

    d = pixel_rays(K, pose, W, H)
    o = pose[:3, 3]
    # |o + t d - c|^2 = r^2: a t^2 + 2 b t + c = 0, the nearer root.
    oc = o - center
    a = np.einsum("...k,...k", d, d)
    b = d @ oc
    c = oc @ oc - radius**2
    disc = b * b - a * c
    hit = disc > 0
    t = np.where(hit, (-b - np.sqrt(np.where(hit, disc, 0))) / a, np.inf)
    p = o + t[..., None] * d
    n = (p - center) / radius

    got = np.isfinite(out["depth"])
    # Coverage differs only on the silhouette, where the ray grazes the sphere.
    grazing = np.abs(disc) / (a * radius**2) < 2e-3
    assert got.sum() > 0.1 * W * H
    assert not np.any((got != hit) & ~grazing)
    both = got & hit & ~grazing
    np.testing.assert_allclose(out["depth"][both], t[both], rtol=2e-6)
    np.testing.assert_allclose(out["distance"][both], (t * np.sqrt(a))[both], rtol=2e-6)
    np.testing.assert_allclose(out["position"][both], p[both], atol=3e-6)
    np.testing.assert_allclose(out["normal"][both], n[both], atol=2e-5)
    assert np.all(out["geometry_id"][got] == gid) and np.all(out["primitive_id"][got] == 0)
    # Misses: inf, NaN, 0, -1.
    miss = ~got
    assert np.all(np.isinf(out["distance"][miss])) and np.all(np.isnan(out["position"][miss]))
    assert np.all(out["normal"][miss] == 0) and np.all(out["geometry_id"][miss] == -1)
    assert np.all(out["primitive_id"][miss] == -1)
    for key, v in out.items():
        assert v.flags["C_CONTIGUOUS"] and v.flags["OWNDATA"] or v.base is not None, key


if os.environ.get("RAYLIT_REQUIRE_OPEN3D"):
    import open3d as o3d  # CI: a missing Open3D is a failure, not a skip
else:
    o3d = pytest.importorskip("open3d")


def open3d_scene(vertices, faces):
    scene = o3d.t.geometry.RaycastingScene()
    gid = scene.add_triangles(
        o3d.core.Tensor(vertices.astype(np.float32)), o3d.core.Tensor(faces.astype(np.uint32))
    )
    return scene, gid


BUNNY_POSE = look_at_pose([0.12, 0.2, 0.26], [-0.017, 0.11, 0.0], roll_deg=-12.0)


def test_cast_rays_against_open3d_on_the_bunny(bunny):
    v, f = bunny
    o3d_scene, o3d_gid = open3d_scene(v, f)
    rays = o3d.t.geometry.RaycastingScene.create_rays_pinhole(
        intrinsic_matrix=o3d.core.Tensor(K),
        extrinsic_matrix=o3d.core.Tensor(np.linalg.inv(BUNNY_POSE)),
        width_px=W,
        height_px=H,
    )
    theirs = {k: t.numpy() for k, t in o3d_scene.cast_rays(rays).items()}
    scene = raylit.Scene()
    gid = scene.add_mesh(v, f)
    ours = scene.cast_rays(rays.numpy())
    assert set(ours) == {"t_hit", "geometry_ids", "primitive_ids", "primitive_uvs", "primitive_normals"}
    assert ours["t_hit"].shape == (H, W) and ours["primitive_ids"].dtype == np.uint32

    hit_o3d = np.isfinite(theirs["t_hit"])
    hit = np.isfinite(ours["t_hit"])
    assert hit_o3d.sum() > 0.1 * W * H
    assert (hit != hit_o3d).mean() < 1e-3, "coverage"
    assert np.all(ours["geometry_ids"][hit] == gid)
    assert np.all(ours["geometry_ids"][~hit] == raylit.INVALID_ID)
    assert np.all(ours["primitive_ids"][~hit] == raylit.INVALID_ID)
    both = hit & hit_o3d
    same = ours["primitive_ids"][both] == theirs["primitive_ids"][both]
    assert same.mean() > 0.999, "primitive ids"
    np.testing.assert_allclose(ours["t_hit"][both], theirs["t_hit"][both], rtol=1e-4)
    sel = both.copy()
    sel[both] = same
    np.testing.assert_allclose(ours["primitive_uvs"][sel], theirs["primitive_uvs"][sel], atol=2e-3)
    # t and barycentrics of each hit against the same ray and triangle in float64
    # (Moller-Trumbore): the exact values, which Embree's f32 ones approximate.
    r = rays.numpy()[hit].astype(np.float64)
    a, b, c = (v[f[ours["primitive_ids"][hit].astype(np.int64)]][:, k] for k in range(3))
    e1, e2, dr = b - a, c - a, r[:, 3:]
    pv = np.cross(dr, e2)
    det = np.einsum("ij,ij->i", e1, pv)
    tv = r[:, :3] - a
    u = np.einsum("ij,ij->i", tv, pv) / det
    qv = np.cross(tv, e1)
    w = np.einsum("ij,ij->i", dr, qv) / det
    t_exact = np.einsum("ij,ij->i", e2, qv) / det
    np.testing.assert_allclose(ours["t_hit"][hit], t_exact, rtol=2e-5)
    # The unit direction rounded to f32 moves the hit by ~1e-8, ~1e-5 of a bunny triangle
    # (edges ~1e-3); slivers are ill-conditioned: a few rays differ more.
    err = np.abs(ours["primitive_uvs"][hit] - np.stack([u, w], axis=1)).max(axis=1)
    assert np.quantile(err, 0.999) < 3e-4 and err.max() < 5e-3, (np.quantile(err, 0.999), err.max())
    # The geometric normal from the faces, in float64.
    tri = v[f[ours["primitive_ids"][hit].astype(np.int64)]]
    ng = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    ng /= np.linalg.norm(ng, axis=1, keepdims=True)
    np.testing.assert_allclose(ours["primitive_normals"][hit], ng, atol=1e-4)


def test_render_depth_and_ids_against_open3d_on_the_bunny(bunny):
    v, f = bunny
    o3d_scene, _ = open3d_scene(v, f)
    rays = o3d.t.geometry.RaycastingScene.create_rays_pinhole(
        intrinsic_matrix=o3d.core.Tensor(K),
        extrinsic_matrix=o3d.core.Tensor(np.linalg.inv(BUNNY_POSE)),
        width_px=W,
        height_px=H,
    )
    theirs = {k: t.numpy() for k, t in o3d_scene.cast_rays(rays).items()}
    # The bunny file through the scene loader: its faces keep the file's order.
    scene = raylit.Scene.from_dict(
        {"camera": {"position": [0, 0, 1], "look_at": [0, 0, 0]},
         "mesh": [{"file": "scenes/models/stanford-bunny.obj"}]},
        base_dir=str(__import__("conftest").ROOT),
    )
    cam = raylit.Camera.from_intrinsics(K, W, H, BUNNY_POSE)
    out = scene.render(cam, outputs=("depth", "distance", "primitive_id", "geometry_id"))
    t = theirs["t_hit"]
    hit, hit_o3d = np.isfinite(out["depth"]), np.isfinite(t)
    assert (hit != hit_o3d).mean() < 1e-3
    both = hit & hit_o3d
    # Open3D's pinhole directions have camera z = 1: t_hit is z-depth.
    np.testing.assert_allclose(out["depth"][both], t[both], rtol=1e-4)
    length = np.linalg.norm(rays.numpy()[..., 3:], axis=-1)
    np.testing.assert_allclose(out["distance"][both], (t * length)[both], rtol=1e-4)
    assert (out["primitive_id"][both] == theirs["primitive_ids"][both].astype(np.int64)).mean() > 0.999
    assert np.all(out["geometry_id"][hit] == 0) and np.all(out["primitive_id"][~hit] == -1)


def test_t_hit_is_in_units_of_the_direction_and_bad_rays_miss():
    scene = raylit.Scene()
    scene.add_sphere([0, 0, 0], 1.0)
    rays = np.array(
        [
            [0, 0, 5, 0, 0, -1],
            [0, 0, 5, 0, 0, -4],  # four times as long: a quarter of the t
            [0, 0, 5, 0, 0, 0],  # zero direction
            [0, 0, np.nan, 0, 0, -1],
            [0, 0, 5, 0, 0, 1],  # pointing away
        ],
        dtype=np.float32,
    )
    hits = scene.cast_rays(rays)
    np.testing.assert_allclose(hits["t_hit"][:2], [4.0, 1.0], rtol=1e-6)
    assert np.all(np.isinf(hits["t_hit"][2:]))
    assert np.all(hits["geometry_ids"][2:] == raylit.INVALID_ID)
    np.testing.assert_allclose(hits["primitive_normals"][0], [0, 0, 1], atol=1e-6)
    # Leading axes are kept.
    assert scene.cast_rays(rays.reshape(5, 1, 6))["t_hit"].shape == (5, 1)


def test_cast_rays_of_random_origins_and_directions_against_open3d(bunny):
    """Incoherent rays (no two alike, mixed direction signs, lengths 0.1 to 10) in any
    leading shape: the same hits as Open3D's, and the same answer ray by ray whatever
    the rays beside it."""
    v, f = bunny
    o3d_scene, _ = open3d_scene(v, f)
    rng = np.random.default_rng(11)
    n = 120 * 100
    centre = v.mean(axis=0)
    origins = centre + rng.uniform(-0.15, 0.15, size=(n, 3))
    targets = centre + rng.uniform(-0.08, 0.08, size=(n, 3))
    d = targets - origins
    d *= rng.uniform(0.1, 10.0, size=(n, 1)) / np.linalg.norm(d, axis=1, keepdims=True)
    d[::7] = rng.normal(size=d[::7].shape)  # some pointing anywhere
    rays = np.concatenate([origins, d], axis=1).astype(np.float32)
    theirs = {k: t.numpy() for k, t in o3d_scene.cast_rays(o3d.core.Tensor(rays)).items()}
    scene = raylit.Scene()
    scene.add_mesh(v, f)
    ours = scene.cast_rays(rays)
    hit, hit_o3d = np.isfinite(ours["t_hit"]), np.isfinite(theirs["t_hit"])
    assert 0.2 * n < hit.sum() < 0.9 * n
    assert (hit != hit_o3d).mean() < 2e-3, "coverage"
    both = hit & hit_o3d
    same = ours["primitive_ids"][both] == theirs["primitive_ids"][both]
    assert same.mean() > 0.995, "primitive ids"
    np.testing.assert_allclose(ours["t_hit"][both][same], theirs["t_hit"][both][same], rtol=1e-4)
    # As an image (120, 100, 6), traced in 8 x 8 packets of rays that share nothing.
    grid = scene.cast_rays(rays.reshape(120, 100, 6))
    assert grid["t_hit"].shape == (120, 100) and grid["primitive_normals"].shape == (120, 100, 3)
    np.testing.assert_array_equal(grid["t_hit"].reshape(-1), ours["t_hit"])
    np.testing.assert_array_equal(grid["primitive_ids"].reshape(-1), ours["primitive_ids"])
