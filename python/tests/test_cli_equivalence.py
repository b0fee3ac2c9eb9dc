"""The module gives the CLI's results on the same inputs: candidates, score (with
predictions, with errors, with f_gs), select, render --npy and eval, compared
as the bytes the library's writers produce."""

import json

import numpy as np
import pytest

import posecompass as pc
from conftest import TINY_CAMERA


def predictions_for(train):
    """Zero-shot 'predictions': the training poses shifted by a smooth error."""
    vectors = train.pose_vectors.copy()
    n = len(train)
    vectors[:, 0] += 0.05 * np.sin(np.arange(n))
    vectors[:, 2] += 0.02 * np.cos(0.5 * np.arange(n))
    return pc.pose_vectors(vectors)


@pytest.fixture
def pipeline(tmp_path, train_csv, cli):
    """Runs candidates on both sides; returns the training set and the CLI's pool."""
    cli("candidates", "--train", train_csv, "--per-pose", 8, "--seed", 7, "--out", tmp_path / "cand.csv")
    train = pc.read_dataset(train_csv)
    return train, pc.read_dataset(tmp_path / "cand.csv")


def test_candidates_bytes(tmp_path, pipeline):
    train, _ = pipeline
    poses, source = pc.candidates(train.pose_vectors, per_pose=8, seed=7, vectors=True)
    assert poses.shape == (320, 7) and source.shape == (320,)
    np.testing.assert_array_equal(source, np.repeat(np.arange(40), 8))
    names = [f"cand-{i}-{m}" for i in range(40) for m in range(8)]
    pc.write_poses(tmp_path / "py.csv", poses, names, {"source": [train.names[s] for s in source]})
    assert (tmp_path / "py.csv").read_bytes() == (tmp_path / "cand.csv").read_bytes()
    # The matrix form is the same pool.
    matrices, _ = pc.candidates(train.poses, per_pose=8, seed=7)
    np.testing.assert_allclose(matrices, pc.pose_matrices(poses), atol=1e-12)


def score_both(tmp_path, cli, train, pool, extra_cli=(), **kwargs):
    source = np.repeat(np.arange(len(train)), 8)
    cli("score", "--train", tmp_path / "train.csv", "--candidates", tmp_path / "cand.csv",
        *extra_cli, "--out", tmp_path / "scores.csv")
    scores = pc.score(train.pose_vectors, pool.pose_vectors, sources=source,
                      train_names=train.names, **kwargs)
    pc.write_scores(tmp_path / "py_scores.csv", scores)
    assert (tmp_path / "py_scores.csv").read_bytes() == (tmp_path / "scores.csv").read_bytes()
    return scores


def test_score_and_select_bytes(tmp_path, cli, pipeline):
    train, pool = pipeline
    predicted = predictions_for(train)
    pc.write_poses(tmp_path / "pred.csv", predicted, train.names)
    scores = score_both(tmp_path, cli, train, pool, ("--predictions", tmp_path / "pred.csv", "--knn", 8),
                        predictions=predicted, knn=8)
    assert scores["f_diff"].shape == (320,) and scores["f_gs"] is None
    assert scores["summary"]["with_predictions"] == 40

    # The same errors e_j given directly give the same bytes.
    sigma_t = scores["summary"]["sigma_t"]
    # DESIGN §5's hybrid distance as the library computes it: the angle from
    # the quaternions' dot product (the matrices' trace loses ~1e-8 near 0).
    gt, pred = train.pose_vectors, pc.pose_vectors(predicted)
    errors = np.linalg.norm(gt[:, :3] - pred[:, :3], axis=1) / sigma_t
    dot = np.minimum(1.0, np.abs(np.einsum("ni,ni->n", gt[:, 3:], pred[:, 3:])))
    errors += 2.0 * np.arccos(dot)
    from_errors = pc.score(train.pose_vectors, pool.pose_vectors, difficulty=errors, knn=8,
                           sources=np.repeat(np.arange(40), 8), train_names=train.names)
    np.testing.assert_allclose(from_errors["f_diff"], scores["f_diff"], rtol=1e-9)
    np.testing.assert_array_equal(from_errors["f_nov"], scores["f_nov"])

    for strategy, flags in [("posecompass", []), ("random", ["--random", "--seed", "3"]),
                            ("nov", ["--no-diff", "--no-gs"]),
                            ("posecompass-diverse", ["--diverse", "--train", tmp_path / "train.csv"])]:
        out = tmp_path / f"selected_{strategy}.csv"
        cli("select", "--scores", tmp_path / "scores.csv", "--k", 25, *flags, "--out", out)
        indices, table = pc.select(scores, 25, strategy=strategy, seed=3, return_table=True,
                                   sigma_t=sigma_t)
        assert indices.shape == (25,)
        assert table["name"] == [scores["name"][i] for i in indices]
        pc.write_scores(tmp_path / "py_selected.csv", table)
        assert (tmp_path / "py_selected.csv").read_bytes() == out.read_bytes(), strategy
    top = pc.select(scores, 5)
    assert list(top) == list(np.argsort(-scores["value"], kind="stable")[:5])


def test_score_errors_name_the_index(train_csv):
    train = pc.read_dataset(train_csv)
    pool, _ = pc.candidates(train.poses, per_pose=4)
    with pytest.raises(pc.InputError, match="expected 40 values"):
        pc.score(train.poses, pool, difficulty=np.ones(39))
    errors = np.ones(40)
    errors[17] = np.nan
    with pytest.raises(pc.InputError, match="difficulty: value 17 is nan"):
        pc.score(train.poses, pool, difficulty=errors)
    with pytest.raises(pc.InputError, match="predictions: 3 poses for 40"):
        pc.score(train.poses, pool, predictions=train.poses[:3])
    scores = pc.score(train.poses, pool, difficulty=np.linspace(0, 1, 40))
    assert scores["name"][:2] == ["cand-0", "cand-1"] and scores["f_gs"] is None
    assert np.all(np.diff(scores["value"][pc.select(scores, 10)]) <= 0)
    with pytest.raises(pc.InputError, match="k = 1000"):
        pc.select(scores, 1000)
    with pytest.raises(pc.InputError, match="posecompass-diverse' needs sigma_t"):
        pc.select(scores, 10, strategy="posecompass-diverse")


def test_score_observability_bytes(tmp_path, cli, pipeline, splat_file, camera_json):
    train, pool = pipeline
    splat = pc.read_splat(splat_file)
    scores = score_both(tmp_path, cli, train, pool,
                        ("--splat", splat_file, "--camera", camera_json, "--scoring-width", 32),
                        splat=splat, camera=camera_json, scoring_width=32)
    assert scores["f_gs"].shape == (320,) and np.all(scores["f_gs"] >= 0)


def test_render_npy_equal(tmp_path, cli, train_csv, splat_file, camera_json):
    cli("render", "--splat", splat_file, "--poses", train_csv, "--camera", camera_json,
        "--npy", "--out", tmp_path / "renders")
    train = pc.read_dataset(train_csv)
    splat = pc.read_splat(splat_file)
    batches = list(pc.render(splat, train.pose_vectors, pc.read_camera(camera_json), batch=16))
    assert len(batches) == 3
    rgb = np.concatenate([b["rgb"] for b in batches])
    alpha = np.concatenate([b["alpha"] for b in batches])
    depth = np.concatenate([b["depth"] for b in batches])
    assert rgb.shape == (40, 48, 64, 3) and rgb.dtype == np.float32
    assert alpha.shape == depth.shape == (40, 48, 64)
    assert alpha.max() > 0.5  # the splat is in view
    for i in (0, 17, 39):
        stem = tmp_path / "renders" / f"frame-{i:03d}"
        np.testing.assert_array_equal(np.load(f"{stem}.rgb.npy"), rgb[i])
        np.testing.assert_array_equal(np.load(f"{stem}.alpha.npy"), alpha[i])
        np.testing.assert_array_equal(np.load(f"{stem}.depth.npy"), depth[i])
    # A width resizes the camera as `render --width`.
    small = next(iter(pc.render(splat, train.poses[:2], TINY_CAMERA, width=32)))
    assert small["rgb"].shape == (2, 24, 32, 3)


def test_render_refuses_oversized_batches(splat_file):
    splat = pc.read_splat(splat_file)
    with pytest.raises(pc.InputError, match="max_batch_bytes"):
        pc.render(splat, np.tile(np.eye(4), (64, 1, 1)), TINY_CAMERA, batch=64, width=4096,
                  max_batch_bytes=1 << 30)


def test_render_shared_guitar(tmp_path, cli, shared_guitar):
    orbit = shared_guitar / "guitar_orbit.csv"
    camera = shared_guitar / "guitar_camera.json"
    splat_path = shared_guitar / "guitar_inria_15k.ply"
    cli("render", "--splat", splat_path, "--poses", orbit, "--camera", camera, "--width", 80,
        "--npy", "--out", tmp_path / "renders")
    poses = pc.read_dataset(orbit)
    batch = next(iter(pc.render(pc.read_splat(splat_path), poses.pose_vectors[:4], camera,
                                width=80, batch=4)))
    for i in range(4):
        stem = tmp_path / "renders" / poses.names[i]
        np.testing.assert_array_equal(np.load(f"{stem}.rgb.npy"), batch["rgb"][i])
        np.testing.assert_array_equal(np.load(f"{stem}.depth.npy"), batch["depth"][i])


def test_evaluate_matches_cli(tmp_path, cli, train_csv):
    train = pc.read_dataset(train_csv)
    predicted = predictions_for(train)
    pc.write_poses(tmp_path / "pred.csv", predicted, train.names)
    cli("eval", "--gt", train_csv, "--predictions", tmp_path / "pred.csv", "--json", tmp_path / "eval.json")
    expected = json.loads((tmp_path / "eval.json").read_text())
    result = pc.evaluate(train.pose_vectors, predicted, gt_names=train.names, predicted_names=train.names)
    for key in ("count", "median_translation_cm", "median_rotation_deg", "mean_translation_cm",
                "mean_rotation_deg"):
        assert result[key] == expected[key], key
    assert result["recall"] == expected["recall"]
