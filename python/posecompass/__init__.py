"""PoseCompass for Python: candidate poses, value-based ranking and CPU 3DGS rendering.

A thin layer over the C++ library (not the CLI). Poses are numpy arrays of
world_from_cam transforms with OpenCV camera axes: ``[N, 4, 4]`` matrices, or
``[N, 7]`` rows ``tx, ty, tz, qw, qx, qy, qz`` (the pose CSV columns, exact to
the bit). Bad input raises :class:`InputError` (a ``ValueError``) carrying the
library's one-line message.

Typical use::

    import posecompass as pc
    train = pc.read_dataset("scene/poses.csv")
    poses, source = pc.candidates(train.poses, pool_size=10000)
    scores = pc.score(train.poses, poses, sources=source, train_names=train.names)
    chosen = pc.select(scores, k=100)
    splat = pc.read_splat("scene.ply")
    for batch in pc.render(splat, poses[chosen], pc.read_camera("camera.json"), width=160):
        batch["rgb"]  # [B, H, W, 3] float32

``posecompass.torch`` holds a ``torch.utils.data.Dataset`` of renders.
"""

from ._core import (
    Camera,
    Dataset,
    InputError,
    RenderIterator,
    Renderer,
    Splat,
    candidates,
    evaluate,
    pose_matrices,
    pose_vectors,
    read_camera,
    read_dataset,
    read_image,
    read_npy,
    read_splat,
    render,
    score,
    select,
    write_poses,
    write_scores,
    write_splat,
)

__all__ = [
    "Camera",
    "Dataset",
    "InputError",
    "RenderIterator",
    "Renderer",
    "Splat",
    "candidates",
    "evaluate",
    "pose_matrices",
    "pose_vectors",
    "read_camera",
    "read_dataset",
    "read_image",
    "read_npy",
    "read_splat",
    "render",
    "score",
    "select",
    "write_poses",
    "write_scores",
    "write_splat",
]
