"""Type stubs of `iep_geom`, the Python binding of iep-geom (checked against the built module
by `stubtest` in `scripts/test.sh`). Defaults written `...` are iep-geom's constants, exported
as DEFAULT_PATCH_SIZE (k), DEFAULT_LAMBDA (lam), DEFAULT_DISTORTION_SAMPLES (samples) and
2 GiB (budget_bytes)."""

from os import PathLike
from typing import Final, Literal, TypedDict, final

import numpy as np
import scipy.sparse
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "Arap",
    "DEFAULT_DISTORTION_SAMPLES",
    "DEFAULT_LAMBDA",
    "DEFAULT_PATCH_SIZE",
    "DEFAULT_SEEDS",
    "GeodesicGraph",
    "GltfScene",
    "MAX_SMOOTHING_ITERATIONS",
    "MappedTransfer",
    "PathTrees",
    "REFINE_ITERATIONS",
    "REFINE_LINK_PARTS",
    "REFINE_POSITION_WEIGHT",
    "Registration",
    "all_pairs_geodesics",
    "correspondence_transfer",
    "cotan_laplacian",
    "dijkstra",
    "disentanglement_error",
    "distortion_ranking",
    "distortion_ranking_pair",
    "edge_length_error",
    "edges",
    "frame_rotation",
    "geodesic_distortion",
    "keep_freed_memory",
    "load_mesh",
    "load_points",
    "mass_matrix",
    "nearest_pose",
    "patch",
    "patch_geodesics",
    "path_incidence",
    "pmd",
    "route",
    "save_mesh",
    "smooth",
    "smoothing_group",
    "surface_area",
    "area_scale",
    "top_n",
    "uniform_laplacian",
    "unit_factor",
    "validate",
]

_Connectivity = Literal["edges", "edges+opposite"]
_F32 = NDArray[np.float32]
_F64 = NDArray[np.float64]
_I64 = NDArray[np.int64]

DEFAULT_SEEDS: Final[int]
DEFAULT_PATCH_SIZE: Final[int]
DEFAULT_LAMBDA: Final[float]
MAX_SMOOTHING_ITERATIONS: Final[int]
DEFAULT_DISTORTION_SAMPLES: Final[int]
REFINE_ITERATIONS: Final[int]
REFINE_LINK_PARTS: Final[bool]
REFINE_POSITION_WEIGHT: Final[float]

class _Validation(TypedDict):
    degenerate_faces: _I64
    unreferenced_vertices: _I64
    non_manifold_edges: _I64
    boundary_edges: int
    components: int
    closed_manifold: bool

def load_mesh(path: str | PathLike[str]) -> tuple[_F32, _I64]: ...
def load_points(path: str | PathLike[str]) -> _F32: ...
def save_mesh(path: str | PathLike[str], v: ArrayLike, f: ArrayLike) -> None: ...
def validate(v: ArrayLike, f: ArrayLike) -> _Validation: ...
def uniform_laplacian(v: ArrayLike, f: ArrayLike) -> scipy.sparse.csr_matrix: ...
def cotan_laplacian(v: ArrayLike, f: ArrayLike) -> scipy.sparse.csr_matrix: ...
def mass_matrix(v: ArrayLike, f: ArrayLike) -> scipy.sparse.csr_matrix: ...
def smooth(v: ArrayLike, f: ArrayLike, iterations: int, lam: float = ...) -> _F32: ...
def smoothing_group(v: ArrayLike, f: ArrayLike, count: int, seed: int) -> tuple[_I64, _F32]: ...
def distortion_ranking(v: ArrayLike, f: ArrayLike) -> _F64: ...
def distortion_ranking_pair(va: ArrayLike, vb: ArrayLike, f: ArrayLike) -> _F64: ...
def top_n(scores: ArrayLike, n: int) -> _I64: ...
def keep_freed_memory() -> None: ...
def edges(f: ArrayLike, connectivity: _Connectivity = "edges") -> _I64: ...
def dijkstra(
    v: ArrayLike, f: ArrayLike, source: int, connectivity: _Connectivity = "edges"
) -> _F32: ...
def patch(
    v: ArrayLike, f: ArrayLike, seed: int, k: int = ..., connectivity: _Connectivity = "edges"
) -> _I64: ...
def patch_geodesics(
    v: ArrayLike,
    f: ArrayLike,
    seeds: ArrayLike,
    k: int = ...,
    connectivity: _Connectivity = "edges",
) -> list[tuple[_I64, _F32]]: ...
def all_pairs_geodesics(
    v: ArrayLike,
    f: ArrayLike,
    connectivity: _Connectivity = "edges",
    budget_bytes: int = ...,
) -> _F32: ...
def path_incidence(
    v: ArrayLike, f: ArrayLike, patch_indices: ArrayLike, connectivity: _Connectivity = "edges"
) -> scipy.sparse.csr_matrix: ...
def geodesic_distortion(
    va: ArrayLike, vb: ArrayLike, f: ArrayLike, samples: int = ..., seed: int = 0
) -> float: ...
def pmd(a: ArrayLike, b: ArrayLike) -> float: ...
def disentanglement_error(a: ArrayLike, b: ArrayLike) -> float: ...
def edge_length_error(a: ArrayLike, b: ArrayLike, f: ArrayLike) -> float: ...
def surface_area(v: ArrayLike, f: ArrayLike) -> float: ...
def area_scale(p: ArrayLike, fp: ArrayLike | None, area: float) -> float: ...
def route(
    method: str, p: ArrayLike, fp: ArrayLike | None, s: ArrayLike, fs: ArrayLike
) -> Literal["geometric", "model"]: ...
def frame_rotation(
    p: ArrayLike,
    f: ArrayLike | None = None,
    up: str | None = None,
    front: str | None = None,
) -> _F64: ...
def unit_factor(p: ArrayLike, reference: float) -> float: ...
def nearest_pose(
    frames: list[ArrayLike],
    f: ArrayLike,
    s: ArrayLike,
    fs: ArrayLike,
    up: str | None = None,
    front: str | None = None,
) -> int: ...
def correspondence_transfer(
    p: ArrayLike,
    s: ArrayLike,
    f: ArrayLike,
    iterations: int = 1,
    position_weight: float = 1e-05,
    link_parts: bool = False,
) -> _F32: ...

@final
class GeodesicGraph:
    def __new__(
        cls, v: ArrayLike, f: ArrayLike, connectivity: _Connectivity = "edges"
    ) -> GeodesicGraph: ...
    @property
    def vertex_count(self) -> int: ...
    @property
    def link_count(self) -> int: ...
    def distortion_ranking(self, v: ArrayLike | None = None) -> _F64: ...
    def distortion_ranking_pair(self, va: ArrayLike, vb: ArrayLike) -> _F64: ...
    def dijkstra(self, source: int) -> _F32: ...
    def patch(self, seed: int, k: int = ...) -> _I64: ...
    def patch_geodesics(self, seeds: ArrayLike, k: int = ...) -> list[tuple[_I64, _F32]]: ...
    def patch_geodesics_batch(
        self, v: ArrayLike, seeds: ArrayLike, k: int = ...
    ) -> tuple[_I64, _F32]: ...
    def path_trees(self, v: ArrayLike, seeds: ArrayLike, k: int = ...) -> PathTrees: ...
    def all_pairs(self, budget_bytes: int = ...) -> _F32: ...
    def path_incidence(self, patch_indices: ArrayLike) -> scipy.sparse.csr_matrix: ...

@final
class PathTrees:
    @property
    def pair_count(self) -> int: ...
    @property
    def mesh_pair_offsets(self) -> _I64: ...
    @property
    def links(self) -> _I64: ...
    @property
    def targets(self) -> _F32: ...
    def path_lengths(self, link_lengths: ArrayLike) -> _F32: ...
    def backward(self, grad: ArrayLike) -> _F32: ...
    def relative_error(self, paths: ArrayLike) -> _F32: ...
    def relative_error_backward(self, paths: ArrayLike, grad: ArrayLike) -> _F32: ...

@final
class Arap:
    def __new__(
        cls,
        v: ArrayLike,
        f: ArrayLike,
        hard: ArrayLike | None = None,
        soft: ArrayLike | None = None,
        soft_weights: float | ArrayLike | None = None,
    ) -> Arap: ...
    @property
    def mean_diagonal(self) -> float: ...
    def rotations(self, x: ArrayLike) -> _F64: ...
    def solve(self, rotations: ArrayLike, targets: ArrayLike) -> _F32: ...
    def deform(self, initial: ArrayLike, targets: ArrayLike, iterations: int = 1) -> _F32: ...

@final
class MappedTransfer:
    def __new__(
        cls,
        a: ArrayLike,
        fa: ArrayLike,
        s: ArrayLike,
        fs: ArrayLike,
        x: ArrayLike,
        position_weight: float = 1e-3,
    ) -> MappedTransfer: ...
    def transfer(self, frame: ArrayLike) -> _F32: ...

@final
class GltfScene:
    def __new__(cls, path: str | PathLike[str]) -> GltfScene: ...
    def rest(self) -> tuple[_F32, _I64]: ...
    @property
    def clips(self) -> list[str]: ...
    def posed(self, clip: int, t: float) -> _F32: ...
    def motion(self, name: str | None = None, fps: float | None = None) -> tuple[_F32, float]: ...

@final
class Registration:
    def __new__(
        cls,
        s: ArrayLike,
        f: ArrayLike,
        rounds: int | None = None,
        iterations: int | None = None,
        weights: list[float] | None = None,
        min_normal_cos: float | None = None,
        outlier: float | None = None,
        reverse: bool | None = None,
        match_area: bool | None = None,
    ) -> Registration: ...
    def fit(self, x: ArrayLike, p: ArrayLike, fp: ArrayLike | None = None) -> _F32: ...
