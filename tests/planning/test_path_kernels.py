"""The compiled path and scan helpers equal their NumPy references bit for bit."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rldwa.planning.costmap import scan_points, scan_points_reference
from rldwa.planning.path import (
    arc_length,
    arc_length_reference,
    project_onto_path,
    project_onto_path_reference,
    prune_path,
    prune_path_reference,
)
from rldwa.types import LaserScan

coord = st.floats(-50.0, 50.0, allow_nan=False, allow_infinity=False)


@st.composite
def paths(draw) -> np.ndarray:
    n = draw(st.integers(2, 30))
    d = draw(st.sampled_from([2, 3]))
    pts = np.array(draw(st.lists(st.tuples(*([coord] * d)), min_size=n, max_size=n)))
    if draw(st.booleans()):  # a planner's path: small steps, repeated points
        pts = pts[0] + np.cumsum(0.01 * pts, axis=0)
        pts[draw(st.integers(1, n - 1))] = pts[0]
    return pts


@settings(max_examples=150, deadline=None)
@given(paths(), coord, coord, st.sampled_from([0.0, 0.3, 2.0, 100.0]))
def test_prune_project_arc_length_bitwise(pts: np.ndarray, x: float, y: float, sd: float) -> None:
    q = np.array([x, y])
    a, b = prune_path(pts, q, sd), prune_path_reference(pts, q, sd)
    assert a.shape == b.shape and np.array_equal(a, b)
    assert np.array_equal(arc_length(pts), arc_length_reference(pts))
    i, t, p, d = project_onto_path(pts, q)
    ir, tr, pr, dr = project_onto_path_reference(pts, q)
    assert (i, t, d) == (ir, tr, dr) and np.array_equal(p, pr)


def test_prune_starts_at_the_robots_projection() -> None:
    pts = np.column_stack((np.arange(40) * 0.05, np.zeros(40)))  # 0 .. 1.95 m along x
    for q, start, n in (([0.52, 0.1], 0.52, 30), ([-1.0, 0.3], 0.0, 40), ([5.0, -1.0], 1.95, 1)):
        a = prune_path(pts, np.array(q))
        assert np.array_equal(a, prune_path_reference(pts, np.array(q)))
        assert len(a) == n and abs(a[0, 0] - start) < 1e-12 and a[0, 1] == 0.0


beam = st.one_of(st.floats(-1.0, 15.0), st.sampled_from([math.inf, -math.inf, math.nan, 0.0]))


@settings(max_examples=150, deadline=None)
@given(st.lists(beam, max_size=60), st.sampled_from([0.0, 0.15, -1.0, math.inf, math.nan]),
       st.sampled_from([12.0, math.inf, math.nan, 0.1]), st.floats(-4.0, 4.0),
       st.floats(-1e3, 1e3), st.floats(-1e3, 1e3), st.floats(-7.0, 7.0))
def test_scan_points_bitwise(ranges, rmin, rmax, a0, x, y, th) -> None:
    scan = LaserScan(np.array(ranges, dtype=float), a0, 2 * math.pi / 360, rmin, rmax)
    got, ref = scan_points(scan, (x, y, th)), scan_points_reference(scan, (x, y, th))
    assert got.shape == ref.shape and np.array_equal(got, ref)
