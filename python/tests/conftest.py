"""Shared inputs of the posecompass tests: a pose CSV and a tiny splat made here,
the CLI binary (POSECOMPASS_CLI) and the shared data folder (skipped when absent)."""

import math
import os
import pathlib
import subprocess

import numpy as np
import pytest

import posecompass as pc

SHARED_DATA = pathlib.Path(os.environ.get("POSECOMPASS_SHARED_DATA", "/work/shared/data"))


def write_train_csv(path: pathlib.Path, frames: int = 40) -> None:
    """Cameras on an arc 3 m in front of the tiny splat, turning about y."""
    lines = ["name,tx,ty,tz,qw,qx,qy,qz"]
    for i in range(frames):
        t = i / (frames - 1) - 0.5
        angle = -0.3 * t
        lines.append(
            f"frame-{i:03d}.png,{1.2 * t!r},{0.05 * math.sin(7 * t)!r},{0.1 * t * t!r},"
            f"{math.cos(angle / 2)!r},0,{math.sin(angle / 2)!r},0"
        )
    path.write_text("\n".join(lines) + "\n")


def tiny_splat(count: int = 300, seed: int = 3) -> pc.Splat:
    """Coloured Gaussians on a slab about 3 m down the camera z axis."""
    rng = np.random.default_rng(seed)
    positions = np.stack(
        [rng.uniform(-1.5, 1.5, count), rng.uniform(-1.0, 1.0, count), rng.uniform(2.5, 3.5, count)],
        axis=1,
    )
    log_scales = np.log(rng.uniform(0.05, 0.2, (count, 3)))
    rotations = rng.normal(size=(count, 4))
    opacity_logits = rng.uniform(-1.0, 3.0, count)
    sh = np.zeros((count, 3, 4))
    sh[:, :, 0] = rng.uniform(-1.5, 1.5, (count, 3))
    sh[:, :, 1:] = rng.normal(scale=0.1, size=(count, 3, 3))
    return pc.Splat.from_arrays(positions, log_scales, rotations, opacity_logits, sh)


TINY_CAMERA = {"width": 64, "height": 48, "fx": 60.0, "fy": 60.0, "cx": 32.0, "cy": 24.0}


@pytest.fixture
def train_csv(tmp_path):
    path = tmp_path / "train.csv"
    write_train_csv(path)
    return path


@pytest.fixture
def splat_file(tmp_path):
    path = tmp_path / "tiny.ply"
    pc.write_splat(path, tiny_splat())
    return path


@pytest.fixture
def camera_json(tmp_path):
    path = tmp_path / "camera.json"
    path.write_text(
        '{"width": 64, "height": 48, "fx": 60.0, "fy": 60.0, "cx": 32.0, "cy": 24.0}\n'
    )
    return path


@pytest.fixture
def cli():
    """Runs the posecompass CLI; skips when POSECOMPASS_CLI is not set."""
    binary = os.environ.get("POSECOMPASS_CLI")
    if not binary or not os.path.exists(binary):
        pytest.skip("POSECOMPASS_CLI is not set to the posecompass binary")

    def run(*args):
        env = dict(os.environ, POSECOMPASS_NO_PROGRESS="1")
        result = subprocess.run([binary, *map(str, args)], capture_output=True, text=True, env=env)
        assert result.returncode == 0, result.stderr
        return result

    return run


@pytest.fixture
def shared_guitar():
    folder = SHARED_DATA / "splats"
    if not (folder / "guitar_inria_15k.ply").exists():
        pytest.skip(f"shared data absent: {folder}/guitar_inria_15k.ply")
    return folder
