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


def test_uwb_bearing_has_the_noise_of_its_positions() -> None:
    from rldwa.eval.metrics import uwb_bearing

    n = 20001  # 1000 s at 20 Hz: 10,000 UWB samples
    t = np.arange(n) * 0.05
    robot = np.zeros((n, 3))
    person = np.tile([2.0, 0.0], (n, 1))  # dead ahead: exact dtheta = 0
    log = {"t": t, "robot": robot, "person": person, "person_heading": np.zeros(n)}
    b = uwb_bearing(log, np.random.default_rng(0), tag_offset=0.0)
    assert len(b) == pytest.approx(10_000, abs=2)
    # two positions with sigma 0.1 m per axis, 2 m apart: sigma_bearing ~ sqrt(2) 0.1 / 2
    assert np.std(b) == pytest.approx(math.sqrt(2) * 0.1 / 2.0, rel=0.08)
    off = uwb_bearing(log, np.random.default_rng(1), sigma=0.0, tag_offset=0.2)
    assert np.all(np.abs(off) <= math.asin(0.2 / 2.0) + 1e-9)  # the held tag: up to 5.7 deg
    assert np.ptp(off) < 1e-12                                   # fixed in the body frame


def test_metrics_carry_profile_and_uwb_keys() -> None:
    n = 41
    ang = np.radians(np.full(n, 5.0))
    person = np.c_[2 * np.cos(ang), 2 * np.sin(ang)]
    log = _log(np.zeros((n, 3)), person)
    log["t"] = np.arange(n) * 0.05
    log["person_heading"] = np.zeros(n)
    m = compute_metrics(log, "s", "c", 3, profile="real")
    again = compute_metrics(log, "s", "c", 3, profile="real")
    assert m.profile == "real" and m == again               # seeded by the run's seed
    assert m.dtheta_mae_deg == pytest.approx(5.0)
    assert math.isfinite(m.dtheta_uwb_mae_deg) and m.dtheta_uwb_mae_deg != m.dtheta_mae_deg
    (row,) = summarise([m])
    assert row["profile"] == "real" and "dtheta_uwb_rmse_deg" in row


def test_markdown_tables_have_as_many_cells_in_every_row_as_in_the_header() -> None:
    """A '|' inside a header cell (``mean |d omega|``) splits the column in a paper's table."""
    from rldwa.eval.sweep import format_sweep
    from rldwa.scale.sweep import seed_table

    row = {"value": 0.1, "controller": "omni-rl", "dtheta_mae_deg": 1.0,
           "dtheta_uwb_mae_deg": 2.0, "mean_abs_domega": 0.01, "in_view_fraction": 1.0,
           "wall_collisions": 0.0, "person_contacts": 0.0}
    seeds = [{"seed": 0, "steps": 100, "resumed_from": 0, "wall_time_s": 5.0,
              "dtheta_mae_deg": 1.0, "domega_abs_mean": 0.01, "val_reward": -1.0}]
    for text in (format_sweep([row], "perception.latency_s"), seed_table(seeds)):
        lines = [ln for ln in text.splitlines() if ln.startswith("|")]
        cells = {ln.count("|") for ln in lines}
        assert len(lines) >= 3 and len(cells) == 1, text
