"""Path operations: Nav2 TruncatePath semantics, pruning, resampling, smoothing."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rldwa.planning.path import (
    arc_length,
    clip_path,
    prune_path,
    resample_path,
    smooth_path,
    truncate_path,
)


def _line(n: int, step: float = 0.1) -> np.ndarray:
    return np.column_stack((np.arange(n) * step, np.zeros(n)))


def test_truncate_drops_poses_within_distance() -> None:
    path = _line(31)  # 0 .. 3 m
    out = truncate_path(path, 1.0)
    assert out.shape[1] == 3
    # the last kept pose is the first from the end at >= 1.0 m from the final pose (x = 2.0)
    assert math.isclose(out[-1, 0], 2.0, abs_tol=1e-9)
    np.testing.assert_allclose(out[:, :2], path[: len(out)])
    assert np.hypot(*(out[-1, :2] - path[-1])) >= 1.0 - 1e-12
    assert np.hypot(*(path[len(out), :2] - path[-1])) < 1.0  # the next pose was within


def test_truncate_keeps_two_and_faces_person() -> None:
    path = _line(5)  # 0.4 m long, all within 1 m of the end
    person = np.array([0.4, 0.3])
    out = truncate_path(path, 1.0, person)
    assert len(out) == 2
    assert math.isclose(out[-1, 2], math.atan2(0.3 - 0.0, 0.4 - 0.1))
    assert math.isclose(out[0, 2], 0.0)


def test_truncate_measures_to_the_person() -> None:
    path = _line(31)
    person = np.array([3.5, 0.0])  # beyond the path end
    out = truncate_path(path, 1.0, person)
    assert math.isclose(out[-1, 0], 2.5, abs_tol=1e-9)
    assert math.isclose(out[-1, 2], 0.0, abs_tol=1e-12)


def test_truncate_zero_distance_keeps_all_and_empty() -> None:
    path = _line(10)
    assert len(truncate_path(path, 0.0)) == 10
    assert truncate_path(np.empty((0, 2)), 1.0).shape == (0, 3)


@settings(max_examples=80, deadline=None)
@given(st.integers(2, 40), st.floats(0.0, 3.0), st.floats(-np.pi, np.pi))
def test_truncate_property(n: int, dist: float, heading: float) -> None:
    rng = np.random.default_rng(n)
    steps = rng.uniform(0.02, 0.2, size=(n - 1, 1)) * np.array([[math.cos(heading),
                                                                  math.sin(heading)]])
    path = np.vstack((np.zeros((1, 2)), np.cumsum(steps + rng.normal(0, 0.02, steps.shape), 0)))
    out = truncate_path(path, dist)
    k = len(out)
    assert 2 <= k <= n
    np.testing.assert_allclose(out[:, :2], path[:k])
    d = np.hypot(*(path - path[-1]).T)
    # Nav2's loop: every dropped pose was within dist; the kept last pose is not (unless k == 2).
    assert np.all(d[k:] < dist)
    assert k == 2 or d[k - 1] >= dist


def test_prune_drops_passed_part() -> None:
    path = _line(21)  # 0 .. 2 m
    out = prune_path(path, np.array([0.73, 0.2]))
    assert math.isclose(out[0, 0], 0.73, abs_tol=1e-9) and math.isclose(out[0, 1], 0.0)
    assert np.all(np.diff(out[:, 0]) > 0)
    np.testing.assert_allclose(out[-1], path[-1])
    # past the end: the last point only
    end = prune_path(path, np.array([5.0, 0.0]))
    assert len(end) == 1 and math.isclose(end[0, 0], 2.0)
    # before the start: unchanged
    np.testing.assert_allclose(prune_path(path, np.array([-1.0, 0.0])), path)


def test_prune_does_not_skip_a_fold() -> None:
    # A U-shaped path: the return leg passes 0.3 m from the start.
    out_leg = _line(31)
    back = out_leg[::-1] + np.array([0.0, 0.3])
    path = np.vstack((out_leg, back))
    out = prune_path(path, np.array([0.2, 0.2]))  # nearer to the return leg, but at the start
    assert math.isclose(out[0, 1], 0.0) and math.isclose(out[0, 0], 0.2, abs_tol=1e-9)
    assert len(out) > 50


def test_prune_keeps_yaw_column() -> None:
    poses = np.column_stack((_line(5), np.linspace(0, 1, 5)))
    out = prune_path(poses, np.array([0.15, 0.0]))
    assert out.shape[1] == 3
    np.testing.assert_allclose(out[1:], poses[2:])


def test_resample_smooth_clip() -> None:
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    rs = resample_path(path, 0.05)
    assert math.isclose(arc_length(rs)[-1], 2.0, rel_tol=1e-9)
    assert np.allclose(np.hypot(*np.diff(rs, axis=0).T), 0.05)
    sm = smooth_path(rs, 5)
    np.testing.assert_allclose(sm[[0, -1]], rs[[0, -1]])
    assert arc_length(sm)[-1] < 2.0  # the corner is cut
    cl = clip_path(rs, 0.5)
    assert math.isclose(arc_length(cl)[-1], 0.5, abs_tol=0.051)
