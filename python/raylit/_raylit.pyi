"""The native module of raylit (PyO3). Users call it through ``raylit``."""

from os import PathLike
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

#: The id of a miss in ``cast_rays``: ``2**32 - 1`` (Open3D's ``INVALID_ID``).
INVALID_ID: int

class SceneError(ValueError):
    """A scene, mesh, camera or array raylit refuses; the message names the file or
    argument and the key, line or row (the CLI's message for scene files)."""

class Camera:
    """A camera and the image size (pixels) it renders."""

    @staticmethod
    def look_at(
        position: Sequence[float],
        look_at: Sequence[float],
        up: Sequence[float] = (0.0, 1.0, 0.0),
        fov: float = 45.0,
        width: int = 640,
        height: int = 480,
    ) -> "Camera":
        """A perspective camera at ``position`` looking at ``look_at`` (world units), ``fov``
        the vertical field of view in degrees (0 < fov < 180): the scene file's
        ``[camera]``, validated with its messages."""
    @staticmethod
    def orthographic(
        position: Sequence[float],
        look_at: Sequence[float],
        up: Sequence[float] = (0.0, 1.0, 0.0),
        view_height: float = 2.0,
        width: int = 640,
        height: int = 480,
    ) -> "Camera":
        """Parallel rays along ``look_at - position``; the view is ``view_height`` world
        units tall (the ``[camera]`` key ``height``)."""
    @staticmethod
    def from_intrinsics(
        k: Union[npt.ArrayLike, Sequence[Sequence[float]]],
        width: int,
        height: int,
        pose: Union[npt.ArrayLike, Sequence[Sequence[float]]],
        convention: str = "opencv",
    ) -> "Camera":
        """A pinhole camera: ``k`` the 3x3 ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` in
        pixels (no skew; cx, cy non-zero), ``pose`` the 4x4 rigid camera-to-world matrix.
        ``convention="opencv"``: camera x right, y down, z forward; ``"opengl"``: x right,
        y up, looking along -z (pyrender's). Pixel (i, j) (row 0 at the top) sees along
        ``K^-1 [i + 0.5, j + 0.5, 1]`` (y and z negated for OpenGL), as Open3D's
        ``create_rays_pinhole``."""
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def position(self) -> List[float]:
        """The eye, world space."""
    @property
    def forward(self) -> List[float]:
        """The unit view direction (the optical axis), world space."""
    @property
    def is_orthographic(self) -> bool: ...
    def ray(self, x: float, y: float) -> Tuple[List[float], List[float]]:
        """Origin and unit direction (world space, float64) of the ray through image
        position (x, y) in pixels; a pixel's centre is (i + 0.5, j + 0.5)."""

class NativeScene:
    def __init__(
        self,
        doc: str,
        path: Union[str, PathLike],
        overrides: List[Tuple[str, str]],
        parts: List[tuple],
        original: Optional[str] = None,
    ) -> None: ...
    geometry_count: int
    part_ids: List[int]
    warnings: List[str]
    image: Tuple[int, int, int]
    counts: Tuple[int, int]
    def camera(self) -> Camera: ...
    def render(
        self,
        camera: Optional[Camera],
        outputs: List[str],
        samples: Optional[int] = None,
        mode: Optional[str] = None,
        threads: Optional[int] = None,
        precision: str = "f32",
    ) -> Dict[str, np.ndarray]: ...
    def render_batch(
        self,
        cameras: List[Camera],
        outputs: List[str],
        samples: Optional[int] = None,
        mode: Optional[str] = None,
        threads: Optional[int] = None,
        precision: str = "f32",
    ) -> Dict[str, np.ndarray]: ...
    def cast_rays(
        self, rays: np.ndarray, width: int, threads: Optional[int] = None
    ) -> Dict[str, np.ndarray]: ...
    def shade(
        self,
        positions: np.ndarray,
        normals: np.ndarray,
        material: str,
        back: bool = False,
        precision: str = "f32",
    ) -> Dict[str, np.ndarray]: ...

def check_mesh(
    vertices: np.ndarray,
    faces: np.ndarray,
    normals: Optional[np.ndarray] = None,
    uvs: Optional[np.ndarray] = None,
    colors: Optional[np.ndarray] = None,
    transform: Optional[List[List[float]]] = None,
) -> None: ...
def set_pool_limit(limit: int) -> int: ...
def pool_bytes() -> int: ...
def to_srgb8(color: np.ndarray, tonemap: str = "clamp", exposure: float = 0.0) -> np.ndarray: ...
def write(
    path: str,
    color: np.ndarray,
    depth: Optional[np.ndarray] = None,
    normal: Optional[np.ndarray] = None,
    components: Optional[List[np.ndarray]] = None,
    tonemap: str = "clamp",
    exposure: float = 0.0,
) -> None: ...
def read_document(path: Union[str, PathLike]) -> Tuple[str, str]: ...

class Manifest:
    """A `raylit dataset` manifest, parsed and checked once."""

    def __init__(self, path: Union[str, PathLike]) -> None: ...
    def ids(self) -> List[str]: ...
    def __len__(self) -> int: ...
    def render_item(
        self,
        index: int,
        out_dir: Union[str, PathLike],
        *,
        views_per_item: int = 8,
        width: int = 512,
        height: int = 512,
        timeout: Optional[float] = None,
        threads: Optional[int] = None,
        shard: str = "0/1",
    ) -> Dict[str, Any]: ...
