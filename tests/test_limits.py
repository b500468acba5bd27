"""KinematicLimits: from RobotConfig, the dynamic window, the executed yaw rate, the clamp."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rldwa.config import Config, RobotConfig, merge_config
from rldwa.control.follower import PersonFollower
from rldwa.limits import KinematicLimits
from rldwa.types import STOP, Command
from rldwa.world.grid import OccupancyGrid


def test_from_robot_omni_and_diff() -> None:
    r = RobotConfig(max_vx=0.5, max_vy=0.4, max_omega=1.2, acc_lin=2.0, acc_ang=3.0)
    omni = KinematicLimits.from_robot(r)
    assert (omni.min_vx, omni.max_vx, omni.max_vy, omni.max_omega) == (-0.5, 0.5, 0.4, 1.2)
    assert omni.holonomic
    diff = KinematicLimits.from_robot(r, holonomic=False)
    assert (diff.min_vx, diff.max_vy) == (0.0, 0.0) and not diff.holonomic


def test_window_and_executed_omega() -> None:
    lim = KinematicLimits.from_robot(RobotConfig())  # acc 1.5 m/s^2, 3 rad/s^2; |omega| <= 1.5
    win = lim.window(np.array([0.3, np.nan, 1.49]), 0.05)
    np.testing.assert_allclose(win, [[0.225, 0.375], [-0.075, 0.075], [1.34, 1.5]])
    assert lim.executed_omega(1.49, -1.0, 0.05) == pytest.approx(1.34)
    assert lim.executed_omega(0.0, 0.1, 0.05) == pytest.approx(0.1)
    assert lim.executed_omega(0.0, math.nan, 0.05) == 0.0
    assert lim.executed_omega(math.inf, 5.0, 0.05) == pytest.approx(0.15)


@settings(max_examples=80, deadline=None)
@given(st.tuples(*[st.floats(allow_nan=True, allow_infinity=True)] * 3), st.booleans())
def test_clamp_is_within_limits_or_a_stop(vals: tuple[float, float, float], hol: bool) -> None:
    lim = KinematicLimits.from_robot(RobotConfig(), holonomic=hol)
    out = lim.clamp(Command(*vals))
    if not all(math.isfinite(v) for v in vals):
        assert out == STOP
        return
    assert lim.min_vx <= out.vx <= lim.max_vx
    assert abs(out.vy) <= lim.max_vy and (hol or out.vy == 0.0)
    assert abs(out.omega) <= lim.max_omega
    if lim.min_vx <= vals[0] <= lim.max_vx:
        assert out.vx == vals[0]  # inside: unchanged


def test_one_source_of_truth_for_the_yaw_rate_limit() -> None:
    cfg = merge_config(Config(), {"robot": {"max_omega": 0.9}})
    grid = OccupancyGrid.empty((4.0, 4.0), 0.1)
    f = PersonFollower(grid, cfg, "omni")
    assert f.limits is f.navigator.limits is f.navigator.dwa.limits
    assert f.limits.max_omega == 0.9 and f.heading.max_omega == 0.9  # type: ignore[attr-defined]
    assert f.navigator.dwa.generator.window(np.zeros(3))[2, 1] == pytest.approx(0.15)
    assert f.limits.clamp(Command(0.0, 0.0, 2.0)).omega == 0.9
