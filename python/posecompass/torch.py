"""A ``torch.utils.data.Dataset`` of PoseCompass views for training loops.

``PoseCompassViews`` yields ``(image, pose)``: ``image`` a float32 tensor
``[3, H, W]`` (linear RGB, not clamped, as the renderer writes it; PNGs of a
render folder read in [0, 1]) and ``pose`` a float32 ``[4, 4]`` world_from_cam.
It either renders each view on demand from a splat or reads a render folder
written by ``posecompass render`` (``poses.csv`` with an ``image`` column).

DataLoader workers: use ``num_workers=0`` or the ``'spawn'`` start method
(``DataLoader(..., num_workers=2, multiprocessing_context="spawn")``). Each
worker then builds its own renderer on its first item. Forking a process after
the renderer's thread pool (TBB) has started can deadlock the child, and Linux's
default start method is fork.
"""

from __future__ import annotations

import os
from typing import Optional, Sequence, Tuple, Union

import numpy as np
import torch
import torch.utils.data

from . import _core

__all__ = ["PoseCompassViews"]


class PoseCompassViews(torch.utils.data.Dataset):
    """Views over a selection of poses: rendered on demand, or read from a render folder.

    Args:
        poses: [N, 4, 4] or [N, 7] world_from_cam poses to render (with ``splat``).
        splat: a path to a .ply/.splat/.spz, or a ``posecompass.Splat``.
        camera: a ``posecompass.Camera``, a dict or a camera.json path.
        width, height: resize the camera as ``render(width=..., height=...)``.
        threads: renderer threads per process (default 1: one per DataLoader worker).
        render_folder: instead of rendering, read the images of this folder
            (written by ``posecompass render``); ``poses`` and ``splat`` are then unused.
    """

    def __init__(
        self,
        poses=None,
        splat: Union[str, os.PathLike, "_core.Splat", None] = None,
        camera=None,
        *,
        width: Optional[int] = None,
        height: Optional[int] = None,
        threads: int = 1,
        background: Sequence[float] = (0.0, 0.0, 0.0),
        render_folder: Union[str, os.PathLike, None] = None,
    ) -> None:
        self._renderer = None
        self._splat_object = None
        if render_folder is not None:
            folder = _core.read_dataset(os.fspath(render_folder))
            self._images = list(folder.image_paths)
            self._poses = np.asarray(folder.poses, dtype=np.float64)
            self._splat_source = None
            return
        if poses is None or splat is None or camera is None:
            raise _core.InputError("PoseCompassViews: give poses, splat and camera, or render_folder")
        self._images = None
        self._poses = _as_matrices(poses)
        if isinstance(splat, _core.Splat):
            # Pickled for spawned workers as its arrays; rebuilt there.
            self._splat_source = (
                splat.positions, splat.log_scales, splat.rotations, splat.opacity_logits, splat.sh,
            )
            self._splat_object = splat
        else:
            self._splat_source = os.fspath(splat)
        self._camera = camera if not isinstance(camera, _core.Camera) else _camera_dict(camera)
        self._options = dict(width=width, height=height, threads=threads, background=tuple(background))

    def __len__(self) -> int:
        return int(self._poses.shape[0])

    def __getitem__(self, index: int) -> Tuple[torch.Tensor, torch.Tensor]:
        if index < 0:
            index += len(self)
        if not 0 <= index < len(self):
            raise IndexError(f"PoseCompassViews: index {index} out of range [0, {len(self)})")
        pose = torch.from_numpy(self._poses[index].astype(np.float32))
        if self._images is not None:
            rgb = _core.read_image(self._images[index])
        else:
            rgb = self._renderer_here().render(self._poses[index : index + 1])["rgb"][0]
        image = torch.from_numpy(np.ascontiguousarray(rgb.transpose(2, 0, 1)))
        return image, pose

    def _renderer_here(self) -> "_core.Renderer":
        # Built lazily, so each DataLoader worker owns its renderer and thread pool.
        if self._renderer is None:
            if self._splat_object is None:
                if isinstance(self._splat_source, str):
                    self._splat_object = _core.read_splat(self._splat_source)
                else:
                    self._splat_object = _core.Splat.from_arrays(*self._splat_source)
            self._renderer = _core.Renderer(self._splat_object, self._camera, **self._options)
        return self._renderer

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None  # not picklable; rebuilt in the worker
        state["_splat_object"] = None
        return state


def _as_matrices(poses) -> np.ndarray:
    array = np.asarray(poses, dtype=np.float64)
    if array.ndim == 2 and array.shape[1] == 7:
        # Through the library, which checks the quaternions.
        return np.asarray(_core.pose_matrices(array))
    if array.ndim != 3 or array.shape[1:] != (4, 4):
        raise _core.InputError("PoseCompassViews: poses must have shape [N, 4, 4] or [N, 7]")
    return np.ascontiguousarray(array)


def _camera_dict(camera: "_core.Camera") -> dict:
    return dict(fx=camera.fx, fy=camera.fy, cx=camera.cx, cy=camera.cy,
                width=camera.width, height=camera.height)
