"""COCO-17 keypoints: the person box and the paper's centre point C."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rldwa.perception import keypoints as K
from rldwa.perception.keypoints import Keypoints, bbox_from_keypoints, centre_point


def _person(rng: np.random.Generator) -> Keypoints:
    xy = np.column_stack([rng.uniform(100, 500, 17), rng.uniform(50, 450, 17)])
    return Keypoints(xy, np.full(17, 0.9))


def _without(kp: Keypoints, *joints: int) -> Keypoints:
    score = kp.score.copy()
    score[list(joints)] = 0.0
    return Keypoints(kp.xy.copy(), score)


def test_coco_order():
    assert K.NUM_KEYPOINTS == len(K.KEYPOINT_NAMES) == 17
    for idx, name in [(K.NOSE, "nose"), (K.LEFT_SHOULDER, "left_shoulder"),
                      (K.RIGHT_SHOULDER, "right_shoulder"), (K.LEFT_HIP, "left_hip"),
                      (K.RIGHT_HIP, "right_hip"), (K.RIGHT_ANKLE, "right_ankle")]:
        assert K.KEYPOINT_NAMES[idx] == name
    assert (K.LEFT_SHOULDER, K.RIGHT_SHOULDER, K.LEFT_HIP, K.RIGHT_HIP) == (5, 6, 11, 12)


def test_centre_from_shoulders(rng):
    kp = _person(rng)
    np.testing.assert_allclose(centre_point(kp), 0.5 * (kp.xy[5] + kp.xy[6]))


@pytest.mark.parametrize("missing", [K.LEFT_SHOULDER, K.RIGHT_SHOULDER])
def test_centre_falls_back_to_hips(rng, missing):
    kp = _without(_person(rng), missing)
    np.testing.assert_allclose(centre_point(kp), 0.5 * (kp.xy[11] + kp.xy[12]))


def test_centre_falls_back_to_the_elbows_when_no_shoulder_or_hip_pair_is_seen(rng):
    """A followed person close to the camera (``close``): one shoulder and one hip out of the
    image (h4-door-and-back seed 4 kept the right shoulder, the right hip and both elbows), or
    all four."""
    kp = _person(rng)
    for gone in ((5, 11), (6, 12), (5, 6, 11, 12)):
        np.testing.assert_allclose(centre_point(_without(kp, *gone), close=True),
                                   0.5 * (kp.xy[7] + kp.xy[8]))
        assert centre_point(_without(kp, *gone)) is None  # the paper's C: no pair, no C


def test_centre_needs_both_of_a_pair(rng):
    kp = _person(rng)
    assert centre_point(_without(kp, 5, 11, 7), close=True) is None
    assert centre_point(_without(kp, 6, 12, 8), close=True) is None
    assert centre_point(_without(kp, 5, 6, 11, 12, 7, 8), close=True) is None
    # a low score is "not detected" at the default threshold, detected at a lower one
    low = Keypoints(kp.xy, np.where(np.arange(17) == 5, 0.2, 0.9))
    np.testing.assert_allclose(centre_point(low), 0.5 * (kp.xy[11] + kp.xy[12]))
    np.testing.assert_allclose(centre_point(low, min_score=0.1), 0.5 * (kp.xy[5] + kp.xy[6]))
    # a NaN pixel is not detected even with a high score
    xy = kp.xy.copy()
    xy[6] = np.nan
    np.testing.assert_allclose(centre_point(Keypoints(xy, kp.score)), 0.5 * (xy[11] + xy[12]))


def test_bbox_spans_detected_joints_with_margin():
    xy = np.full((17, 2), np.nan)
    score = np.zeros(17)
    xy[0] = (200.0, 100.0)   # nose
    xy[15] = (180.0, 400.0)  # ankle
    xy[9] = (240.0, 250.0)   # wrist
    score[[0, 15, 9]] = 0.9
    xy[3] = (10.0, 10.0)     # a low-score ear far away is ignored
    score[3] = 0.1
    x1, y1, x2, y2 = bbox_from_keypoints(Keypoints(xy, score), margin=0.1)
    assert (x1, y1, x2, y2) == pytest.approx((180 - 6, 100 - 30, 240 + 6, 400 + 30))
    assert bbox_from_keypoints(Keypoints(xy, score), margin=0.0, min_margin=0.0) == pytest.approx(
        (180, 100, 240, 400))


def test_bbox_needs_two_joints_and_is_never_empty():
    xy = np.zeros((17, 2))
    score = np.zeros(17)
    assert bbox_from_keypoints(Keypoints(xy, score)) is None
    score[5] = 0.9
    assert bbox_from_keypoints(Keypoints(xy, score)) is None
    score[11] = 0.9
    xy[5] = xy[11] = (300.0, 200.0)  # two joints on the same pixel
    x1, y1, x2, y2 = bbox_from_keypoints(Keypoints(xy, score), min_margin=2.0)
    assert x2 - x1 == pytest.approx(4.0) and y2 - y1 == pytest.approx(4.0)


@given(st.integers(0, 2**32 - 1), st.floats(0.0, 1.0))
def test_bbox_contains_every_detected_joint(seed, dropout):
    rng = np.random.default_rng(seed)
    kp = _person(rng)
    kp = Keypoints(kp.xy, np.where(rng.random(17) < dropout, 0.0, 0.9))
    box = bbox_from_keypoints(kp)
    ok = kp.detected()
    if ok.sum() < 2:
        assert box is None
        return
    x1, y1, x2, y2 = box
    assert x2 > x1 and y2 > y1
    pts = kp.xy[ok]
    assert np.all((pts[:, 0] > x1) & (pts[:, 0] < x2) & (pts[:, 1] > y1) & (pts[:, 1] < y2))
