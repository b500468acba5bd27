"""FramePerception: every person reported, one target, mismatched images named."""

from __future__ import annotations

import numpy as np
import pytest

import realframes as F
from rldwa.config import CameraConfig
from rldwa.perception.frames import FramePerception
from rldwa.perception.pose import PoseError


class _Two:
    """The photograph's person and a copy of its keypoints 150 px to the right."""

    name = "two"

    def estimate(self, rgb):
        kp = F.oracle_keypoints()
        other = kp._replace(xy=kp.xy + np.array([150.0, 0.0]))
        return [kp, other]

    def close(self) -> None:
        pass


def test_every_person_gets_a_row_and_one_is_the_target():
    rgb, depth = F.scene()
    fp = FramePerception(_Two(), CameraConfig())
    for k in range(4):
        res = fp.process(rgb, depth / 1000.0, 0.05 * k)
    assert len(res.people) == 2 and len({p.track_id for p in res.people}) == 2
    assert sum(p.is_target for p in res.people) == 1
    target = next(p for p in res.people if p.is_target)
    assert target.track_id == res.target.track_id
    assert (target.x, target.y) == pytest.approx((res.target.x, res.target.y))
    # the target is the one nearest the image centre column at start
    assert abs(target.cx - 320) < abs(next(p for p in res.people if not p.is_target).cx - 320)
    assert all(p.depth_m == pytest.approx(2.0) for p in res.people[:1])


def test_no_depth_gives_boxes_without_positions():
    rgb, _ = F.scene()
    res = FramePerception(_Two(), CameraConfig()).process(rgb, None, 0.0)
    assert len(res.people) == 2 and res.target is None
    assert all(np.isnan(p.x) and np.isnan(p.depth_m) and not p.is_target for p in res.people)


def test_mismatched_images_are_named():
    rgb, depth = F.scene()
    fp = FramePerception(_Two(), CameraConfig())
    with pytest.raises(PoseError, match="frame is 320x480 px but the camera model is 640x480"):
        fp.process(rgb[:, :320], None, 0.0)
    with pytest.raises(PoseError, match="aligned to colour"):
        fp.process(rgb, depth[:240], 0.0)
