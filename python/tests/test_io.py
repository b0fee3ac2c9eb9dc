"""Datasets, splats, cameras and errors through the Python module."""

import numpy as np
import pytest

import posecompass as pc
from conftest import tiny_splat


def test_read_dataset_csv(train_csv):
    dataset = pc.read_dataset(train_csv)
    assert dataset.format == "csv"
    assert len(dataset) == 40
    assert dataset.names[0] == "frame-000.png"
    assert dataset.poses.shape == (40, 4, 4) and dataset.poses.dtype == np.float64
    assert dataset.pose_vectors.shape == (40, 7)
    assert dataset.intrinsics is None
    np.testing.assert_allclose(dataset.poses[:, 3], np.tile([0, 0, 0, 1.0], (40, 1)))
    # Rows of the file, as the reader parsed them.
    first = train_csv.read_text().splitlines()[1].split(",")
    np.testing.assert_array_equal(dataset.pose_vectors[0, :3], [float(v) for v in first[1:4]])
    # Matrices and vectors are the same poses.
    np.testing.assert_allclose(pc.pose_matrices(dataset.pose_vectors), dataset.poses, atol=1e-15)


def test_input_error_carries_the_message(tmp_path):
    assert issubclass(pc.InputError, ValueError)
    bad = tmp_path / "bad.csv"
    bad.write_text("name,tx,ty,tz,qw,qx,qy,qz\na,0,0,0,2,0,0,0\n")
    with pytest.raises(pc.InputError, match=r"bad.csv:2"):
        pc.read_dataset(bad)
    with pytest.raises(pc.InputError, match="missing.ply"):
        pc.read_splat(tmp_path / "missing.ply")
    poses = np.tile(np.eye(4), (3, 1, 1))
    poses[1, 0, 0] = np.nan
    with pytest.raises(pc.InputError, match=r"train_poses\[1\]"):
        pc.candidates(poses, per_pose=2)
    # Large arrays are converted in parallel: the message still names the
    # first bad row, for matrices and for [N, 7] vectors.
    many = np.tile(np.eye(4), (10000, 1, 1))
    many[9000, 1, 1] = np.inf
    many[7000, 0, 0] = np.nan
    with pytest.raises(pc.InputError, match=r"candidate_poses\[7000\]"):
        pc.score(poses[[0, 2]], many, difficulty=np.ones(2))
    vectors = np.zeros((10000, 7))
    vectors[:, 3] = 1.0
    vectors[8000, 3:] = 0.0  # no rotation
    vectors[6000, 0] = np.nan
    with pytest.raises(pc.InputError, match=r"candidate_poses\[6000\]"):
        pc.score(poses[[0, 2]], vectors, difficulty=np.ones(2))


def test_splat_round_trip(tmp_path):
    splat = tiny_splat(count=20)
    assert splat.count == 20 and splat.sh_degree == 1
    pc.write_splat(tmp_path / "s.ply", splat)
    back = pc.read_splat(tmp_path / "s.ply")
    assert back.count == 20 and back.sh_degree == 1
    np.testing.assert_array_equal(back.positions, splat.positions)
    np.testing.assert_array_equal(back.sh, splat.sh)
    with pytest.raises(pc.InputError, match="sh"):
        pc.Splat.from_arrays(np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 4)), np.zeros(2),
                             np.zeros((2, 3, 5)))


def test_camera(camera_json):
    camera = pc.read_camera(camera_json)
    assert (camera.width, camera.height, camera.fx) == (64, 48, 60.0)
    assert camera.scaled_to_width(32).height == 24
    with pytest.raises(pc.InputError):
        pc.Camera(0, 1, 1, 1, 10, 10)


def test_evaluate_matches_definitions():
    gt = np.tile(np.eye(4), (4, 1, 1))
    predicted = gt.copy()
    predicted[:, 0, 3] = [0.01, 0.03, 0.2, 1.0]  # metres
    result = pc.evaluate(gt, predicted)
    assert result["count"] == 4
    assert result["median_translation_cm"] == pytest.approx(11.5)
    assert result["recall"]["5cm_5deg"] == 0.5
    np.testing.assert_allclose(result["translation_cm"], [1, 3, 20, 100])
