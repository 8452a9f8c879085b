"""Shared fixtures: the repository, the CLI binary, the bunny as arrays."""

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def cli_binary():
    """The `raylit` CLI: $RAYLIT_BIN, else the release build of this clone."""
    path = os.environ.get("RAYLIT_BIN") or str(ROOT / "target" / "release" / "raylit")
    return path if shutil.which(path) else None


@pytest.fixture(scope="session")
def cli():
    path = cli_binary()
    if path is None:
        pytest.fail("the raylit CLI is needed: build it (cargo build --release) or set RAYLIT_BIN")

    def run(*args, stdin=None, check=True):
        return subprocess.run(
            [path, *map(str, args)], input=stdin, capture_output=True, text=True, check=check
        )

    return run


def read_obj(path):
    """Vertices and triangles of an OBJ of `v x y z` and `f a b c` lines (1-based), read
    with NumPy alone: an independent reader of the bundled bunny."""
    v, f = [], []
    with open(path) as lines:
        for line in lines:
            if line.startswith("v "):
                v.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("f "):
                f.append([int(x.split("/")[0]) - 1 for x in line.split()[1:4]])
    return np.array(v, dtype=np.float64), np.array(f, dtype=np.int64)


@pytest.fixture(scope="session")
def bunny():
    return read_obj(ROOT / "scenes" / "models" / "stanford-bunny.obj")
