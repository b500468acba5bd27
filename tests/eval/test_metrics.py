"""Metrics from ground-truth logs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rldwa.eval.metrics import bearing_errors, compute_metrics, summarise


def _log(robot: np.ndarray, person: np.ndarray) -> dict[str, np.ndarray]:
    n = len(robot)
    return {
        "robot": robot,
        "person": person,
        "visible": np.ones(n, bool),
        "collision": np.zeros(n, bool),
        "robot_vel": np.zeros((n, 3)),
    }


def test_bearing_errors_sign_and_wrap() -> None:
    robot = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, math.pi], [0.0, 0.0, 0.0]])
    person = np.array([[1.0, 1.0], [1.0, 0.0], [-1.0, -1e-9]])
    np.testing.assert_allclose(
        bearing_errors(robot, person), [math.pi / 4, -math.pi, -math.pi], atol=1e-6
    )


def test_known_error_sequence() -> None:
    # person straight ahead, then 10 deg left, then 10 deg right, at 2 m
    ang = np.radians([0.0, 0.0, 10.0, -10.0])
    person = np.c_[2 * np.cos(ang), 2 * np.sin(ang)]
    m = compute_metrics(_log(np.zeros((4, 3)), person), "s", "c", 3)
    assert m.steps == 3  # the reset record is excluded
    assert m.dtheta_mean_deg == pytest.approx(0.0, abs=1e-9)
    assert m.dtheta_mae_deg == pytest.approx(20 / 3)
    assert m.dtheta_rmse_deg == pytest.approx(math.sqrt(200 / 3))
    assert m.dtheta_std_deg == pytest.approx(math.sqrt(200 / 3))
    assert m.min_person_distance_m == pytest.approx(2.0)
    assert m.in_view_fraction == 1.0 and m.wall_collisions == 0 and m.person_contacts == 0


def test_summary_means_over_runs() -> None:
    person = np.array([[2.0, 0.0], [2.0, 0.0], [0.0, 2.0]])
    a = compute_metrics(_log(np.zeros((3, 3)), person), "s1", "omni", 0)
    b = compute_metrics(_log(np.zeros((3, 3)), person * 2), "s1", "omni", 1)
    (row,) = summarise([a, b])
    assert row["runs"] == 2
    assert row["dtheta_mae_deg"] == pytest.approx(45.0)
    assert row["mean_person_distance_m"] == pytest.approx((2.0 + 4.0) / 2)
