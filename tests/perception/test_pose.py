"""Pose backends: the registry, the 33 -> COCO-17 mapping, and MediaPipe on a real photograph."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import realframes as F
from rldwa.perception.keypoints import (
    LEFT_HIP,
    LEFT_SHOULDER,
    NOSE,
    RIGHT_HIP,
    RIGHT_SHOULDER,
    Keypoints,
    centre_point,
)
from rldwa.perception.pose import (
    MEDIAPIPE_TO_COCO,
    PoseError,
    available_backends,
    check_frame,
    landmarks_to_keypoints,
    make_estimator,
    pose_available,
    register_backend,
)

needs_mediapipe = pytest.mark.skipif(not pose_available("mediapipe"),
                                     reason="the 'pose' extra (mediapipe) is not installed")


class _Fixed:
    name = "fixed"

    def __init__(self, people=()) -> None:
        self.people = list(people)

    def estimate(self, rgb):
        check_frame(rgb)
        return self.people

    def close(self) -> None:
        pass


def test_registry_builds_a_new_backend_without_changing_callers():
    register_backend("test-fixed", _Fixed)
    assert "test-fixed" in available_backends() and "mediapipe" in available_backends()
    est = make_estimator("test-fixed", people=[])
    assert est.estimate(np.zeros((4, 4, 3), np.uint8)) == []
    with pytest.raises(PoseError, match=r"unknown pose backend 'nope'.*mediapipe"):
        make_estimator("nope")


@pytest.mark.parametrize("bad, match", [
    (np.zeros((4, 4), np.uint8), r"\(H, W, 3\)"),
    (np.zeros((4, 4, 4), np.uint8), r"\(H, W, 3\)"),
    (np.zeros((4, 4, 3), np.float32), "uint8"),
])
def test_bad_frames_are_named(bad, match):
    with pytest.raises(PoseError, match=match):
        check_frame(bad)


def test_mapping_takes_the_blazepose_joints_of_coco():
    # BlazePose: 0 nose, 2/5 eyes, 7/8 ears, 11/12 shoulders, 23/24 hips, 27/28 ankles
    assert MEDIAPIPE_TO_COCO[NOSE] == 0
    assert (MEDIAPIPE_TO_COCO[LEFT_SHOULDER], MEDIAPIPE_TO_COCO[RIGHT_SHOULDER]) == (11, 12)
    assert (MEDIAPIPE_TO_COCO[LEFT_HIP], MEDIAPIPE_TO_COCO[RIGHT_HIP]) == (23, 24)
    assert MEDIAPIPE_TO_COCO[15:] == (27, 28) and len(set(MEDIAPIPE_TO_COCO)) == 17


@given(arrays(np.float64, (33, 3), elements=st.floats(-2, 3) | st.just(float("nan"))),
       st.integers(1, 2000), st.integers(1, 2000))
def test_landmarks_become_pixels_with_bounded_scores(lm, w, h):
    kp = landmarks_to_keypoints(lm, w, h)
    assert kp.xy.shape == (17, 2) and kp.score.shape == (17,)
    assert np.all((kp.score >= 0) & (kp.score <= 1))
    src = lm[list(MEDIAPIPE_TO_COCO)]
    ok = kp.score > 0
    np.testing.assert_allclose(kp.xy[ok], src[ok, :2] * [w, h])
    assert np.isnan(kp.xy[~ok]).all()


@needs_mediapipe
def test_mediapipe_finds_the_astronauts_shoulders_and_centre():
    est = make_estimator("mediapipe", mode="image", max_people=2)
    try:
        people = est.estimate(F.photo())
    finally:
        est.close()
    assert len(people) == 1
    kp: Keypoints = people[0]
    ok = kp.detected()
    assert ok[[NOSE, LEFT_SHOULDER, RIGHT_SHOULDER]].all()
    # hand-labelled in the photograph; she faces the camera: her left shoulder is image right
    for joint, label, tol in ((LEFT_SHOULDER, F.PHOTO_LEFT_SHOULDER, 40.0),
                              (RIGHT_SHOULDER, F.PHOTO_RIGHT_SHOULDER, 40.0),
                              (NOSE, F.PHOTO_NOSE, 20.0)):
        assert np.hypot(*(kp.xy[joint] - label)) < tol, (joint, kp.xy[joint])
    c = centre_point(kp)
    mid = 0.5 * (np.array(F.PHOTO_LEFT_SHOULDER) + F.PHOTO_RIGHT_SHOULDER)
    assert np.hypot(*(c - mid)) < 30.0
    x1, y1, x2, y2 = F.PHOTO_PERSON_BOX
    assert x1 < c[0] < x2 and y1 < c[1] < y2


@needs_mediapipe
def test_mediapipe_reports_every_person_in_the_frame():
    small = F.photo()[::2, ::2]
    canvas = np.full((480, 640, 3), 128, np.uint8)
    canvas[100:356, 20:276] = small
    canvas[100:356, 360:616] = small[:, ::-1]
    est = make_estimator("mediapipe", mode="image", max_people=4)
    try:
        people = est.estimate(canvas)
    finally:
        est.close()
    assert len(people) == 2
    noses = sorted(p.xy[NOSE, 0] for p in people)
    assert 20 < noses[0] < 276 and 360 < noses[1] < 616


@needs_mediapipe
def test_mediapipe_video_mode_sees_nobody_in_an_empty_frame():
    est = make_estimator("mediapipe", mode="video")
    try:
        assert est.estimate(np.full((480, 640, 3), 128, np.uint8)) == []
        assert len(est.estimate(F.photo())) == 1
    finally:
        est.close()
    with pytest.raises(PoseError, match="mode"):
        make_estimator("mediapipe", mode="fast")
