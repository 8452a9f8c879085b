"""raylit from Python: render meshes headless on the CPU, NumPy arrays in and out.

Depth, distance, normals, positions, geometry and primitive ids and OpenGL-lit colour of
a scene, without a GL context; ``cast_rays`` with Open3D's keys; every render, ray cast
and shading call releases the GIL and runs on raylit's own thread pool.

Conventions: world units as the meshes give them; image row 0 at the top; ``depth`` is
z-depth along the optical axis, ``distance`` the length along the ray from the eye;
colours are linear RGB(A); a camera ``pose`` is camera-to-world.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from ._raylit import INVALID_ID, Camera, SceneError
from . import _raylit

__all__ = [
    "Camera",
    "INVALID_ID",
    "OUTPUTS",
    "Scene",
    "SceneError",
    "pool_bytes",
    "set_pool_limit",
    "to_srgb8",
    "write",
]

#: Every key ``render`` can return.
OUTPUTS = (
    "color",
    "depth",
    "distance",
    "normal",
    "position",
    "geometry_id",
    "primitive_id",
    "ambient",
    "diffuse",
    "specular",
    "emission",
)

PathLike = Union[str, "os.PathLike[str]"]


def _rows(name: str, a: Any, width: Union[int, Tuple[int, ...]], dtype: Any) -> np.ndarray:
    """``a`` as a C-contiguous (n, width) array of ``dtype``, or a SceneError naming it."""
    arr = np.asarray(a)
    widths = (width,) if isinstance(width, int) else width
    if arr.ndim != 2 or arr.shape[1] not in widths:
        want = " or ".join(f"(n, {w})" for w in widths)
        raise SceneError(f"{name}: expected shape {want}, got {arr.shape}")
    if np.issubdtype(dtype, np.integer):
        if not (np.issubdtype(arr.dtype, np.integer) or arr.dtype == np.bool_):
            raise SceneError(f"{name}: expected integers, got dtype {arr.dtype}")
    elif not (np.issubdtype(arr.dtype, np.number) or arr.dtype == np.bool_):
        raise SceneError(f"{name}: expected numbers, got dtype {arr.dtype}")
    return np.ascontiguousarray(arr, dtype=dtype)


def _matrix(name: str, m: Any) -> Optional[List[List[float]]]:
    if m is None:
        return None
    arr = np.asarray(m, dtype=np.float64)
    if arr.shape != (4, 4):
        raise SceneError(f"{name}: expected a 4x4 matrix, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise SceneError(f"{name}: expected finite numbers")
    return arr.tolist()


_IDENTITY = np.eye(4).tolist()


def _srgb_decode(c: np.ndarray) -> np.ndarray:
    """8-bit display values to linear (the sRGB EOTF, IEC 61966-2-1), in float64."""
    v = c.astype(np.float64) / 255.0
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


def _colors(colors: Any, n: int) -> Optional[np.ndarray]:
    if colors is None:
        return None
    arr = np.asarray(colors)
    if arr.ndim != 2 or arr.shape[1] not in (3, 4):
        raise SceneError(f"colors: expected shape (n, 3) or (n, 4), got {arr.shape}")
    if arr.dtype == np.uint8:
        arr = _srgb_decode(arr[:, :3])
    return _rows("colors", arr[:, :3], 3, np.float32)


def _toml_value(value: Any) -> str:
    """A Python value as the TOML text ``--set`` takes."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, str)):
        return json.dumps(value)
    if isinstance(value, np.ndarray):
        value = value.tolist()
    return json.dumps(value)


class Scene:
    """A scene: the scene file's settings, lights and materials, and its geometry.

    ``Scene()`` is empty (no geometry, no lights, the scene file's defaults, a camera at
    (0, 0, 5) looking at the origin);
    ``Scene.load(path)`` reads a scene file exactly as the CLI does; ``Scene.from_dict``
    takes the scene file's structure as Python data. Geometry ids count from 0 in the
    order geometry is added (in a scene file: meshes in file order, each file's geometries
    in order, then spheres); a mesh file has one per OBJ ``o``/``g`` group, per glTF node's
    mesh instance, or one for a whole PLY or STL file.
    """

    def __init__(self) -> None:
        self._doc: Dict[str, Any] = {"camera": {"position": [0.0, 0.0, 5.0], "look_at": [0.0, 0.0, 0.0]}}
        self._path = Path.cwd() / "<scene>.json"
        self._original: Optional[str] = None
        self._overrides: List[Tuple[str, str]] = []
        self._parts: List[tuple] = []
        # How many geometry ids each part has (a mesh file: one per geometry in it).
        self._ids: List[int] = []
        self._native: Optional[Any] = None

    # -- construction -------------------------------------------------------------------

    @classmethod
    def load(cls, path: PathLike) -> "Scene":
        """Reads the scene file at ``path`` (``.toml`` or ``.json``), as ``raylit render`` does;
        relative mesh and texture paths are resolved against its folder."""
        scene = cls()
        scene._path = Path(os.path.abspath(os.fspath(path)))
        doc, text = _raylit.read_document(scene._path)
        scene._doc = json.loads(doc)
        scene._original = text
        scene._parts_from_document()
        scene._build()
        return scene

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any], base_dir: Optional[PathLike] = None) -> "Scene":
        """A scene from the scene file's structure as Python data (``{"image": {...},
        "mesh": [{"file": ...}], ...}``); relative paths are resolved against ``base_dir``
        (the current folder by default)."""
        scene = cls()
        folder = Path(os.path.abspath(os.fspath(base_dir))) if base_dir is not None else Path.cwd()
        scene._path = folder / "<dict>.json"
        try:
            scene._doc = json.loads(json.dumps(doc, default=_jsonable))
        except (TypeError, ValueError) as e:
            raise SceneError(f"from_dict: {e}") from None
        scene._parts_from_document()
        scene._build()
        return scene

    def _parts_from_document(self) -> None:
        meshes = self._doc.get("mesh", [])
        spheres = self._doc.get("sphere", [])
        count = lambda x: len(x) if isinstance(x, list) else 1  # noqa: E731
        self._parts = [("doc_mesh", i) for i in range(count(meshes))]
        self._parts += [("sphere", i) for i in range(count(spheres))]
        self._ids = [1] * len(self._parts)

    def _changed(self) -> None:
        self._original = None
        self._native = None

    def _build(self) -> Any:
        if self._native is None:
            self._native = _raylit.NativeScene(
                json.dumps(self._doc), self._path, self._overrides, self._parts, self._original
            )
            self._ids = list(self._native.part_ids)
        return self._native

    # -- geometry -----------------------------------------------------------------------

    def add_mesh(
        self,
        vertices: Any,
        faces: Any,
        *,
        normals: Any = None,
        uvs: Any = None,
        colors: Any = None,
        material: Optional[str] = None,
        transform: Any = None,
    ) -> int:
        """Adds a triangle mesh; returns its geometry id.

        ``vertices`` (N, 3) and ``faces`` (M, 3) array-likes (any float / integer dtype,
        copied once into float32 / int); faces index ``vertices`` counter-clockwise seen
        from the front. ``normals`` (N, 3) per vertex (else smooth, area-weighted),
        ``uvs`` (N, 2), ``colors`` (N, 3) or (N, 4): floats linear 0..1, uint8 display
        values (sRGB-decoded). ``material`` a material's name (else OpenGL's default);
        ``transform`` a 4x4 object-to-world matrix. Bad rows raise ``SceneError`` naming
        the first (``faces[7]: index 1204 is not one of the 1200 vertices``).
        """
        v = _rows("vertices", vertices, 3, np.float32)
        f = _rows("faces", faces, 3, np.int64)
        n = None if normals is None else _rows("normals", normals, 3, np.float32)
        uv = None if uvs is None else _rows("uvs", uvs, 2, np.float32)
        c = _colors(colors, len(v))
        t = _matrix("transform", transform)
        self._check_material("add_mesh", material)
        _raylit.check_mesh(v, f, n, uv, c, t)
        gid = self.geometry_count
        self._parts.append(("arrays", v, f, n, uv, c, t or _IDENTITY, material))
        self._ids.append(1)
        self._changed()
        return gid

    def _check_material(self, what: str, name: Optional[str]) -> None:
        materials = self._doc.get("material", [])
        known = [m.get("name") for m in materials if isinstance(m, dict)]
        if name is not None and name not in known:
            raise SceneError(
                f'{what}: material: no [[material]] is named "{name}" (defined: {known})'
            )

    def add_file(
        self, path: PathLike, *, material: Optional[str] = None, transform: Any = None
    ) -> List[int]:
        """Adds a mesh file (as a scene file's ``[[mesh]]``; relative to the current folder);
        returns its geometry ids, one per geometry in the file: an OBJ ``o``/``g`` group, a
        glTF node's mesh instance, a whole PLY or STL file."""
        t = _matrix("transform", transform)
        first, ids = self.geometry_count, list(self._ids)
        self._parts.append(("file", os.path.abspath(os.fspath(path)), material, t or _IDENTITY))
        self._changed()
        try:
            self._build()
        except Exception:
            self._parts.pop()
            self._ids = ids
            self._changed()
            raise
        return list(range(first, self.geometry_count))

    def add_trimesh(self, mesh_or_scene: Any, *, material: Optional[str] = None) -> List[int]:
        """Adds a ``trimesh.Trimesh`` or every mesh of a ``trimesh.Scene`` (with its node
        transforms); vertex colours are kept. Duck-typed: trimesh is not imported."""
        ids = []
        graph = getattr(mesh_or_scene, "graph", None)
        if graph is not None and hasattr(mesh_or_scene, "geometry"):
            for node in graph.nodes_geometry:
                transform, name = graph[node]
                ids.append(
                    self._add_trimesh_one(mesh_or_scene.geometry[name], material, transform)
                )
            return ids
        return [self._add_trimesh_one(mesh_or_scene, material, None)]

    def _add_trimesh_one(self, mesh: Any, material: Optional[str], transform: Any) -> int:
        colors = None
        visual = getattr(mesh, "visual", None)
        if visual is not None and getattr(visual, "kind", None) == "vertex":
            colors = np.asarray(visual.vertex_colors)
        return self.add_mesh(
            mesh.vertices, mesh.faces, colors=colors, material=material, transform=transform
        )

    def add_sphere(
        self, center: Sequence[float], radius: float, *, material: Optional[str] = None
    ) -> int:
        """Adds an analytic sphere (world units); returns its geometry id."""
        sphere: Dict[str, Any] = {"center": [float(x) for x in center], "radius": float(radius)}
        if material is not None:
            sphere["material"] = material
        spheres = self._doc.setdefault("sphere", [])
        spheres.append(sphere)
        gid, ids = self.geometry_count, list(self._ids)
        self._parts.append(("sphere", len(spheres) - 1))
        self._ids.append(1)
        self._changed()
        try:
            self._build()
        except Exception:
            spheres.pop()
            self._parts.pop()
            self._ids = ids
            self._changed()
            raise
        return gid

    # -- settings -----------------------------------------------------------------------

    def add_material(self, name: str, **keys: Any) -> None:
        """Adds a ``[[material]]``: ``ambient``, ``diffuse`` ([r, g, b] or [r, g, b, a]),
        ``specular``, ``emission``, ``shininess``, ``back`` (a dict), ``texture``."""
        self._add_table("material", dict(name=name, **keys))

    def add_light(self, **keys: Any) -> None:
        """Adds a ``[[light]]``: ``type`` ("directional", "point", "spot"), ``position``,
        ``direction``, ``ambient``, ``diffuse``, ``specular``, ``attenuation``, ``cutoff``,
        ``exponent``, ``enabled``."""
        self._add_table("light", keys)

    def _add_table(self, key: str, table: Dict[str, Any]) -> None:
        items = self._doc.setdefault(key, [])
        items.append(json.loads(json.dumps(table, default=_jsonable)))
        self._changed()
        try:
            self._build()
        except Exception:
            items.pop()
            self._changed()
            raise

    def set(self, key: str, value: Any) -> None:
        """Sets a scene-file key as the CLI's ``--set`` does:
        ``scene.set("shading.model", "blinn")``, ``scene.set("light.0.cutoff", 20)``."""
        self._overrides.append((key, _toml_value(value)))
        self._native = None
        try:
            self._build()
        except Exception:
            self._overrides.pop()
            self._native = None
            raise

    # -- queries ------------------------------------------------------------------------

    @property
    def camera(self) -> Camera:
        """The scene file's camera, with its ``[image]`` size."""
        return self._build().camera()

    @property
    def warnings(self) -> List[str]:
        """What was odd but not fatal while loading (missing MTL, faces without area, ...)."""
        return list(self._build().warnings)

    @property
    def geometry_count(self) -> int:
        """How many geometry ids there are."""
        return sum(self._ids)

    def render(
        self,
        camera: Optional[Camera] = None,
        *,
        outputs: Iterable[str] = ("color",),
        samples: Optional[int] = None,
        mode: Optional[str] = None,
        threads: Optional[int] = None,
        precision: str = "f32",
    ) -> Dict[str, np.ndarray]:
        """Renders through ``camera`` (the scene's when None); returns a dict of arrays.

        ``color`` (H, W, 4) float32 linear RGBA (the mode applied); ``depth`` (H, W) z-depth
        along the optical axis, inf on a miss; ``distance`` (H, W) along the ray from the
        eye, inf on a miss; ``normal`` (H, W, 3) world-space unit shading normal, 0 on a
        miss; ``position`` (H, W, 3) world-space hit point, NaN on a miss; ``geometry_id``
        and ``primitive_id`` (H, W) int32, -1 on a miss; ``ambient``, ``diffuse``,
        ``specular``, ``emission`` (H, W, 3). With ``samples > 1`` colour, depth, normal and
        the components are the EXR's resolve, the others those of the pixel's nearest
        sample. ``threads``: worker threads (all cores when None). The scene keeps the
        BVH of its last render: a render after the first rebases it to its eye rather than
        building one (a loop of ``render`` calls costs little more than ``render_batch``).
        """
        return self._build().render(
            camera, list(outputs), samples, mode, threads, precision
        )

    def render_batch(
        self,
        cameras: Sequence[Camera],
        *,
        outputs: Iterable[str] = ("color",),
        samples: Optional[int] = None,
        mode: Optional[str] = None,
        threads: Optional[int] = None,
        precision: str = "f32",
    ) -> Dict[str, np.ndarray]:
        """``render`` of each camera (all of one image size), stacked on a leading axis
        (B, H, W, ...); each view is identical to its single render."""
        return self._build().render_batch(
            list(cameras), list(outputs), samples, mode, threads, precision
        )

    def cast_rays(self, rays: Any, threads: Optional[int] = None) -> Dict[str, np.ndarray]:
        """Open3D's ``RaycastingScene.cast_rays``: ``rays`` (..., 6) float32 (origin xyz,
        direction xyz, any non-zero length) -> ``t_hit`` (...) in units of the direction's
        length (inf on a miss), ``geometry_ids`` and ``primitive_ids`` (...) uint32
        (``INVALID_ID`` on a miss), ``primitive_uvs`` (..., 2) barycentric weights of the
        triangle's second and third corner, ``primitive_normals`` (..., 3) the unit
        geometric normal ``normalize((B - A) x (C - A))`` (spheres: outward). A zero or
        non-finite ray is a miss."""
        arr = np.asarray(rays)
        if arr.ndim < 1 or arr.shape[-1] != 6:
            raise SceneError(f"rays: expected shape (..., 6), got {arr.shape}")
        lead = arr.shape[:-1]
        flat = np.ascontiguousarray(arr, dtype=np.float32).reshape(-1, 6)
        # Rays of an image (H, W, 6) are traced in packets of 8 x 8 neighbours.
        width = lead[-1] if len(lead) >= 2 else len(flat)
        out = self._build().cast_rays(flat, width, threads)
        return {k: v.reshape(lead + v.shape[1:]) for k, v in out.items()}

    def shade(
        self,
        positions: Any,
        normals: Any,
        material: str,
        *,
        back: bool = False,
        precision: str = "f32",
    ) -> Dict[str, np.ndarray]:
        """``raylit shade`` at each point (world space, (P, 3)): ``color`` (P, 4), ``emission``,
        ``ambient``, ``diffuse``, ``specular`` (P, 3), exactly the CLI's values; a point the
        query refuses (zero normal, at the eye of a local viewer) is NaN, its index in
        ``invalid`` (int64)."""
        p = _rows("positions", positions, 3, np.float64)
        n = _rows("normals", normals, 3, np.float64)
        return self._build().shade(p, n, material, back, precision)


def _jsonable(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, os.PathLike):
        return os.fspath(x)
    raise TypeError(f"{type(x).__name__} is not a scene-file value")


def set_pool_limit(limit: int) -> int:
    """Keeps at most ``limit`` bytes (default 1 GiB) of the memory of output arrays that
    NumPy has freed, for later ``render``, ``render_batch`` and ``cast_rays`` calls of the
    same sizes to fill again instead of asking the system for fresh pages; 0 keeps none
    (and frees what is kept). Returns the limit before."""
    return _raylit.set_pool_limit(int(limit))


def pool_bytes() -> int:
    """Bytes of freed output arrays kept for reuse now (``set_pool_limit``)."""
    return _raylit.pool_bytes()


def to_srgb8(color: Any, tonemap: str = "clamp", exposure: float = 0.0) -> np.ndarray:
    """Linear RGBA (..., 4) as 8-bit sRGB RGBA, exactly as the PNG: exposure in stops,
    then ``tonemap`` ("clamp", "reinhard", "aces"), alpha clamped and rounded."""
    c = np.ascontiguousarray(color, dtype=np.float32)
    return _raylit.to_srgb8(c, tonemap, exposure)


def write(
    out: Mapping[str, np.ndarray], path: PathLike, *, tonemap: str = "clamp", exposure: float = 0.0
) -> None:
    """Writes a render's dict (``color`` needed) as ``.exr`` (with ``depth``, ``normal`` and
    the four components when present) or ``.png``, atomically, as the CLI does."""
    if "color" not in out:
        raise SceneError("write: the render has no 'color' (render with outputs=('color', ...))")
    f32 = lambda k: None if k not in out else np.ascontiguousarray(out[k], dtype=np.float32)  # noqa: E731
    keys = ("emission", "ambient", "diffuse", "specular")
    components = [f32(k) for k in keys] if all(k in out for k in keys) else None
    _raylit.write(
        os.fspath(path), f32("color"), f32("depth"), f32("normal"), components, tonemap, exposure
    )
