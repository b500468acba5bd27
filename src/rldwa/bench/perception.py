"""Perception benchmarks on synthetic frames: SORT, the localizer, the synthetic camera."""

from __future__ import annotations

import numpy as np

from rldwa.bench.common import median_time


def bench_perception(repeats: int = 5, frames: int = 200) -> dict[str, float]:
    """``sort_update_us`` and the perception pipeline's cost per camera frame.

    ``sort_update_us``: one :meth:`SortTracker.update` with 6 moving, noisy person boxes per frame
    (MOT15's mean is 6.4), median over ``repeats`` passes of ``frames`` frames;
    ``sort_update_us_1``: the same with the one followed person. ``localizer_update_us``: one
    :meth:`PersonLocalizer.update` (box, SORT, C, depth window, map frame) on a synthetic person;
    ``synthetic_frame_us``: the simulator's synthetic keypoints plus its depth lookup at C.
    """
    from rldwa.config import CameraConfig
    from rldwa.geometry import Pose2D
    from rldwa.perception.pipeline import PersonLocalizer
    from rldwa.perception.sort import SortTracker
    from rldwa.sim.camera import Camera

    rng = np.random.default_rng(0)
    out: dict[str, float] = {}
    for key, n in (("sort_update_us", 6), ("sort_update_us_1", 1)):
        start = np.column_stack([rng.uniform(0, 560, n), rng.uniform(0, 200, n)])
        size = np.column_stack([rng.uniform(40, 80, n), rng.uniform(120, 260, n)])
        vel = rng.normal(0, 2.0, (n, 2))
        seq = []
        for k in range(frames):
            xy = start + k * vel + rng.normal(0, 1.0, (n, 2))
            seq.append(np.column_stack([xy, xy + size, np.full(n, 0.9)]))
        tracker = SortTracker()

        def run(tracker=tracker, seq=seq) -> None:
            tracker.reset()
            for d in seq:
                tracker.update(d)

        out[key] = median_time(run, 1, repeats) / frames * 1e6
    cam = Camera(CameraConfig())
    pose = Pose2D(0.0, 0.0, 0.0)
    person = (3.0, 0.3, np.pi)
    people = np.array([person])
    kps = [cam.synthetic_keypoints(None, pose, person, rng) for _ in range(64)]
    depth = cam.depth_lookup(None, pose, people, rng)
    loc = PersonLocalizer(cam.config)
    k = [0]

    def step() -> None:
        loc.update([kps[k[0] % 64]], depth, pose, 0.05 * k[0])
        k[0] += 1

    out["localizer_update_us"] = median_time(step, 500, repeats) * 1e6
    cols, rows = np.meshgrid(np.arange(318, 323), np.arange(180, 185))

    def frame() -> None:
        cam.synthetic_keypoints(None, pose, person, rng)
        cam.depth_lookup(None, pose, people, rng)(cols.ravel(), rows.ravel())

    out["synthetic_frame_us"] = median_time(frame, 500, repeats) * 1e6
    return out
