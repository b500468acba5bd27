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
