"""posecompass.torch: the Dataset renders as render() does, in spawned DataLoader
workers too, and reads render folders written by `posecompass render`."""

import numpy as np
import pytest

import posecompass as pc
from conftest import TINY_CAMERA, tiny_splat

torch = pytest.importorskip("torch")
from posecompass.torch import PoseCompassViews  # noqa: E402


def test_views_equal_render(train_csv):
    train = pc.read_dataset(train_csv)
    splat = tiny_splat()
    views = PoseCompassViews(train.poses[:6], splat, TINY_CAMERA)
    assert len(views) == 6
    image, pose = views[3]
    assert image.shape == (3, 48, 64) and image.dtype == torch.float32
    assert pose.shape == (4, 4) and pose.dtype == torch.float32
    expected = next(iter(pc.render(splat, train.poses[3:4], TINY_CAMERA)))["rgb"][0]
    np.testing.assert_array_equal(image.permute(1, 2, 0).numpy(), expected)
    np.testing.assert_allclose(pose.numpy(), train.poses[3].astype(np.float32))
    with pytest.raises(IndexError):
        views[6]


def test_spawned_workers(train_csv, splat_file):
    train = pc.read_dataset(train_csv)
    splat = pc.read_splat(splat_file)
    # Start this process's renderer first: forked workers could deadlock, spawned ones may not.
    next(iter(pc.render(splat, train.poses[:1], TINY_CAMERA)))
    for source in (str(splat_file), splat):
        views = PoseCompassViews(train.poses[:8], source, TINY_CAMERA)
        loader = torch.utils.data.DataLoader(views, batch_size=4, num_workers=2,
                                             multiprocessing_context="spawn")
        images = torch.cat([images for images, _ in loader])
        assert images.shape == (8, 3, 48, 64)
        direct = torch.stack([views[i][0] for i in range(8)])
        assert torch.equal(images, direct)


def test_render_folder(tmp_path, cli, train_csv, splat_file, camera_json):
    cli("render", "--splat", splat_file, "--poses", train_csv, "--camera", camera_json,
        "--out", tmp_path / "renders")
    views = PoseCompassViews(render_folder=tmp_path / "renders")
    assert len(views) == 40
    image, pose = views[5]
    rendered, _ = PoseCompassViews(pc.read_dataset(train_csv).poses, splat_file, camera_json)[5]
    # PNG: 8-bit quantised and clamped.
    expected = torch.round(rendered.clamp(0, 1) * 255) / 255
    assert torch.allclose(image, expected, atol=1e-6)
    np.testing.assert_allclose(pose.numpy(), pc.read_dataset(train_csv).poses[5], atol=1e-6)
