#!/usr/bin/env python3
"""Select candidate poses with PoseCompass, render them, and train a toy regressor.

    PYTHONPATH=build/python /usr/bin/python3 examples/select_render_train.py \
        --train /work/shared/data/splats/guitar_orbit.csv \
        --splat /work/shared/data/splats/guitar_inria_15k.ply \
        --camera /work/shared/data/splats/guitar_camera.json

Without arguments it makes a tiny synthetic scene of its own. The regressor (a
tiny CNN) learns the camera centre from the renders for a few steps: a stand-in
for fine-tuning a real pose regressor on the selected synthetic views.
"""

import argparse
import math
import pathlib
import sys
import tempfile

import numpy as np
import torch

import posecompass as pc
from posecompass.torch import PoseCompassViews


def toy_scene(folder: pathlib.Path):
    """A pose CSV on an arc and a splat of random Gaussians 3 m in front of it."""
    lines = ["name,tx,ty,tz,qw,qx,qy,qz"]
    for i in range(30):
        t = i / 29 - 0.5
        lines.append(f"f{i:02d},{t!r},0,0,{math.cos(-0.15 * t)!r},0,{math.sin(-0.15 * t)!r},0")
    (folder / "train.csv").write_text("\n".join(lines) + "\n")
    rng = np.random.default_rng(0)
    n = 2000
    positions = np.stack([rng.uniform(-2, 2, n), rng.uniform(-1.5, 1.5, n), rng.uniform(2.5, 4, n)], 1)
    sh = np.zeros((n, 3, 1))
    sh[:, :, 0] = rng.uniform(-1.5, 1.5, (n, 3))
    splat = pc.Splat.from_arrays(positions, np.log(rng.uniform(0.05, 0.15, (n, 3))),
                                 rng.normal(size=(n, 4)), rng.uniform(0, 3, n), sh)
    camera = pc.Camera(fx=300, fy=300, cx=160, cy=120, width=320, height=240)
    return folder / "train.csv", splat, camera


class TinyRegressor(torch.nn.Module):
    """Three strided convolutions and a linear head: image -> camera centre."""

    def __init__(self):
        super().__init__()
        self.features = torch.nn.Sequential(
            torch.nn.Conv2d(3, 16, 5, stride=2), torch.nn.ReLU(),
            torch.nn.Conv2d(16, 32, 3, stride=2), torch.nn.ReLU(),
            torch.nn.Conv2d(32, 32, 3, stride=2), torch.nn.ReLU(),
            torch.nn.AdaptiveAvgPool2d(1), torch.nn.Flatten())
        self.head = torch.nn.Linear(32, 3)

    def forward(self, images):
        return self.head(self.features(images))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--train", help="training poses (any dataset)")
    parser.add_argument("--splat", help="3DGS scene (.ply, .splat, .spz)")
    parser.add_argument("--camera", help="camera.json (or a dataset with intrinsics)")
    parser.add_argument("--k", type=int, default=64, help="candidates to select")
    parser.add_argument("--width", type=int, default=160, help="render width, pixels")
    parser.add_argument("--steps", type=int, default=20, help="training steps")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as scratch:
        if args.train and args.splat and args.camera:
            train_path, splat, camera = args.train, pc.read_splat(args.splat), pc.read_camera(args.camera)
        else:
            train_path, splat, camera = toy_scene(pathlib.Path(scratch))
        train = pc.read_dataset(train_path)
        poses, source = pc.candidates(train.poses, pool_size=2000, seed=0)
        scores = pc.score(train.poses, poses, splat=splat, camera=camera, scoring_width=64,
                          sources=source, train_names=train.names)
        chosen = pc.select(scores, args.k)
        print(f"selected {len(chosen)} of {len(poses)} candidates; "
              f"top value {scores['value'][chosen[0]]:.3f}")

        views = PoseCompassViews(poses[chosen], splat, camera, width=args.width, threads=0)
        loader = torch.utils.data.DataLoader(views, batch_size=8, shuffle=True, num_workers=0)
        model = TinyRegressor()
        optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
        step = 0
        while step < args.steps:
            for images, pose in loader:
                loss = torch.nn.functional.mse_loss(model(images), pose[:, :3, 3])
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
                step += 1
                if step % 5 == 0 or step == 1:
                    print(f"step {step:3d}  loss {loss.item():.4f}")
                if step == args.steps:
                    break
    return 0


if __name__ == "__main__":
    sys.exit(main())
