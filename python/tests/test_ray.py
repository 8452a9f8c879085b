"""raylit.ray.render_dataset on a local Ray cluster (two CPUs): a worker killed in the
middle of the run loses no item and duplicates none; a rerun skips every item; the .npz
of a view holds the arrays of Scene.render for that camera."""

import json
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]

try:
    import ray
except ImportError:
    if os.environ.get("RAYLIT_REQUIRE_RAY"):
        raise
    pytest.skip(
        "ray is not importable: `pip install ray` to run the Ray tests",
        allow_module_level=True,
    )

import raylit
from raylit.ray import render_dataset

MESHES = ["suzanne.obj", "teapot.obj", "spot.obj", "colour-sphere.ply"]
SIZE = dict(views_per_item=6, width=64, height=48)


@pytest.fixture(scope="module")
def cluster():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def write_manifest(tmp_path, n):
    lines = []
    for i in range(n):
        mesh = str(ROOT / "scenes" / "models" / MESHES[i % len(MESHES)])
        outputs = ["color.png", "npz"] if i % 4 == 0 else ["color.png"]
        lines.append(json.dumps({"id": f"item{i:02}", "mesh": mesh, "outputs": outputs}))
    path = tmp_path / "manifest.jsonl"
    path.write_text("\n".join(lines) + "\n")
    return path, [f"item{i:02}" for i in range(n)]


def test_a_worker_killed_mid_run_loses_and_duplicates_nothing(cluster, tmp_path):
    manifest, ids = write_manifest(tmp_path, 12)
    out = tmp_path / "out"
    killed = []

    def watch(workers):
        pids = ray.get([w.pid.remote() for w in workers])

        def kill_after_first_item():
            deadline = time.time() + 120
            while time.time() < deadline:
                if out.is_dir() and any((out / d / "done.json").exists() for d in os.listdir(out)):
                    os.kill(pids[0], signal.SIGKILL)
                    killed.append(pids[0])
                    return
                time.sleep(0.002)

        threading.Thread(target=kill_after_first_item, daemon=True).start()

    result = render_dataset(manifest, out, num_workers=2, on_workers=watch, **SIZE)
    assert killed, "the worker was killed during the run"
    assert result["failed"] == [], result
    done = result["rendered"] + result["skipped"]
    assert sorted(done) == ids, result  # every item, each once
    assert len(result["rendered"]) >= len(ids) - 1
    stamps = {}
    for i in ids:
        folder = out / i
        record = json.loads((folder / "done.json").read_text())
        assert record["views"] == 6
        names = sorted(os.listdir(folder))
        assert not [n for n in names if n.startswith(".")], names  # no temporary file
        per_view = 2 if i in ids[::4] else 1
        assert len(names) == 1 + 6 * per_view, names
        stamps[i] = (folder / "done.json").stat().st_mtime_ns
    assert not (out / "failed.jsonl").exists()
    again = render_dataset(manifest, out, num_workers=2, **SIZE)
    assert sorted(again["skipped"]) == ids and again["rendered"] == []
    assert all((out / i / "done.json").stat().st_mtime_ns == stamps[i] for i in ids)


def test_failed_items_are_listed(cluster, tmp_path):
    manifest = tmp_path / "m.jsonl"
    good = str(ROOT / "scenes" / "models" / "suzanne.obj")
    manifest.write_text(
        json.dumps({"id": "good", "mesh": good}) + "\n" + json.dumps({"id": "gone", "mesh": "gone.obj"}) + "\n"
    )
    out = tmp_path / "out"
    result = render_dataset(manifest, out, num_workers=1, **SIZE)
    assert result["rendered"] == ["good"] and result["failed"] == ["gone"]
    rows = [json.loads(line) for line in (out / "failed.jsonl").read_text().splitlines()]
    assert [r["id"] for r in rows] == ["gone"] and "gone.obj" in rows[0]["error"]


def test_bad_manifest_line_raises_before_work(tmp_path):
    manifest = tmp_path / "m.jsonl"
    manifest.write_text('{"id": "a", "mesh": "x.obj"}\n{"id": "a", "mesh": "y.obj"}\n')
    with pytest.raises(raylit.SceneError, match="line 2"):
        render_dataset(manifest, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_npz_holds_the_arrays_of_render(cluster, tmp_path):
    scene_path = ROOT / "scenes" / "cornell.toml"
    view = {"position": [0.0, 1.0, 3.6], "look_at": [0.0, 1.0, 0.0], "fov": 50.0, "name": "v"}
    manifest = tmp_path / "m.jsonl"
    manifest.write_text(json.dumps({"id": "c", "scene": str(scene_path), "views": [view], "outputs": ["npz"]}) + "\n")
    out = tmp_path / "out"
    result = render_dataset(manifest, out, num_workers=1)
    assert result["rendered"] == ["c"], result
    got = np.load(out / "c" / "v.npz")
    assert sorted(got.files) == sorted(raylit.OUTPUTS)
    scene = raylit.Scene.load(scene_path)
    cam = raylit.Camera.look_at(
        view["position"], view["look_at"], fov=view["fov"], width=scene.camera.width, height=scene.camera.height
    )
    want = scene.render(cam, outputs=raylit.OUTPUTS)
    for key in raylit.OUTPUTS:
        assert got[key].shape == want[key].shape and got[key].dtype == want[key].dtype, key
        if key in ("distance", "position"):
            np.testing.assert_allclose(got[key], want[key], rtol=1e-6, equal_nan=True, err_msg=key)
        else:
            np.testing.assert_array_equal(got[key], want[key], err_msg=key)
