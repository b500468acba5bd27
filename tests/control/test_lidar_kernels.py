"""The compiled LiDAR-people kernels equal their NumPy references to the bit."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from rldwa.control import lidar_kernels
from rldwa.control.lidar_people import LidarPeopleTracker, scan_segments
from rldwa.types import LaserScan

_RANGE = st.one_of(st.floats(-1.0, 8.0), st.sampled_from([math.inf, -math.inf, math.nan]))


@settings(max_examples=80, deadline=None)
@given(
    r_old=arrays(np.float64, st.integers(1, 90), elements=_RANGE),
    pts=arrays(np.float64, st.tuples(st.integers(0, 40), st.just(2)),
               elements=st.floats(-6.0, 6.0)),
    pose=st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(-4, 4)),
    full=st.booleans(),
)
def test_free_before_equals_its_reference(r_old, pts, pose, full) -> None:
    n = len(r_old)
    inc = 2.0 * math.pi / n if full else math.radians(1.0)
    tr = LidarPeopleTracker()
    tr._past.append((0.0, pose, LaserScan(r_old, -math.pi, inc, 0.15, 8.0, 0.0)))
    got = tr._free_before(np.ascontiguousarray(pts), 1.0)
    want = tr._free_before_reference(np.ascontiguousarray(pts), 1.0)
    assert got.dtype == np.bool_ and np.array_equal(got, want)


@settings(max_examples=80, deadline=None)
@given(
    pts=arrays(np.float64, st.tuples(st.integers(0, 40), st.just(2)),
               elements=st.one_of(st.floats(-1e6, 1e6), st.sampled_from([0.0, -0.0, 1e-300]))),
    x=st.floats(-1e3, 1e3), y=st.floats(-1e3, 1e3),
)
def test_offsets_equal_numpy(pts, x, y) -> None:
    dx, dy, rng = lidar_kernels.offsets(np.ascontiguousarray(pts), x, y)
    d = pts - np.array([x, y])
    assert np.array_equal(dx, d[:, 0]) and np.array_equal(dy, d[:, 1])
    assert np.array_equal(rng, np.hypot(d[:, 0], d[:, 1]))
    b = np.arctan2(dy, dx)
    ang = np.empty(len(b))
    for i, v in enumerate(b):  # free_before_bearing's subtraction, against NumPy's
        ang[i] = (v - 0.7) - (-math.pi)
    assert np.array_equal(ang, np.arctan2(d[:, 1], d[:, 0]) - 0.7 - (-math.pi))


def test_free_before_with_both_lags_equals_its_reference(rng) -> None:
    tr = LidarPeopleTracker(lag=0.3, long_lag=1.0)
    n = 360
    for k, t in enumerate((0.0, 0.5, 0.9)):
        r_old = rng.uniform(0.2, 6.0, n)
        r_old[rng.integers(0, n, 20)] = math.inf
        r_old[rng.integers(0, n, 5)] = -math.inf
        pose = (0.1 * k, -0.05 * k, 0.2 * k)
        tr._past.append((t, pose, LaserScan(r_old, -math.pi, 2 * math.pi / n, 0.15, 8.0, t)))
    pts = np.ascontiguousarray(rng.uniform(-4, 4, (300, 2)))
    for t in (1.0, 1.25, 1.6, 2.5):
        got = tr._free_before(pts, t)
        assert np.array_equal(got, tr._free_before_reference(pts, t))
    assert tr._free_before(pts, 1.25).any()
    assert not tr._free_before(np.empty((0, 2)), 1.25).size


@settings(max_examples=80, deadline=None)
@given(pts=arrays(np.float64, st.tuples(st.integers(0, 30), st.just(2)),
                  elements=st.floats(-1.0, 1.0)),
       gap=st.floats(0.01, 0.8), moving=st.integers(0, 2**30))
def test_segment_runs_and_their_stats_equal_the_numpy_segments(pts, gap, moving) -> None:
    m = len(pts)
    starts, lengths = lidar_kernels.segment_runs(pts, gap)
    runs = [(s + np.arange(k)) % max(m, 1) for s, k in zip(starts, lengths, strict=True)]
    ref = scan_segments(pts, gap)
    assert [r.tolist() for r in runs] == [r.tolist() for r in ref]
    mv = (moving >> np.arange(m)) & 1 == 1
    count, width = lidar_kernels.run_stats(pts, mv, starts, lengths)
    for seg, c, w in zip(ref, count, width, strict=True):
        assert c == int(mv[seg].sum())
        assert w == float(np.hypot(*(pts[seg][-1] - pts[seg][0])))


def test_detect_equals_its_reference_on_moving_segments(rng) -> None:
    """A scan of walls and a few discs that move between scans: detect (compiled) and
    detect_reference (NumPy) give the same candidates to the bit, and some are found."""
    from rldwa.types import Odometry
    n = 360
    ang = -math.pi + 2 * math.pi / n * np.arange(n)
    tr_a, tr_b = LidarPeopleTracker(), LidarPeopleTracker()
    found = 0
    people = rng.uniform(-3, 3, (3, 2))
    vel = rng.normal(0, 0.6, (3, 2))
    for k in range(40):
        t = 0.1 * k
        people += 0.1 * vel
        r = 4.5 + 0.3 * np.cos(3 * ang)  # walls
        for px, py in people:  # discs of 0.25 m
            d, b = math.hypot(px, py), math.atan2(py, px)
            hit = np.abs(np.angle(np.exp(1j * (ang - b)))) < math.atan2(0.25, max(d, 0.3))
            r = np.where(hit, np.minimum(r, d - 0.2), r)
        r = r + rng.normal(0, 0.01, n)
        r[rng.integers(0, n, 4)] = math.inf
        scan = LaserScan(r, -math.pi, 2 * math.pi / n, 0.15, 12.0, t)
        odom = Odometry(0.01 * k, -0.005 * k, 0.02 * k)
        got, want = tr_a.detect(scan, odom), tr_b.detect_reference(scan, odom)
        assert np.array_equal(got, want)
        found += len(got)
        tr_a.update(scan, odom)
        tr_b.update(scan, odom)
    assert found > 0


@settings(max_examples=80, deadline=None)
@given(pts=arrays(np.float64, st.tuples(st.integers(0, 40), st.just(2)),
                  elements=st.one_of(st.floats(-8, 8), st.just(math.nan))),
       x=st.floats(-2, 2), y=st.floats(-2, 2), r=st.floats(0.0, 6.0))
def test_within_range_and_candidate_runs_equal_numpy(pts, x, y, r) -> None:
    got = lidar_kernels.within_range(np.ascontiguousarray(pts), x, y, r)
    want = pts[np.hypot(pts[:, 0] - x, pts[:, 1] - y) <= r]
    assert got.flags.c_contiguous and np.array_equal(got, want, equal_nan=True)
    lengths = np.arange(len(pts)) % 7
    count = np.arange(len(pts)) % 4
    width = np.where(np.isnan(pts[:, 0]), np.nan, np.abs(pts[:, 0]) / 8)
    keep = (lengths >= 3) & (count >= 2) & (width <= r / 6)
    assert np.array_equal(lidar_kernels.candidate_runs(lengths, count, width, 3, 2, r / 6),
                          np.flatnonzero(keep))


@settings(max_examples=200, deadline=None)
@given(n=st.integers(3, 300), seed=st.integers(0, 2**31), scale=st.floats(-6, 6),
       zeros=st.booleans())
def test_velocity_fit_equals_numpy(n, seed, scale, zeros) -> None:
    from rldwa.control.lidar_people import velocity_fit_reference
    g = np.random.default_rng(seed)
    ts = np.sort(g.uniform(0, 2, n)) + 10.0 ** scale
    xs = g.normal(0, 1, (n, 2)) * 10.0 ** g.uniform(-3, 3, (n, 1))
    if zeros:
        xs[:, 1] = -0.0  # signed zeros through the means and products
    got, want = lidar_kernels.velocity_fit(ts, xs), velocity_fit_reference(ts, xs)
    assert np.array_equal(got, want, equal_nan=True)
    assert np.array_equal(np.signbit(got), np.signbit(want))


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(3, 120), st.floats(0.05, 0.6),
       st.floats(0.0, 1.0))
def test_moving_blocks_equal_their_reference(seed: int, m: int, gap: float,
                                             p_moving: float) -> None:
    rng = np.random.default_rng(seed)
    # a ring of returns with gaps, as a scan gives: steps of 2-30 cm, some jumps
    steps = rng.uniform(0.02, 0.3, (m, 2)) * rng.choice([-1.0, 1.0], (m, 2))
    pts = np.ascontiguousarray(np.cumsum(steps, axis=0))
    moving = rng.random(m) < p_moving
    tr = LidarPeopleTracker()
    starts, lengths = lidar_kernels.segment_runs(pts, gap)
    count, width = lidar_kernels.run_stats(pts, moving, starts, lengths)
    got = lidar_kernels.moving_blocks(pts, moving, starts, lengths, count, width,
                                      tr.min_points, tr.min_moving, tr.max_width)
    want = tr.moving_blocks_reference(pts, moving, starts, lengths, count, width)
    for g, w in zip(got, want, strict=True):
        assert g.shape == w.shape and np.array_equal(g, w)
