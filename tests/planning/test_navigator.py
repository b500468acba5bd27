"""Navigator: bad sensor input never gives an unsafe command; arrival; replanning."""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import worlds
from rldwa.config import Config
from rldwa.planning.navigator import Navigator
from rldwa.types import Command, LaserScan, Odometry
from rldwa.world.grid import OccupancyGrid

CFG = Config()
R = CFG.robot


def _box() -> OccupancyGrid:
    return worlds.box_world()


@cache
def _nav(drive: str) -> Navigator:
    return Navigator(_box(), CFG, drive)


def _true_scan(grid: OccupancyGrid, x: float, y: float, th: float) -> LaserScan:
    angles = -math.pi + 2 * math.pi / 360 * np.arange(360)
    r = grid.cast_rays(x, y, angles + th, 12.0)
    return LaserScan(np.asarray(r), -math.pi, 2 * math.pi / 360, 0.15, 12.0)


def _within_limits(cmd: Command, drive: str) -> bool:
    ok = all(math.isfinite(v) for v in cmd)
    ok &= abs(cmd.vx) <= R.max_vx + 1e-12 and abs(cmd.omega) <= R.max_omega + 1e-12
    ok &= abs(cmd.vy) <= R.max_vy + 1e-12
    if drive == "diff":
        ok &= cmd.vy == 0.0 and cmd.vx >= 0.0
    return bool(ok)


bad_float = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([math.nan, math.inf, -math.inf, -1.0, 0.0, 0.1, 0.149]),
    st.floats(0.15, 12.0),
)
scans = st.one_of(
    st.lists(bad_float, min_size=0, max_size=360),
    st.integers(0, 360).map(lambda n: [0.0] * n),  # all-zero
    st.just([]),  # empty
)


@pytest.mark.parametrize("drive", ["omni", "omni-dwa", "diff"])
@settings(max_examples=60, deadline=None)
@given(ranges=scans, use_true=st.booleans(), odom=st.tuples(*[bad_float] * 6),
       good_pose=st.booleans(), omega=st.one_of(st.none(), bad_float))
def test_bad_input_gives_finite_limited_command(drive, ranges, use_true, odom, good_pose,
                                                omega) -> None:
    nav = _nav(drive)
    nav.reset()
    pose = (1.0, 1.0, 0.3) if good_pose else tuple(odom[:3])
    vel = tuple(min(max(v, -0.6), 0.6) if math.isfinite(v) else v for v in odom[3:])
    o = Odometry(*pose, *vel, stamp=0.0)
    r = np.array(ranges, dtype=float)
    if use_true and r.size == 0:
        scan = _true_scan(nav.costmap.grid, 1.0, 1.0, 0.3)
    else:
        scan = LaserScan(r, -math.pi, 2 * math.pi / max(len(r), 1), 0.15, 12.0)
    out = nav.compute(0.0, o, scan, np.array([4.5, 3.0]), omega=omega)
    if drive == "omni":  # the heading controller's omega, carried as is (the follower clamps it)
        w = 0.0 if omega is None or not math.isfinite(omega) else omega
        assert out.command.omega in (0.0, w), out
        assert _within_limits(out.command._replace(omega=0.0), drive), out
    else:  # the DWA's omega: inside the dynamic window
        assert _within_limits(out.command, drive), out
    with np.errstate(invalid="ignore"):
        n_valid = int(np.sum(np.isinf(r) | (np.isfinite(r) & (r >= 0.15) & (r <= 12.0)))) if not (
            use_true and r.size == 0) else 360  # REP 117: +-inf beams are usable
    pose_ok = all(math.isfinite(v) for v in o[:6])
    if not pose_ok or n_valid == 0:
        assert out.command == Command(0.0, 0.0, 0.0), out.status
        assert out.status in ("invalid_odometry", "no_scan")


def test_nan_goal_and_arrival() -> None:
    nav = _nav("omni")
    nav.reset()
    scan = _true_scan(nav.costmap.grid, 1.0, 1.0, 0.0)
    o = Odometry(1.0, 1.0, 0.0, 0.2, 0.0, 0.0)
    out = nav.compute(0.0, o, scan, np.array([np.nan, 1.0]), omega=0.4)
    assert out.status == "invalid_goal" and out.command == Command(0.0, 0.0, 0.0)
    out = nav.compute(0.0, o, scan, np.array([1.9, 1.2]), omega=0.4)  # 0.92 m, line of sight
    assert out.status == "arrived"
    assert out.command == Command(0.0, 0.0, 0.4)  # omni keeps the heading controller's omega
    diff = _nav("diff")
    diff.reset()
    out = diff.compute(0.0, o, scan, np.array([1.0, 1.9]))  # to the left
    assert out.status == "arrived" and out.command.vx == 0.0 and out.command.omega > 0.0
    # close but behind the block: not arrived (no line of sight), it plans around
    o2 = Odometry(2.2, 2.0, 0.0)
    scan2 = _true_scan(nav.costmap.grid, 2.2, 2.0, 0.0)
    nav.reset()
    out = nav.compute(0.0, o2, scan2, np.array([3.9, 2.0]))
    assert out.status != "arrived"


def test_omni_dwa_drive_uses_the_dwa_omega() -> None:
    nav = _nav("omni-dwa")
    nav.reset()
    o = Odometry(1.0, 1.0, 0.0, 0.2, 0.0, 0.0)
    scan = _true_scan(nav.costmap.grid, 1.0, 1.0, 0.0)
    out = nav.compute(0.0, o, scan, np.array([1.0, 3.5]), omega=-1.2)  # goal to the left
    assert out.status == "ok" and out.dwa is not None
    assert out.command == Command(*out.dwa.twists[out.dwa.best_index])  # vx, vy, omega: the DWA's
    assert out.command.omega > 0.0  # turns toward the path, not the ignored -1.2
    nav.reset()
    out = nav.compute(0.0, o, scan, np.array([1.0, 1.9]), omega=-1.2)  # arrived, person left
    assert out.status == "arrived" and out.command.vx == 0.0 and out.command.omega > 0.0
    with pytest.raises(ValueError, match="omni-dwa"):
        Navigator(_box(), CFG, "tank")


def test_replanning_rate_and_goal_jump() -> None:
    nav = _nav("omni")
    nav.reset()
    o = Odometry(1.0, 1.0, 0.0)
    scan = _true_scan(nav.costmap.grid, 1.0, 1.0, 0.0)
    goal = np.array([5.0, 3.0])
    first = nav.compute(0.0, o, scan, goal)
    assert first.status == "ok" and first.plan is not None and first.plan.ok
    again = nav.compute(0.5, o, scan, goal + np.array([0.1, 0.0]))  # small shift, within the period
    assert again.plan is first.plan
    moved = nav.compute(0.6, o, scan, goal + np.array([0.0, -0.7]))  # moved > 0.5 m: replan at once
    assert moved.plan is not first.plan
    later = nav.compute(1.7, o, scan, goal + np.array([0.0, -0.7]))  # 1 Hz
    assert later.plan is not moved.plan
    # truncated 1 m before the goal, and pruned to the robot
    assert np.hypot(*(later.path[-1, :2] - (goal + np.array([0.0, -0.7])))) >= 1.0 - 1e-9
    assert np.hypot(*(later.path[0, :2] - [1.0, 1.0])) < 0.1


def test_unreachable_goal_stops() -> None:
    nav = _nav("diff")
    nav.reset()
    o = Odometry(1.0, 1.0, 0.0, 0.3, 0.0, 0.0)
    out = nav.compute(0.0, o, _true_scan(nav.costmap.grid, 1.0, 1.0, 0.0), np.array([9.0, 9.0]))
    assert out.status == "no_path" and out.command == Command(0.0, 0.0, 0.0)
