"""The other people's memory: association, extrapolation, and the scan clearing stale entries."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rldwa.control.others import BODY_RADIUS, CLEAR_AFTER, OthersTracker
from rldwa.types import LaserScan, PersonMeasurement

N = 360
INC = 2 * math.pi / N


def _scan(ranges: np.ndarray) -> LaserScan:
    return LaserScan(np.asarray(ranges, dtype=float), -math.pi, INC, 0.15, 12.0, 0.5)


def _tracker_with_someone_at(x: float, y: float, t: float = 0.0) -> OthersTracker:
    tr = OthersTracker()
    tr.update(t, [PersonMeasurement(x, y, t)])
    return tr


def _beam(bearing: float) -> int:
    return round((bearing + math.pi) / INC) % N


def test_an_entry_the_scan_sees_through_is_cleared():
    """random-394 (``real``): an entry extrapolated into free space boxed the robot in."""
    tr = _tracker_with_someone_at(2.0, 0.0)
    tr.clear_free(0.5, _scan(np.full(N, 5.0)), (0.0, 0.0, 0.0))
    assert len(tr.states(0.5)) == 0


@pytest.mark.parametrize("what", ["body", "nan", "neg_inf", "fresh", "edge_of_body"])
def test_an_entry_is_kept_unless_the_whole_body_is_seen_through(what):
    # "fresh": measured less than CLEAR_AFTER before the scan
    tr = _tracker_with_someone_at(2.0, 0.0, t=0.5 - CLEAR_AFTER / 2 if what == "fresh" else 0.0)
    r = np.full(N, 5.0)
    b = _beam(0.0)
    if what == "body":
        r[b] = 2.0 - BODY_RADIUS  # the scan hits them
    elif what == "nan":
        r[b] = np.nan  # no reading: no evidence
    elif what == "neg_inf":
        r[b] = -np.inf  # REP 117: something closer than range_min
    elif what == "edge_of_body":
        # a beam at the body's edge (within its angular half-width) stops there
        r[_beam(0.9 * math.asin(BODY_RADIUS / 2.0))] = 2.0
    tr.clear_free(0.5, _scan(r), (0.0, 0.0, 0.0))
    assert len(tr.states(0.5)) == 1


def test_the_predicted_place_is_what_is_cleared_in_the_robots_frame():
    """Moving at 0.5 m/s along +y for 1 s from (2, -0.5): predicted at (2, 0), seen from a
    robot at (1, 0) facing +x; a beam stopping at the predicted place keeps it, free space
    there clears it."""
    tr = OthersTracker()
    tr.update(0.0, [PersonMeasurement(2.0, -0.6, 0.0)])
    tr.update(0.2, [PersonMeasurement(2.0, -0.5, 0.2)])  # 0.5 m/s: smoothed 0.15 m/s
    v = tr.states(0.2)[0, 3]
    t = 0.2 + 0.5 / v  # when it is predicted at y = 0
    r = np.full(N, 5.0)
    r[_beam(0.0)] = 1.0 - BODY_RADIUS
    tr.clear_free(t, _scan(r), (1.0, 0.0, 0.0))
    assert len(tr.states(t)) == 1
    tr.clear_free(t, _scan(np.full(N, 5.0)), (1.0, 0.0, 0.0))
    assert len(tr.states(t)) == 0
