"""The real-frame perception benchmark of ``rldwa bench`` (``perception_fps``, ``pose_ms``).

Kept in its own module because it needs the optional ``pose`` extra.
"""

from __future__ import annotations

import itertools
import time
from typing import Any

import numpy as np

from rldwa.bench.common import median_time

POSE_SKIPPED = ("skipped: the mediapipe pose backend is not installed "
                "(pip install 'rldwa[pose]', its own environment: see the README)")


def camera_frames(n: int = 30) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` 640 x 480 RGB-D frames of one real person walking sideways: scikit-image's
    astronaut photograph scaled into the frame, 2 px further each frame (back and forth), at 2 m
    with 10 % depth holes, a grey wall at 4 m behind; depth in metres."""
    from skimage import data
    from skimage.transform import resize

    small = (resize(data.astronaut(), (480, 480), anti_aliasing=True) * 255 + 0.5).astype(np.uint8)
    rng = np.random.default_rng(0)
    out = []
    for k in range(n):
        x0 = 40 + 2 * (k if k < n // 2 else n - k)
        rgb = np.full((480, 640, 3), 128, dtype=np.uint8)
        rgb[:, x0:x0 + 480] = small
        depth = np.full((480, 640), 4.0, dtype=np.float32)
        depth[:, x0:x0 + 480] = 2.0
        depth[rng.random((480, 640)) < 0.1] = 0.0
        out.append((rgb, depth))
    return out


def bench_camera(repeats: int = 5, frames: int = 30) -> dict[str, Any]:
    """``perception_fps``: real-frame perception (pose + appearance + SORT + depth at C + map
    frame) on 640 x 480 frames with one person; ``pose_ms``: the pose estimator alone per frame.

    Backend: MediaPipe BlazePose full (complexity 1) in video mode (its tracking between frames,
    as on a camera stream), 1 person per frame. ``perception_cpu_ms``: the process's CPU time per
    frame (all threads), what the frame costs without other jobs on the cores. Without the
    ``pose`` extra all are skipped with a note in ``perception_fps_note``.
    """
    from rldwa.perception.pose import make_estimator, pose_available

    if not pose_available("mediapipe"):
        return {"perception_fps_note": POSE_SKIPPED}
    from rldwa.config import CameraConfig
    from rldwa.perception.frames import FramePerception

    seq = camera_frames(frames)
    est = make_estimator("mediapipe", mode="video", max_people=1)
    k = itertools.count()
    try:
        def pose() -> None:
            est.estimate(seq[next(k) % frames][0])

        pose_s = median_time(pose, frames, repeats)
        perception = FramePerception(est, CameraConfig())

        def frame() -> None:
            i = next(k)
            rgb, depth = seq[i % frames]
            perception.process(rgb, depth, i / 30.0)

        frame_s = median_time(frame, frames, repeats)
        c0 = time.process_time()
        for _ in range(frames):
            frame()
        cpu_s = (time.process_time() - c0) / frames
    finally:
        est.close()
    return {"perception_fps": 1.0 / frame_s, "pose_ms": pose_s * 1e3,
            "perception_frame_ms": frame_s * 1e3, "perception_cpu_ms": cpu_s * 1e3}


__all__ = ["POSE_SKIPPED", "bench_camera", "camera_frames"]
