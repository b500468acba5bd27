"""The walking person: arrival times, pauses and positions against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rldwa.errors import ScenarioError
from rldwa.sim.person import WalkingPerson
from rldwa.world.scenario import Pause, PersonRoute

# An L: 3 m east, then 4 m north, then 2 m west.
WP = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0], [1.0, 4.0]])


def _person(**kw) -> WalkingPerson:
    route = PersonRoute(WP, speed=kw.pop("speed", 0.5), **kw)
    return WalkingPerson(route, 0.25)


def test_arrival_times_with_pauses_and_start_delay():
    p = _person(pauses=(Pause(0, 1.0), Pause(1, 2.0), Pause(2, 0.5)), start_delay=1.5)
    # arrival(i) = delay + sum of segment times before i + pauses at points before i.
    assert p.arrival_time(0) == pytest.approx(1.5)
    assert p.arrival_time(1) == pytest.approx(1.5 + 1.0 + 3.0 / 0.5)
    assert p.arrival_time(2) == pytest.approx(1.5 + 1.0 + 6.0 + 2.0 + 8.0)
    assert p.arrival_time(3) == pytest.approx(1.5 + 1.0 + 6.0 + 2.0 + 8.0 + 0.5 + 4.0)
    assert p.finish_time == pytest.approx(p.route.walk_time)


def test_state_waits_walks_pauses_and_finishes():
    p = _person(pauses=(Pause(1, 2.0),), start_delay=1.0)
    s = p.state(0.5)  # start delay
    assert (s.x, s.y, s.vx, s.vy, s.finished) == (0.0, 0.0, 0.0, 0.0, False)
    s = p.state(1.0 + 2.0)  # walked 1 m east
    assert (s.x, s.y) == pytest.approx((1.0, 0.0))
    assert (s.vx, s.vy) == pytest.approx((0.5, 0.0))
    assert s.heading == pytest.approx(0.0)
    for t in (7.0, 8.0, 8.99):  # standing at point 1 from t=7 to t=9, facing east
        s = p.state(t)
        assert (s.x, s.y, s.vx, s.vy) == pytest.approx((3.0, 0.0, 0.0, 0.0))
        assert s.heading == pytest.approx(0.0)
    s = p.state(9.0 + 2.0)  # 1 m up the second leg
    assert (s.x, s.y) == pytest.approx((3.0, 1.0))
    assert s.heading == pytest.approx(math.pi / 2)
    assert (s.vx, s.vy) == pytest.approx((0.0, 0.5))
    end = p.arrival_time(3)
    assert not p.state(end - 1e-6).finished
    s = p.state(end + 5.0)
    assert s.finished and (s.x, s.y) == pytest.approx((1.0, 4.0))
    assert s.heading == pytest.approx(math.pi) or s.heading == pytest.approx(-math.pi)


@settings(max_examples=100, deadline=None)
@given(
    pts=st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=2, max_size=6),
    speed=st.floats(0.1, 2.0),
    delay=st.floats(0.0, 3.0),
)
def test_walks_at_speed_and_is_continuous(pts, speed, delay):
    p = WalkingPerson(PersonRoute(np.array(pts), speed=speed, start_delay=delay), 0.25)
    t = np.linspace(0.0, p.finish_time + 1.0, 400)
    xy = p.positions(t)
    step = np.hypot(*np.diff(xy, axis=0).T)
    # Never faster than the walking speed (the polyline is followed at constant speed).
    assert np.all(step <= speed * np.diff(t) + 1e-9)
    np.testing.assert_allclose(xy[0], pts[0], atol=1e-12)
    np.testing.assert_allclose(xy[-1], pts[-1], atol=1e-9)
    # Every arrival puts the person on its waypoint.
    for i, w in enumerate(pts):
        np.testing.assert_allclose(p.state(p.arrival_time(i))[:2], w, atol=1e-9)


def test_bad_pause_index_is_an_error():
    with pytest.raises(ScenarioError, match="pauses"):
        _person(pauses=(Pause(9, 1.0),))
