"""Home life in the ``random`` scenario: turn-backs and other walkers, seeded."""

from __future__ import annotations

import numpy as np

from rldwa.world.apartment import random_apartment
from rldwa.world.home import with_turn_backs
from rldwa.world.registry import load_scenario
from rldwa.world.scenario import PersonRoute
from rldwa.world.schema import route_segment_problem


def test_turn_back_walks_back_toward_the_start_and_on_again() -> None:
    route = PersonRoute(np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 5.0]]), 0.5)
    rng = np.random.default_rng(0)
    for _ in range(20):  # some draw inserts a turn-back at point 1
        out = with_turn_backs(route, rng)
        if len(out.waypoints) > 3:
            break
    wp = out.waypoints
    assert len(wp) > 3
    seg = np.diff(wp, axis=0)
    assert (seg[:, 0] < -1e-9).any()  # walks back (west) toward where it came from
    np.testing.assert_allclose(wp[-1], [5.0, 5.0])  # and ends where the route ends
    assert 1.5 - 1e-9 <= out.length - route.length <= 6.0 + 1e-9


def test_random_keeps_the_apartment_and_adds_seeded_walkers() -> None:
    counts = []
    for seed in range(6):
        sc = load_scenario("random", seed=seed)
        base = random_apartment(np.random.default_rng(seed), seed=seed)
        np.testing.assert_array_equal(sc.grid.data, base.grid.data)
        assert sc.robot_start == base.robot_start
        assert 0 <= len(sc.others) <= 2
        counts.append(len(sc.others))
        for o in sc.others:
            assert route_segment_problem(sc.grid, o.waypoints, 0.25) is None
            start = np.array([sc.robot_start.x, sc.robot_start.y])
            assert np.hypot(*(o.waypoints[0] - start)) >= 2.0
        again = load_scenario("random", seed=seed)
        assert len(again.others) == len(sc.others)
        np.testing.assert_array_equal(again.person.waypoints, sc.person.waypoints)
    assert len(set(counts)) > 1  # the number of walkers varies with the seed
