#!/usr/bin/env python3
"""Overhead of the Python module over the same C++ calls.

    PYTHONPATH=build/python /usr/bin/python3 python/bench/bench_overhead.py \
        --cpp build/bench/overhead_bench

Times `render` of 100 frames at 160x120 (batches of 16) and `score` of 10,000
candidates (f_diff from given errors, f_nov) from Python, and the same library
calls in C++ (overhead_bench) on the same files; prints the medians over
repeats, in alternating rounds, and the median of the rounds' ratios (target:
Python at most 5% slower). Uses the shared
guitar splat when present, else a synthetic splat of 20,000 Gaussians.
"""

import argparse
import json
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import posecompass as pc

SHARED = pathlib.Path("/work/shared/data/splats")


def inputs(folder: pathlib.Path):
    """(splat path, train.csv, candidates.csv, camera.json) in `folder`."""
    if (SHARED / "guitar_inria_15k.ply").exists():
        splat_path, train_path = SHARED / "guitar_inria_15k.ply", SHARED / "guitar_orbit.csv"
        camera_path = SHARED / "guitar_camera.json"
    else:
        rng = np.random.default_rng(0)
        n = 20000
        positions = np.stack([rng.uniform(-2, 2, n), rng.uniform(-1.5, 1.5, n), rng.uniform(2.5, 4, n)], 1)
        sh = np.zeros((n, 3, 1))
        sh[:, :, 0] = rng.uniform(-1.5, 1.5, (n, 3))
        splat = pc.Splat.from_arrays(positions, np.log(rng.uniform(0.02, 0.1, (n, 3))),
                                     rng.normal(size=(n, 4)), rng.uniform(0, 3, n), sh)
        splat_path = folder / "synthetic.ply"
        pc.write_splat(splat_path, splat)
        vectors = np.zeros((36, 7))
        vectors[:, 0] = np.linspace(-0.5, 0.5, 36)
        vectors[:, 3] = 1.0
        train_path = folder / "train.csv"
        pc.write_poses(train_path, vectors, [f"f{i}" for i in range(36)])
        camera_path = folder / "camera.json"
        camera_path.write_text('{"width": 640, "height": 480, "fx": 600, "fy": 600, "cx": 320, "cy": 240}')
    train = pc.read_dataset(train_path)
    poses, source = pc.candidates(train.pose_vectors, pool_size=10000, vectors=True)
    names = [f"cand-{s}-{m}" for s, m in zip(source, np.arange(len(source)) % (len(source) // len(train)))]
    candidates_path = folder / "candidates.csv"
    pc.write_poses(candidates_path, poses, names, {"source": [train.names[s] for s in source]})
    return splat_path, train_path, candidates_path, camera_path


def median_seconds(run, repeats: int) -> float:
    run()  # warm-up: thread pool, buffers
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cpp", default="build/bench/overhead_bench", help="the overhead_bench binary")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--frames", type=int, default=100)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        splat_path, train_path, candidates_path, camera_path = inputs(pathlib.Path(scratch))
        splat = pc.read_splat(splat_path)
        train = pc.read_dataset(train_path)
        pool = pc.read_dataset(candidates_path)
        camera = pc.read_camera(camera_path)
        frames = pool.pose_vectors[: args.frames]
        errors = 0.1 * (np.arange(len(train)) % 7)
        # One Renderer across repeats, as the C++ side reuses its buffers.
        renderer = pc.Renderer(splat, camera, width=160)

        def render():
            for begin in range(0, len(frames), 16):
                renderer.render(frames[begin : begin + 16])

        def render_iterator():
            for _ in pc.render(splat, frames, camera, width=160, batch=16):
                pass

        split = []  # (whole call, the library's part of it), seconds

        def score():
            start = time.perf_counter()
            result = pc.score(train.pose_vectors, pool.pose_vectors, difficulty=errors)
            split.append((time.perf_counter() - start, result["summary"]["library_seconds"]))

        # Rounds alternate the Python and the C++ measurements, so that a drift
        # of the machine's speed (this VM's is up to 30% between minutes)
        # lands on both; the ratio is taken per round and its median printed.
        rounds = []
        for _ in range(args.rounds):
            py = {
                "render_s": median_seconds(render, args.repeats),
                "render_iterator_s": median_seconds(render_iterator, args.repeats),
                "score_s": median_seconds(score, 3 * args.repeats),
            }
            result = subprocess.run(
                [args.cpp, splat_path, train_path, candidates_path, camera_path, str(args.frames), "160",
                 str(args.repeats)], capture_output=True, text=True, check=True)
            rounds.append((py, json.loads(result.stdout)))
    print(f"inputs: {splat_path.name}, {len(train)} training poses, {len(pool)} candidates, "
          f"{len(frames)} frames at {renderer.camera.width}x{renderer.camera.height}; "
          f"{args.rounds} rounds of {args.repeats} repeats (score: {3 * args.repeats})")
    for key, label in [("render_s", "render (Renderer.render, batches of 16)"),
                       ("render_iterator_s", "render (render() iterator, new renderer)"),
                       ("score_s", "score (f_diff from errors + f_nov)")]:
        cpp_key = "render_s" if key.startswith("render") else key
        ratios = sorted(py[key] / cpp[cpp_key] for py, cpp in rounds)
        py_ms = statistics.median(1e3 * py[key] for py, _ in rounds)
        cpp_ms = statistics.median(1e3 * cpp[cpp_key] for _, cpp in rounds)
        print(f"{label:45s} python {py_ms:8.2f} ms   C++ {cpp_ms:8.2f} ms   "
              f"ratio {statistics.median(ratios):.3f} [{ratios[0]:.3f}, {ratios[-1]:.3f}]")
    # The same call timed from inside: no other process, no drift between the
    # two figures. Overhead = conversions in and out, names, the dict.
    overheads = sorted(whole / library for whole, library in split)
    print(f"{'score, whole call / its library part':45s} "
          f"ratio {statistics.median(overheads):.3f} over {len(overheads)} calls "
          f"[quartiles {overheads[len(overheads) // 4]:.3f}, {overheads[3 * len(overheads) // 4]:.3f}]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
