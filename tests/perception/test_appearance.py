"""Torso colour signatures: normalised, identical for the same clothes, far for different ones."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from rldwa.perception.appearance import (
    bhattacharyya,
    colour_histogram,
    cosine_distance,
    rgb_to_hsv,
    torso_region,
)
from rldwa.perception.keypoints import Keypoints


def _person(colour, shape=(120, 160, 3)):
    img = np.full(shape, 90, np.uint8)
    img[20:110, 40:120] = colour
    return img


def test_same_clothes_match_and_different_clothes_do_not(rng):
    red, blue = _person((200, 30, 30)), _person((30, 40, 200))
    box = (40.0, 20.0, 120.0, 110.0)
    a, b = colour_histogram(red, box), colour_histogram(blue, box)
    noisy = np.clip(red + rng.normal(0, 6, red.shape), 0, 255).astype(np.uint8)
    assert np.isclose(a.sum(), 1.0) and np.isclose(b.sum(), 1.0)
    assert bhattacharyya(a, colour_histogram(noisy, box)) < 0.3
    assert bhattacharyya(a, b) > 0.9


def test_torso_comes_from_shoulders_and_hips_when_detected():
    xy = np.full((17, 2), np.nan)
    xy[[5, 6, 11, 12]] = [[60, 30], [100, 30], [62, 80], [98, 80]]
    score = np.zeros(17)
    score[[5, 6, 11, 12]] = 0.9
    assert torso_region(Keypoints(xy, score), (0, 0, 160, 120)) == (60, 30, 100, 80)
    assert torso_region(None, (0.0, 0.0, 100.0, 100.0)) == (25, 20, 75, 60)


def test_hsv_of_primaries():
    hsv = rgb_to_hsv(np.array([[255, 0, 0], [0, 255, 0], [0, 0, 255], [0, 0, 0]], np.uint8))
    np.testing.assert_allclose(hsv[:, 0], [0.0, 1 / 3, 2 / 3, 0.0], atol=1e-9)
    np.testing.assert_allclose(hsv[:3, 1:], 1.0)


@settings(max_examples=40, deadline=None)
@given(arrays(np.uint8, (30, 40, 3)), st.floats(-50, 80), st.floats(-50, 60),
       st.floats(0, 60), st.floats(0, 60))
def test_any_frame_and_box_give_a_distribution_or_none(img, x1, y1, w, h):
    hist = colour_histogram(img, (x1, y1, x1 + w, y1 + h))
    if hist is not None:
        assert hist.shape == (128,) and np.isclose(hist.sum(), 1.0) and (hist >= 0).all()
        assert 0.0 <= bhattacharyya(hist, hist) < 1e-6


def test_cosine_distance_bounds():
    assert cosine_distance(np.ones(3), np.ones(3)) < 1e-12
    assert np.isclose(cosine_distance(np.ones(3), -np.ones(3)), 1.0)
    assert cosine_distance(np.zeros(3), np.ones(3)) == 1.0
