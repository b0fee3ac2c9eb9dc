"""Type stubs of posecompass._core (the pybind11 extension)."""

import os
from typing import Dict, Iterator, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

PathLike = Union[str, os.PathLike]
# [N, 4, 4] world_from_cam matrices or [N, 7] rows tx, ty, tz, qw, qx, qy, qz.
Poses = npt.ArrayLike
CameraLike = Union["Camera", Mapping[str, float], PathLike]
ScoreDict = Dict[str, object]

class InputError(ValueError):
    """Bad input (a file, an argument, a value); the message names what and where."""

class Camera:
    """Pinhole intrinsics in pixels (pixel centres at +0.5)."""
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    def __init__(self, fx: float, fy: float, cx: float, cy: float, width: int, height: int) -> None: ...
    def scaled_to_width(self, width: int) -> "Camera": ...

class Dataset:
    """One split of a localization dataset."""
    root: str
    format: str
    split: str
    names: List[str]
    image_paths: List[str]
    intrinsics: Optional[Camera]
    poses: npt.NDArray[np.float64]  # [N, 4, 4]
    pose_vectors: npt.NDArray[np.float64]  # [N, 7]
    def __len__(self) -> int: ...

class Splat:
    """A 3D Gaussian Splatting scene in raw graphdeco-inria terms."""
    count: int
    sh_degree: int
    positions: npt.NDArray[np.float32]  # [N, 3]
    log_scales: npt.NDArray[np.float32]  # [N, 3]
    rotations: npt.NDArray[np.float32]  # [N, 4] w x y z
    opacity_logits: npt.NDArray[np.float32]  # [N]
    sh: npt.NDArray[np.float32]  # [N, 3, K]
    @staticmethod
    def from_arrays(positions: npt.ArrayLike, log_scales: npt.ArrayLike, rotations: npt.ArrayLike,
                    opacity_logits: npt.ArrayLike, sh: npt.ArrayLike) -> "Splat": ...
    def __len__(self) -> int: ...

class Renderer:
    """A splat, a camera and a CPU renderer that keeps its buffers between calls."""
    camera: Camera
    def __init__(self, splat: Splat, camera: CameraLike, *, threads: int = 0,
                 width: Optional[int] = None, height: Optional[int] = None,
                 background: Tuple[float, float, float] = (0.0, 0.0, 0.0),
                 splat_from_world: Optional[PathLike] = None) -> None: ...
    def render(self, poses: Poses) -> Dict[str, npt.NDArray[np.float32]]: ...

class RenderIterator(Iterator[Dict[str, object]]):
    """Batches of render(): rgb [B,H,W,3], alpha [B,H,W], depth [B,H,W], index (a slice)."""
    def __iter__(self) -> "RenderIterator": ...
    def __next__(self) -> Dict[str, object]: ...
    def __len__(self) -> int: ...

def read_camera(path: PathLike) -> Camera:
    """A camera.json or the intrinsics of a dataset."""
def read_dataset(path: PathLike, format: str = "auto", split: str = "train") -> Dataset:
    """A split of a 7-Scenes, Cambridge, COLMAP, NeRF or pose CSV dataset."""
def read_splat(path: PathLike, drop_invalid: bool = False) -> Splat:
    """A .ply, .splat or .spz scene."""
def write_splat(path: PathLike, splat: Splat) -> None:
    """The graphdeco-inria binary PLY layout."""
def write_poses(path: PathLike, poses: Poses, names: Sequence[str],
                columns: Mapping[str, Sequence[str]] = ...) -> None:
    """A pose CSV written by the library (shortest round-trip decimals, qw >= 0)."""
def pose_matrices(poses: Poses) -> npt.NDArray[np.float64]:
    """Checked [N, 4, 4] world_from_cam matrices."""
def pose_vectors(poses: Poses) -> npt.NDArray[np.float64]:
    """[N, 7] tx, ty, tz, qw, qx, qy, qz rows (qw >= 0)."""
def read_image(path: PathLike) -> npt.NDArray[np.float32]:
    """A PNG or JPEG as [H, W, C] in [0, 1]."""
def read_npy(path: PathLike) -> npt.NDArray[np.float32]:
    """A float32 .npy image."""
def candidates(train_poses: Poses, *, pool_size: int = 10000, per_pose: Optional[int] = None,
               preset: str = "indoor", seed: int = 0, max_translation: Optional[float] = None,
               max_rotation_deg: Optional[float] = None, box_margin: Optional[float] = None,
               vectors: bool = False) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """The candidate pool (poses, source training index)."""
def score(train_poses: Poses, candidate_poses: Poses, *,
          difficulty: Optional[npt.ArrayLike] = None, predictions: Optional[Poses] = None,
          splat: Optional[Splat] = None, camera: Optional[CameraLike] = None, knn: int = 32,
          lambda_: float = 1.0, diff_bandwidth: Optional[float] = None,
          sources: Optional[Sequence[int]] = None, names: Optional[Sequence[str]] = None,
          train_names: Optional[Sequence[str]] = None,
          splat_from_world: Optional[PathLike] = None, scoring_width: int = 160,
          threads: int = 0) -> ScoreDict:
    """f_diff, f_nov, f_gs, their quantiles and V of every candidate."""
def select(scores: ScoreDict, k: int, *, strategy: str = "posecompass", seed: int = 0,
           alpha: float = 1.5, beta: float = 1.0, gamma: float = 2.0, max_per_source: int = 0,
           return_table: bool = False
           ) -> Union[npt.NDArray[np.int64], Tuple[npt.NDArray[np.int64], ScoreDict]]:
    """Row indices of the K chosen candidates, best first (and the rows, with return_table)."""
def evaluate(gt_poses: Poses, predicted_poses: Poses, *, gt_names: Optional[Sequence[str]] = None,
             predicted_names: Optional[Sequence[str]] = None,
             allow_missing: bool = False) -> Dict[str, object]:
    """Median/mean translation (cm) and rotation (deg) errors and recalls."""
def write_scores(path: PathLike, scores: ScoreDict) -> None:
    """scores.csv (selected.csv with a rank column) written by the library."""
def render(splat: Splat, poses: Poses, camera: CameraLike, *, threads: int = 0, batch: int = 16,
           width: Optional[int] = None, height: Optional[int] = None,
           background: Tuple[float, float, float] = (0.0, 0.0, 0.0),
           max_batch_bytes: int = 2 << 30,
           splat_from_world: Optional[PathLike] = None) -> RenderIterator:
    """Batches of CPU renders, GIL released while rendering."""
