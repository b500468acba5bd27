"""The follower's watchdog under fuzzed sensor input: future, stale, repeating and broken stamps.

A sequence of :class:`FollowerInput` is driven through one :class:`PersonFollower`. The test's own
oracle (:func:`_unusable`, written from the specification of :mod:`rldwa.control.watchdog`, not
by calling it) says which inputs are unusable; every one must give exactly zero velocity and mode
``stop`` in the same step, and every command must be finite and within the limits.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rldwa.config import Config
from rldwa.control.follower import FollowerInput, PersonFollower
from rldwa.types import STOP, LaserScan, Odometry, PersonMeasurement
from rldwa.world.grid import OccupancyGrid

CFG = Config()
STALE = CFG.follow.stale_timeout
SKEW = CFG.follow.clock_skew
NAN, INF = math.nan, math.inf

# Benign variation (usable) and faults (unusable), drawn separately so that about half the steps
# are usable. Stamp offsets are ahead of (+) or behind (-) the clock, s.
GOOD_OFFSETS: Sequence[float] = (0.0, 0.0, -0.05, -0.3, -0.49, 0.05, 0.099)
BAD_OFFSETS: Sequence[float] = (-0.51, -2.0, 0.11, 0.5, 9.5, 2.0**62 / 1e9, -1e5, NAN, INF, -INF)
CLOCK_STEPS: Sequence[float] = (0.05,) * 12 + (0.0, 0.0, 0.2, 1.0, -0.3, -5.0)
GOOD_TWISTS: Sequence[float] = (0.0, 0.3, -0.6, 5.0)
GOOD_SCANS = ("normal", "normal", "normal", "all_inf", "neg_inf", "mixed_nan", "inf_range_max",
              "single")
BAD_SCANS = ("all_nan", "out_of_range", "empty", "nan_angle", "nan_increment", "zero_increment",
             "nan_range_min")
GOOD_PERSON = ("none", "fresh", "fresh", "repeat", "old", "huge_xy")
BAD_PERSON = ("nan_xy", "inf_y", "future", "far_future", "nan_stamp")
FAULTS = ("odom_stamp", "scan_stamp", "twist", "pose", "scan", "person", "time", "no_odom",
          "no_scan")


class Draw:
    """Where the fuzzer's choices come from: hypothesis (``data.draw``) or a NumPy generator."""

    def __init__(self, pick: Callable[[Sequence[Any]], Any],
                 uniform: Callable[[float, float], float]) -> None:
        self.pick, self.uniform = pick, uniform


def _scan(kind: str, stamp: float, u: Callable[[float, float], float]) -> LaserScan:
    n = 360
    r = np.full(n, u(0.5, 6.0))
    a0, inc, rmin, rmax = -math.pi, 2 * math.pi / n, 0.15, 12.0
    if kind == "all_inf":
        r[:] = INF
    elif kind == "neg_inf":
        r[::7] = -INF
    elif kind == "all_nan":
        r[:] = NAN
    elif kind == "out_of_range":
        r[:] = 50.0
        r[::2] = 0.0
    elif kind == "empty":
        r = np.empty(0)
    elif kind == "nan_angle":
        a0 = NAN
    elif kind == "nan_increment":
        inc = NAN
    elif kind == "zero_increment":
        inc = 0.0
    elif kind == "mixed_nan":
        r[::3] = NAN
    elif kind == "inf_range_max":
        rmax = INF
    elif kind == "nan_range_min":
        rmin = NAN
    elif kind == "single":
        r = np.array([2.0])
    return LaserScan(r, a0, inc, rmin, rmax, stamp)


def _unusable(inp: FollowerInput) -> bool:
    """The specification of an unusable input, independent of the implementation."""
    now = inp.time
    if not math.isfinite(now) or inp.odom is None or inp.scan is None:
        return True

    def bad_stamp(s: float) -> bool:
        return not math.isfinite(s) or now - s > STALE or s - now > SKEW

    o = inp.odom
    if not np.isfinite([o.x, o.y, o.theta, o.vx, o.vy, o.omega]).all() or bad_stamp(o.stamp):
        return True
    s = inp.scan
    if bad_stamp(s.stamp) or len(s.ranges) == 0:
        return True
    if not np.isfinite([s.angle_min, s.angle_increment, s.range_min]).all():
        return True
    if math.isnan(s.range_max) or (len(s.ranges) > 1 and s.angle_increment == 0.0):
        return True
    r = np.asarray(s.ranges)
    with np.errstate(invalid="ignore"):
        if not (np.isinf(r) | ((r >= s.range_min) & (r <= s.range_max))).any():
            return True
    p = inp.person
    if p is not None:
        if not (math.isfinite(p.x) and math.isfinite(p.y) and math.isfinite(p.stamp)):
            return True
        if p.stamp - now > SKEW:
            return True
    return False


def _sequence(d: Draw, n: int) -> list[FollowerInput]:
    t = 10.0
    last_person = PersonMeasurement(5.0, 3.0, t)
    seq = []
    x, y, th = d.uniform(1.0, 7.0), d.uniform(1.0, 5.0), d.uniform(-3.0, 3.0)
    for _ in range(n):
        t += d.pick(CLOCK_STEPS)
        # the robot drifts (a jump every 20 steps or so): replanning stays occasional
        if d.pick(range(20)) == 0:
            x, y = d.uniform(1.0, 7.0), d.uniform(1.0, 5.0)
        x = min(max(x + d.uniform(-0.03, 0.03), 0.5), 7.5)
        y = min(max(y + d.uniform(-0.03, 0.03), 0.5), 5.5)
        th += d.uniform(-0.1, 0.1)
        faults = {d.pick(FAULTS), d.pick(FAULTS)} if d.pick((0, 1)) else set()

        def choose(kind: str, good: Sequence[Any], bad: Sequence[Any],
                   faults: set[str] = faults) -> Any:
            return d.pick(bad) if kind in faults else d.pick(good)

        twist = [choose("twist" if i == 0 else "", GOOD_TWISTS, (NAN, INF, -INF))
                 for i in range(3)]
        odom = Odometry(x, y, th,
                        *d.pick([twist, twist[::-1]]),
                        t + choose("odom_stamp", GOOD_OFFSETS, BAD_OFFSETS))
        if "pose" in faults:
            odom = odom._replace(**{d.pick(("x", "y", "theta")): d.pick((NAN, INF, -INF))})
        scan = _scan(choose("scan", GOOD_SCANS, BAD_SCANS),
                     t + choose("scan_stamp", GOOD_OFFSETS, BAD_OFFSETS), d.uniform)
        kind = choose("person", GOOD_PERSON, BAD_PERSON)
        person = {
            "none": None,
            "fresh": PersonMeasurement(last_person.x + d.uniform(-0.05, 0.05),
                                       last_person.y + d.uniform(-0.05, 0.05), t),
            "repeat": last_person,
            "old": PersonMeasurement(d.uniform(0.5, 7.5), d.uniform(0.5, 5.5), t - 3.0),
            "huge_xy": PersonMeasurement(1e300, -1e300, t),
            "nan_xy": PersonMeasurement(NAN, 3.0, t),
            "inf_y": PersonMeasurement(2.0, INF, t),
            "future": PersonMeasurement(5.0, 3.0, t + 0.5),
            "far_future": PersonMeasurement(5.0, 3.0, t + 2.0**62 / 1e9),
            "nan_stamp": PersonMeasurement(5.0, 3.0, NAN),
        }[kind]
        if person is not None and kind != "repeat":
            last_person = person
        now = d.pick((NAN, INF, -INF)) if "time" in faults else t
        seq.append(FollowerInput(now, None if "no_odom" in faults else odom,
                                 None if "no_scan" in faults else scan, person))
    return seq


def _room() -> OccupancyGrid:
    g = OccupancyGrid.empty((8.0, 6.0), 0.05)
    for a, b in [((0, 0), (8, 0)), ((8, 0), (8, 6)), ((8, 6), (0, 6)), ((0, 6), (0, 0))]:
        g.add_wall(a, b, 0.1)
    g.add_rect(3.5, 2.5, 4.0, 3.5)
    return g


ROOM = _room()


def _drive(follower: PersonFollower, seq: Sequence[FollowerInput]) -> tuple[int, int]:
    """Step ``seq``; check every output. Returns (steps, unusable steps)."""
    r = follower.config.robot
    bad = 0
    for inp in seq:
        out = follower.step(inp)
        c = out.command
        assert all(math.isfinite(v) for v in c), (inp, out)
        assert abs(c.vx) <= r.max_vx and abs(c.vy) <= r.max_vy and abs(c.omega) <= r.max_omega
        if follower.drive == "diff":
            assert c.vy == 0.0
        if _unusable(inp):
            bad += 1
            assert c == STOP and out.mode == "stop" and out.reason, (inp, out)
            assert all(math.copysign(1.0, v) > 0 for v in c)  # exactly +0.0, no -0.0
        else:
            assert out.mode in ("follow", "search"), (inp, out)
    return len(seq), bad


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data(), drive=st.sampled_from(["omni", "diff", "omni-dwa"]),
       n=st.integers(1, 10))
def test_fuzzed_inputs_give_finite_limited_commands_and_stop_when_unusable(data, drive, n):
    d = Draw(lambda xs: data.draw(st.sampled_from(list(xs))),
             lambda lo, hi: data.draw(st.floats(lo, hi)))
    _drive(PersonFollower(ROOM, CFG, drive), _sequence(d, n))


def _ok(t: float, person: bool = True, scan: str = "normal") -> FollowerInput:
    return FollowerInput(t, Odometry(2.0, 3.0, 0.0, stamp=t), _scan(scan, t, lambda a, b: 3.0),
                         PersonMeasurement(5.0, 4.0, t) if person else None)


@pytest.mark.parametrize("drive", ["omni", "diff"])
def test_frozen_sensors_stamped_ahead_stop_within_one_cycle(drive: str) -> None:
    """The replay case: sensors stamped 9.5 s ahead and then silent must not keep driving."""
    f = PersonFollower(ROOM, CFG, drive)
    assert f.step(_ok(10.0)).mode == "follow"
    frozen = _ok(19.5)  # stamps 9.5 s ahead of the clock
    for k in range(5):
        out = f.step(frozen._replace(time=10.05 + 0.05 * k))
        assert out.command == STOP and out.mode == "stop" and "future" in out.reason


def test_small_clock_skew_is_tolerated_and_repeats_go_stale() -> None:
    f = PersonFollower(ROOM, CFG, "omni")
    inp = _ok(10.0)
    assert f.step(inp._replace(time=10.0 - 0.5 * SKEW)).mode == "follow"
    outs = [f.step(inp._replace(time=10.0 + 0.05 * k)) for k in range(1, 15)]
    modes = [o.mode for o in outs]
    k_stale = next(i for i, m in enumerate(modes) if m == "stop")
    assert 0.05 * (k_stale + 1) > STALE - 1e-9 and "stale" in outs[k_stale].reason
    assert set(modes[k_stale:]) == {"stop"}


def test_a_repeated_person_measurement_does_not_refresh_the_person() -> None:
    f = PersonFollower(ROOM, CFG, "omni")
    seen = PersonMeasurement(5.0, 4.0, 10.0)
    for k in range(int(CFG.follow.detection_timeout / 0.05) + 5):
        t = 10.0 + 0.05 * k
        out = f.step(_ok(t)._replace(person=seen))
    assert out.mode == "search" and out.target.age > CFG.follow.detection_timeout


@pytest.mark.parametrize("scan,usable", [("all_inf", True), ("neg_inf", True),
                                         ("all_nan", False), ("nan_angle", False),
                                         ("out_of_range", False), ("empty", False)])
def test_rep117_scans(scan: str, usable: bool) -> None:
    assert usable == (scan in ("all_inf", "neg_inf"))
    f = PersonFollower(ROOM, CFG, "omni")
    out = f.step(_ok(10.0, scan=scan))
    if scan == "all_inf":
        assert out.mode == "follow" and out.command.vx > 0.0  # open space: drive on the map
    elif scan == "neg_inf":  # REP 117 -inf: something closer than range_min, i.e. touching
        assert out.mode == "follow" and out.command.vx == 0.0 == out.command.vy
        assert out.reason == "no_admissible"
    else:
        assert out.command == STOP and out.mode == "stop" and "scan" in out.reason


@pytest.mark.parametrize("field,value,words", [("vx", NAN, "twist"), ("omega", INF, "twist"),
                                               ("stamp", 10.5, "future")])
def test_bad_odometry_stops_and_says_why(field: str, value: float, words: str) -> None:
    f = PersonFollower(ROOM, CFG, "omni")
    f.step(_ok(9.95))
    inp = _ok(10.0)
    out = f.step(inp._replace(odom=inp.odom._replace(**{field: value})))
    assert out.command == STOP and out.mode == "stop" and words in out.reason


@pytest.mark.slow
def test_100k_fuzzed_steps() -> None:
    """100,000 fuzzed steps (three drives), every output checked; prints the figures."""
    rng = np.random.default_rng(20261215)
    d = Draw(lambda xs: xs[int(rng.integers(len(xs)))], lambda lo, hi: float(rng.uniform(lo, hi)))
    total = bad = 0
    t0 = time.perf_counter()
    while total < 100_000:
        drive = ("omni", "diff", "omni-dwa")[total // 100 % 3]
        n, b = _drive(PersonFollower(ROOM, CFG, drive), _sequence(d, 100))
        total, bad = total + n, bad + b
        if total % 10_000 == 0:
            print(f"{total} steps, {bad} unusable, {time.perf_counter() - t0:.0f} s", flush=True)
    wall = time.perf_counter() - t0
    print(f"\n{total} fuzzed follower steps, {bad} unusable -> all stop, {wall:.0f} s")
    assert total == 100_000 and 0 < bad < total
