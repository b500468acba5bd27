"""PersonFollower: safety watchdog, search behaviour, closed-loop following."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rldwa.config import Config
from rldwa.control.follower import FollowerInput, PersonFollower
from rldwa.control.target import TargetEstimator
from rldwa.types import STOP, LaserScan, Odometry, PersonMeasurement
from rldwa.world.grid import OccupancyGrid


def _scan(t: float, r: float = 3.0) -> LaserScan:
    n = 360
    return LaserScan(np.full(n, r), -math.pi, 2 * math.pi / n, 0.15, 12.0, t)


@pytest.fixture
def room() -> OccupancyGrid:
    g = OccupancyGrid.empty((8.0, 6.0), 0.05)
    for a, b in [((0, 0), (8, 0)), ((8, 0), (8, 6)), ((8, 6), (0, 6)), ((0, 6), (0, 0))]:
        g.add_wall(a, b, 0.1)
    return g


def _inp(t: float, person: tuple[float, float] | None, pose=(2.0, 3.0, 0.0)) -> FollowerInput:
    odom = Odometry(*pose, stamp=t)
    meas = None if person is None else PersonMeasurement(person[0], person[1], t)
    return FollowerInput(t, odom, _scan(t), meas)


def test_follows_a_visible_person_and_turns_toward_them(room: OccupancyGrid) -> None:
    f = PersonFollower(room, Config(), "omni")
    out = f.step(_inp(0.0, (5.0, 4.0)))
    assert out.mode == "follow"
    assert out.command.vx > 0.0  # toward the person, who is ahead and to the left
    assert out.command.omega > 0.0


def test_stale_missing_or_nan_inputs_stop(room: OccupancyGrid) -> None:
    f = PersonFollower(room, Config(), "omni")
    stale = Config().follow.stale_timeout
    cases = [
        FollowerInput(1.0, None, _scan(1.0), None),
        FollowerInput(1.0, Odometry(2.0, 3.0, 0.0, stamp=1.0), None, None),
        FollowerInput(5.0, Odometry(2.0, 3.0, 0.0, stamp=5.0 - 2 * stale), _scan(5.0), None),
        FollowerInput(5.0, Odometry(2.0, 3.0, 0.0, stamp=5.0), _scan(5.0 - 2 * stale), None),
        FollowerInput(1.0, Odometry(float("nan"), 3.0, 0.0, stamp=1.0), _scan(1.0), None),
        FollowerInput(float("nan"), Odometry(2.0, 3.0, 0.0), _scan(0.0), None),
    ]
    for inp in cases:
        f.step(_inp(inp.time if math.isfinite(inp.time) else 0.0, (5.0, 3.0)))
        out = f.step(inp)
        assert out.command == STOP and out.mode == "stop" and out.reason


def test_search_at_the_last_seen_place_rotates_toward_last_side(room: OccupancyGrid) -> None:
    cfg = Config()
    f = PersonFollower(room, cfg, "omni")
    f.step(_inp(0.0, (2.3, 3.8)))  # seen to the left, within the truncate distance
    t = cfg.follow.detection_timeout + 0.1
    out = f.step(_inp(t, None))
    assert out.mode == "search"
    assert out.command.vx == 0.0 and out.command.vy == 0.0
    assert out.command.omega == pytest.approx(cfg.follow.search_omega)
    f.reset()
    f.step(_inp(0.0, (2.3, 2.2)))  # seen to the right
    assert f.step(_inp(t, None)).command.omega == pytest.approx(-cfg.follow.search_omega)


def test_lost_person_far_away_is_searched_where_last_seen(room: OccupancyGrid) -> None:
    cfg = Config()
    f = PersonFollower(room, cfg, "diff")
    f.step(_inp(0.0, (6.5, 3.0)))  # 4.5 m ahead, then gone
    out = f.step(_inp(cfg.follow.detection_timeout + 0.5, None))
    assert out.mode == "search" and "last seen" in out.reason
    assert out.command.vx > 0.0


def test_briefly_unseen_person_is_still_followed(room: OccupancyGrid) -> None:
    f = PersonFollower(room, Config(), "omni")
    f.step(_inp(0.0, (6.0, 3.0)))
    out = f.step(_inp(0.5, None))
    assert out.mode == "follow" and out.command.vx > 0.0


def test_never_seen_searches(room: OccupancyGrid) -> None:
    out = PersonFollower(room, Config(), "diff").step(_inp(0.0, None))
    assert out.mode == "search" and out.command.vx == 0.0 and out.command.omega != 0.0


def test_diff_drive_never_commands_vy(room: OccupancyGrid) -> None:
    f = PersonFollower(room, Config(), "diff")
    for k in range(10):
        out = f.step(_inp(0.05 * k, (5.0, 1.0)))
        assert out.command.vy == 0.0


@settings(max_examples=40, deadline=None)
@given(
    ranges=st.lists(
        st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.just(0.0),
                  st.floats(-1, 0.2)),
        min_size=0, max_size=360,
    ),
    px=st.one_of(st.floats(-20, 20), st.just(float("nan"))),
    py=st.one_of(st.floats(-20, 20), st.just(float("inf"))),
)
def test_command_always_finite_and_within_limits(ranges, px, py) -> None:
    cfg = Config()
    g = OccupancyGrid.empty((8.0, 6.0), 0.05)
    f = PersonFollower(g, cfg, "omni")
    n = len(ranges)
    scan = LaserScan(np.asarray(ranges, float), -math.pi, 2 * math.pi / max(n, 1), 0.15, 12.0, 0.0)
    out = f.step(FollowerInput(0.0, Odometry(4.0, 3.0, 0.0), scan,
                               PersonMeasurement(px, py, 0.0)))
    c = out.command
    assert all(math.isfinite(v) for v in c)
    assert abs(c.vx) <= cfg.robot.max_vx and abs(c.vy) <= cfg.robot.max_vy
    assert abs(c.omega) <= cfg.robot.max_omega


def test_target_estimator_predicts_then_holds() -> None:
    est = TargetEstimator(predict_horizon=1.0)
    for k in range(20):
        est.update(PersonMeasurement(0.5 * 0.1 * k, 0.0, 0.1 * k))  # 0.5 m/s along x
    e = est.estimate(1.9)
    assert e is not None and e.vx == pytest.approx(0.5, abs=0.05)
    far = est.estimate(1.9 + 5.0)
    assert far.x == pytest.approx(0.95 + 0.5 * 1.0, abs=0.1)  # extrapolated 1 s, then held
    assert far.age == pytest.approx(5.0)
    est.update(PersonMeasurement(float("nan"), 0.0, 8.0))  # ignored
    assert est.estimate(8.0).age == pytest.approx(6.1)


def test_a_single_false_detection_after_a_loss_is_not_taken_for_the_person() -> None:
    est = TargetEstimator(predict_horizon=1.0)
    for k in range(10):
        est.update(PersonMeasurement(0.1 * k, 0.0, 0.1 * k))
    est.update(PersonMeasurement(4.0, 3.0, 6.0))  # a phantom 5 s after the last sighting
    assert est.estimate(6.0).x < 2.0
    est.update(PersonMeasurement(0.0, 3.0, 20.0))  # a stale phantom does not confirm another
    est.update(PersonMeasurement(4.0, 3.0, 25.0))
    assert est.estimate(25.0).x < 2.0
    est.update(PersonMeasurement(4.1, 3.0, 25.1))  # the person, seen twice: found again
    e = est.estimate(25.1)
    assert e.x == pytest.approx(4.1) and e.age == 0.0
