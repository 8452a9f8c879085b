"""Renders against the CLI (the same EXR, byte for byte), camera conventions, batches,
the GIL, shading and sRGB against independent values, and errors."""

import json
import threading
import time

import numpy as np
import pytest

import raylit
from conftest import ROOT, read_obj
from test_geometry import BUNNY_POSE, K, look_at_pose

SCENES = sorted((ROOT / "scenes").glob("*.toml"))
EVERYTHING = ("color", "depth", "normal", "ambient", "diffuse", "specular", "emission")


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_every_bundled_scene_gives_the_clis_exr_byte_for_byte(path, cli, tmp_path):
    scene = raylit.Scene.load(path)
    cam = scene.camera
    w, h = max(1, cam.width // 4), max(1, cam.height // 4)
    cli("render", path, "-o", tmp_path / "cli.exr", "--width", w, "--height", h, "-q")
    scene.set("image.width", w)
    scene.set("image.height", h)
    out = scene.render(outputs=EVERYTHING)
    assert out["color"].shape == (h, w, 4)
    raylit.write(out, tmp_path / "py.exr")
    assert (tmp_path / "py.exr").read_bytes() == (tmp_path / "cli.exr").read_bytes()


def test_png_and_to_srgb8_are_the_clis(cli, tmp_path):
    path = ROOT / "scenes" / "lit.toml"
    cli("render", path, "-o", tmp_path / "cli.png", "--width", 96, "--height", 72, "-q")
    scene = raylit.Scene.load(path)
    out = scene.render(raylit.Camera.look_at(*_scene_camera(path), width=96, height=72))
    raylit.write(out, tmp_path / "py.png")
    assert (tmp_path / "py.png").read_bytes() == (tmp_path / "cli.png").read_bytes()


def _scene_camera(path):
    import tomllib

    c = tomllib.loads(path.read_text())["camera"]
    return c["position"], c["look_at"], c.get("up", [0, 1, 0]), c.get("fov", 45.0)


def test_to_srgb8_is_the_srgb_transfer_function_in_float64():
    rng = np.random.default_rng(1)
    c = rng.uniform(-0.1, 1.2, size=(64, 64, 4)).astype(np.float32)
    got = raylit.to_srgb8(c)
    v = np.clip(c[..., :3].astype(np.float64), 0, 1)
    e = np.where(v <= 0.0031308, 12.92 * v, 1.055 * v ** (1 / 2.4) - 0.055)
    want = np.floor(e * 255 + 0.5)
    assert np.all(got[..., :3] == want)
    assert np.all(got[..., 3] == np.round(np.clip(c[..., 3], 0, 1) * 255))
    # One stop of exposure doubles the linear value.
    np.testing.assert_array_equal(
        raylit.to_srgb8(c, exposure=1.0)[..., :3], raylit.to_srgb8(c * 2)[..., :3]
    )


def test_look_at_is_the_scene_files_camera():
    path = ROOT / "scenes" / "bunny.toml"
    scene = raylit.Scene.load(path)
    pos, at, up, fov = _scene_camera(path)
    cam = raylit.Camera.look_at(pos, at, up, fov, width=160, height=160)
    scene.set("image.width", 160)
    scene.set("image.height", 160)
    a = scene.render(outputs=EVERYTHING)
    b = scene.render(cam, outputs=EVERYTHING)
    for k in EVERYTHING:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_opencv_and_opengl_poses_of_one_camera_give_identical_arrays():
    scene = raylit.Scene.load(ROOT / "scenes" / "bunny.toml")
    gl = BUNNY_POSE @ np.diag([1.0, -1.0, -1.0, 1.0])
    cv_cam = raylit.Camera.from_intrinsics(K, 320, 240, BUNNY_POSE, convention="opencv")
    gl_cam = raylit.Camera.from_intrinsics(K, 320, 240, gl, convention="opengl")
    a = scene.render(cv_cam, outputs=raylit.OUTPUTS)
    b = scene.render(gl_cam, outputs=raylit.OUTPUTS)
    assert np.isfinite(a["depth"]).sum() > 1000
    for k in raylit.OUTPUTS:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_render_batch_is_the_single_renders():
    scene = raylit.Scene.load(ROOT / "scenes" / "bunny.toml")
    cams = [
        raylit.Camera.from_intrinsics(
            K, 200, 150, look_at_pose([0.3 * np.sin(a), 0.15, 0.3 * np.cos(a)], [-0.017, 0.11, 0])
        )
        for a in np.linspace(0, 2 * np.pi, 4, endpoint=False)
    ]
    cams.append(raylit.Camera.look_at([0, 0.3, 0.3], [-0.017, 0.11, 0], width=200, height=150))
    batch = scene.render_batch(cams, outputs=raylit.OUTPUTS, samples=2)
    for b, cam in enumerate(cams):
        one = scene.render(cam, outputs=raylit.OUTPUTS, samples=2)
        for k in raylit.OUTPUTS:
            assert batch[k].shape == (len(cams),) + one[k].shape
            np.testing.assert_array_equal(batch[k][b], one[k], err_msg=f"{k} of view {b}")


def test_a_render_after_others_is_that_of_a_new_scene():
    # Each render rebases the tree of the one before (other views, modes, outputs, sizes):
    # the arrays of a scene that builds its own tree.
    path = ROOT / "scenes" / "bunny.toml"
    used = raylit.Scene.load(path)
    geometry = ("depth", "normal", "geometry_id", "primitive_id")
    runs = [(0.3, None, raylit.OUTPUTS, 1), (2.0, "depth", raylit.OUTPUTS, 2), (4.1, None, geometry, 1),
            (5.0, "normals", raylit.OUTPUTS, 1), (1.1, None, geometry, 1)]
    for k, (a, mode, outputs, samples) in enumerate(runs):
        size = (200, 150) if k % 2 == 0 else (160, 120)
        eye = [0.3 * np.sin(a), 0.15, 0.3 * np.cos(a)]
        cam = raylit.Camera.look_at(eye, [-0.017, 0.11, 0], width=size[0], height=size[1])
        again = used.render(cam, outputs=outputs, mode=mode, samples=samples)
        new = raylit.Scene.load(path).render(cam, outputs=outputs, mode=mode, samples=samples)
        assert np.isfinite(new["depth"]).sum() > 1000
        for key in outputs:
            np.testing.assert_array_equal(again[key], new[key], err_msg=f"{key} of run {k}")


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_outputs_not_asked_are_absent_and_the_asked_ones_those_of_a_full_render(path):
    scene = raylit.Scene.load(path)
    cam = scene.camera
    w, h = max(1, cam.width // 4), max(1, cam.height // 4)
    scene.set("image.width", w)
    scene.set("image.height", h)
    for samples in (1, 2):
        full = scene.render(outputs=raylit.OUTPUTS, samples=samples)
        for asked in [("depth",), ("normal",), ("depth", "normal", "geometry_id", "primitive_id"),
                      ("distance", "position"), ("diffuse", "depth")]:
            out = scene.render(outputs=asked, samples=samples)
            assert sorted(out) == sorted(asked)
            for k in asked:
                np.testing.assert_array_equal(out[k], full[k], err_msg=f"{k} of {asked}, {samples} spp")
        batch = scene.render_batch([scene.camera] * 2, outputs=("depth", "normal"), samples=samples)
        assert sorted(batch) == ["depth", "normal"]
        for k in batch:
            np.testing.assert_array_equal(batch[k][1], full[k], err_msg=f"batch {k}, {samples} spp")


def test_other_threads_run_while_a_render_runs():
    scene = raylit.Scene.load(ROOT / "scenes" / "bunny.toml")
    cam = raylit.Camera.look_at([-0.017, 0.11, 0.34], [-0.017, 0.11, 0], width=1200, height=1200)
    count = [0]
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            count[0] += 1

    thread = threading.Thread(target=spin)
    thread.start()
    time.sleep(0.05)
    started, before = time.perf_counter(), count[0]
    scene.render(cam, samples=4, outputs=("color", "depth", "geometry_id"), threads=1)
    took, during = time.perf_counter() - started, count[0] - before
    stop.set()
    thread.join()
    assert took > 0.2, "the render must be long enough to tell"
    # With the GIL held, the spinning thread could not have counted at all.
    assert during > 1000 * took, (during, took)


def test_shade_is_raylit_shade(cli, tmp_path):
    path = ROOT / "scenes" / "lit.toml"
    scene = raylit.Scene.load(path)
    import tomllib

    material = tomllib.loads(path.read_text())["material"][0]["name"]
    rng = np.random.default_rng(7)
    p = rng.normal(size=(200, 3))
    n = rng.normal(size=(200, 3))
    n[5] = 0.0  # refused: a zero normal
    lines = "".join(
        json.dumps({"position": a.tolist(), "normal": b.tolist(), "material": material}) + "\n"
        for a, b in zip(p, n)
    )
    answers = [json.loads(l) for l in cli("shade", path, stdin=lines).stdout.splitlines()]
    res = scene.shade(p, n, material)
    assert res["invalid"].tolist() == [5] and "error" in answers[5]
    for key in ("color", "emission", "ambient", "diffuse", "specular"):
        want = np.array(
            [a[key] if "error" not in a else [np.nan] * res[key].shape[1] for a in answers],
            dtype=np.float32,
        )
        np.testing.assert_array_equal(res[key], want, err_msg=key)
    with pytest.raises(raylit.SceneError, match="no \\[\\[material\\]\\] is named"):
        scene.shade(p, n, "no such material")


def test_meshes_from_arrays_files_and_spheres_get_ids_in_order(bunny, tmp_path):
    v, f = bunny
    scene = raylit.Scene()
    scene.add_material("red", diffuse=[0.8, 0.1, 0.1])
    scene.add_light(type="directional", direction=[0, 0, -1])
    a = scene.add_mesh(v, f, material="red")
    b = scene.add_sphere([0.1, 0.1, 0.0], 0.03)
    c = scene.add_mesh(v, f, transform=np.array(
        [[1, 0, 0, -0.15], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float))
    d = scene.add_file(ROOT / "scenes" / "models" / "stanford-bunny.obj",
                       transform=np.diag([1.0, -1.0, 1.0, 1.0]) @ np.eye(4))
    assert (a, b, c, d) == (0, 1, 2, [3])
    cam = raylit.Camera.look_at([-0.05, 0.0, 0.6], [-0.05, 0.0, 0.0], width=200, height=200)
    out = scene.render(cam, outputs=("geometry_id", "primitive_id", "position", "color"))
    ids = out["geometry_id"]
    assert set(np.unique(ids)) == {-1, 0, 1, 2, 3}
    pos = out["position"]
    # Each id where its geometry is: the moved copy left, the flipped file below y = 0.
    assert np.all(pos[ids == 2][:, 0] < 0.07) and np.all(pos[ids == 3][:, 1] <= 1e-6)
    # A primitive id is the face as given: the hit point lies in that face's plane.
    hit = ids == 0
    tri = v[f[out["primitive_id"][hit]]]
    ng = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    ng /= np.linalg.norm(ng, axis=1, keepdims=True)
    off = np.abs(np.einsum("ij,ij->i", pos[hit] - tri[:, 0], ng))
    assert np.quantile(off, 0.99) < 1e-5
    assert np.all(out["color"][ids == 0][:, 1] < out["color"][ids == 0][:, 0] + 1e-6)


def test_add_trimesh_equals_add_mesh():
    trimesh = pytest.importorskip("trimesh")
    box = trimesh.creation.box(extents=[1, 2, 0.5])
    a, b = raylit.Scene(), raylit.Scene()
    a.add_trimesh(box)
    b.add_mesh(np.asarray(box.vertices), np.asarray(box.faces))
    cam = raylit.Camera.look_at([2, 1.5, 3], [0, 0, 0], width=64, height=48)
    for k, v in a.render(cam, outputs=raylit.OUTPUTS).items():
        np.testing.assert_array_equal(v, b.render(cam, outputs=raylit.OUTPUTS)[k], err_msg=k)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda s: s.add_mesh(np.zeros((4, 2)), [[0, 1, 2]]), r"vertices: expected shape \(n, 3\), got \(4, 2\)"),
        (lambda s: s.add_mesh([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]], [[0, 1, 2]]), r"vertices\[2\]: not finite"),
        (lambda s: s.add_mesh(np.eye(3), [[0, 1, 2], [0, 2, 7]]), r"faces\[1\]: index 7 is not one of the 3 vertices"),
        (lambda s: s.add_mesh(np.eye(3), [[0, 1, -1]]), r"faces\[0\]: index -1"),
        (lambda s: s.add_mesh(np.eye(3), [[0.0, 1.0, 2.0]]), r"faces: expected integers"),
        (lambda s: s.add_mesh(np.eye(3), [[0, 1, 2]], normals=np.ones((2, 3))), r"normals: 2 rows, but there are 3 vertices"),
        (lambda s: s.add_mesh(np.eye(3), [[0, 1, 2]], material="nope"), r"add_mesh: material: no \[\[material\]\] is named \"nope\""),
        (lambda s: s.add_mesh(np.eye(3), [[0, 1, 2]], transform=np.eye(3)), r"transform: expected a 4x4 matrix"),
        (lambda s: s.add_sphere([0, 0, 0], -1), r"sphere\[0\].radius: expected a radius > 0"),
        (lambda s: s.add_light(type="spot", position=[0, 0, 0], cutoff=100), r"light\[0\].cutoff"),
        (lambda s: s.set("shading.mode", "sideways"), r"shading.mode"),
        (lambda s: raylit.Camera.from_intrinsics(K, 64, 48, np.diag([2.0, 2.0, 2.0, 1.0])), r"pose: the rotation part must be a rotation"),
        (lambda s: raylit.Camera.from_intrinsics(K, 64, 48, np.diag([1.0, 1.0, -1.0, 1.0])), r"pose: .*det"),
        (lambda s: raylit.Camera.from_intrinsics(K, 64, 48, np.eye(4), convention="d3d"), r"convention"),
        (lambda s: raylit.Camera.look_at([0, 0, 0], [0, 0, 0]), r"camera.look_at: must differ from camera.position"),
        (lambda s: s.render(outputs=("colour",)), r"outputs: unknown output"),
        (lambda s: s.cast_rays(np.zeros((3, 5))), r"rays: expected shape \(\.\.\., 6\)"),
    ],
)
def test_bad_input_raises_a_scene_error_naming_what_is_wrong(call, message):
    scene = raylit.Scene()
    with pytest.raises(raylit.SceneError, match=message):
        call(scene)
    assert issubclass(raylit.SceneError, ValueError)
    # The scene is as it was.
    assert scene.geometry_count == 0


def test_a_bad_scene_file_gives_the_clis_message(cli, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[camera]\nposition = [0, 0, 1]\nlook_at = [0, 0, 0]\n\n[[light]]\ntype = "spot"\nposition = [0, 0, 1]\ncutoff = 95\n')
    with pytest.raises(raylit.SceneError) as e:
        raylit.Scene.load(bad)
    assert str(e.value) in cli("render", bad, check=False).stderr
    bad.write_text("[camera]\nposition = [0, 0, 1\n")
    with pytest.raises(raylit.SceneError) as e:
        raylit.Scene.load(bad)
    assert "line 3, column 1" in str(e.value) and str(e.value) in cli("render", bad, check=False).stderr
    with pytest.raises(OSError):
        raylit.Scene.load(tmp_path / "missing.toml")


TWO_OBJECTS = """\
# two quads side by side, each its own object
o left
v -2 -1 0
v -0.5 -1 0
v -0.5 1 0
v -2 1 0
f 1 2 3
f 1 3 4
o right
v 0.5 -1 0
v 2 -1 0
v 2 1 0
v 0.5 1 0
f 5 6 7
f 5 7 8
"""


def _objects_scene(tmp_path):
    path = tmp_path / "two.obj"
    path.write_text(TWO_OBJECTS)
    return path


def test_each_object_of_a_mesh_file_is_a_geometry(tmp_path):
    path = _objects_scene(tmp_path)
    cam = raylit.Camera.look_at([0, 0, 4], [0, 0, 0], width=80, height=40)
    # add_file: one id per OBJ object, then the sphere's.
    scene = raylit.Scene()
    first = scene.add_mesh([[0, 2, 0], [1, 2, 0], [0, 3, 0]], [[0, 1, 2]])
    assert scene.add_file(path) == [1, 2]
    assert scene.add_sphere([0, 0, 1], 0.25) == 3
    assert (first, scene.geometry_count) == (0, 4)
    out = scene.render(cam, outputs=("geometry_id", "primitive_id", "position"))
    ids, x = out["geometry_id"], out["position"][..., 0]
    assert set(np.unique(ids)) == {-1, 1, 2, 3}
    # Where each is: the left quad at x < -0.5, the right one at x > 0.5 (z = 0 both).
    assert np.all(x[ids == 1] < -0.5 + 1e-6) and np.all(x[ids == 2] > 0.5 - 1e-6)
    assert np.all(np.abs(out["position"][ids == 1][:, 2]) < 1e-6)
    # Primitive ids count within each object: its two triangles, 0 and 1.
    for g in (1, 2):
        assert set(np.unique(out["primitive_id"][ids == g])) == {0, 1}
    # The same file in a scene document: its objects, then the document's sphere.
    doc = raylit.Scene.from_dict(
        {"camera": {"position": [0, 0, 4], "look_at": [0, 0, 0]},
         "mesh": [{"file": str(path)}],
         "sphere": [{"center": [0, 0, 1], "radius": 0.25}]}
    )
    assert doc.geometry_count == 3
    np.testing.assert_array_equal(
        doc.render(cam, outputs=("geometry_id",))["geometry_id"], np.where(ids > 0, ids - 1, -1)
    )
    # cast_rays reports the same ids: a ray down each quad's middle.
    rays = np.array([[-1.2, 0, 4, 0, 0, -1], [1.2, 0, 4, 0, 0, -1], [0, 0, 4, 0, 0, -1]],
                    dtype=np.float32)
    assert doc.cast_rays(rays)["geometry_ids"].tolist() == [0, 1, 2]


def test_geometry_batch_is_the_single_full_renders():
    # Geometry alone at one sample (no film) against full renders with colour (the film's
    # layers and hits), view by view; a sphere for a second geometry id; a size of partial
    # 16 x 16 blocks.
    v, f = read_obj(ROOT / "scenes" / "models" / "stanford-bunny.obj")
    scene = raylit.Scene()
    scene.add_mesh(v, f)
    scene.add_sphere([0.08, 0.12, 0.0], 0.025)
    k = np.array([[260.0, 0.0, 100.3], [0.0, 250.0, 72.1], [0.0, 0.0, 1.0]])
    cams = [
        raylit.Camera.from_intrinsics(
            k, 203, 141, look_at_pose([0.3 * np.sin(a), 0.15, 0.3 * np.cos(a)], [-0.017, 0.11, 0])
        )
        for a in np.linspace(0, 2 * np.pi, 5, endpoint=False)
    ]
    geometry = ("depth", "distance", "normal", "position", "geometry_id", "primitive_id")
    for threads in (1, 2):
        batch = scene.render_batch(cams, outputs=geometry, threads=threads)
        assert sorted(batch) == sorted(geometry)
        for b, cam in enumerate(cams):
            full = scene.render(cam, outputs=raylit.OUTPUTS, threads=threads)
            for k in geometry:
                np.testing.assert_array_equal(batch[k][b], full[k], err_msg=f"{k} of view {b}")
        assert set(np.unique(batch["geometry_id"])) == {-1, 0, 1}


@pytest.mark.parametrize("samples", [1, 4])
def test_freed_arrays_are_reused_and_written_whole(samples):
    scene = raylit.Scene.load(ROOT / "scenes" / "bunny.toml")
    cam = raylit.Camera.look_at([0, 0.3, 0.3], [-0.017, 0.11, 0], width=96, height=80)
    outputs = ("depth", "normal", "position", "geometry_id", "primitive_id")
    before = raylit.set_pool_limit(0)
    try:
        assert raylit.pool_bytes() == 0
        first = {k: a.copy() for k, a in scene.render(cam, outputs=outputs, samples=samples).items()}
        assert raylit.pool_bytes() == 0
        raylit.set_pool_limit(1 << 24)
        out = scene.render(cam, outputs=outputs, samples=samples)
        size = sum(a.nbytes for a in out.values())
        for a in out.values():
            a[...] = 7  # writable; scribbled before it goes back to the pool
        del out, a
        assert raylit.pool_bytes() == size
        again = scene.render(cam, outputs=outputs, samples=samples)
        assert raylit.pool_bytes() == 0  # every buffer taken again
        for k in outputs:
            np.testing.assert_array_equal(again[k], first[k], err_msg=k)
        del again
        raylit.set_pool_limit(size - 1)  # the oldest buffers beyond the limit are freed
        assert 0 < raylit.pool_bytes() < size
    finally:
        raylit.set_pool_limit(before)
