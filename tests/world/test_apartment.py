"""Procedural apartments (scenario ``random``): valid, reproducible, varied, fast enough."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rldwa.config import PersonConfig
from rldwa.world.apartment import LatticePlanner, random_apartment, simplify
from rldwa.world.floorplan import draw_layout, rasterise
from rldwa.world.registry import load_scenario
from rldwa.world.schema import route_segment_problem, validate_scenario

SEEDS = range(50)


@pytest.fixture(scope="module")
def apartments():
    return {s: load_scenario("random", seed=s) for s in SEEDS}


def test_fifty_seeds_are_valid(apartments) -> None:
    for seed, sc in apartments.items():
        validate_scenario(sc)  # raises on any problem
        wp = sc.person.waypoints
        assert route_segment_problem(sc.grid, wp, PersonConfig().radius) is None, seed
        assert route_segment_problem(sc.grid, wp, 0.4) is None, seed  # room for the robot
        start = np.array([sc.robot_start.x, sc.robot_start.y])
        assert float(sc.grid.clearance(start)) >= 0.4, seed
        d = float(np.hypot(*(wp[0] - start)))
        assert 1.0 - 1e-9 <= d <= 2.0 + 1e-9, seed
        assert sc.grid.line_of_sight(start, wp[0]), seed
        w, h = sc.grid.size_m
        assert 8.0 <= w <= 14.0 and 6.0 <= h <= 10.0, seed
        assert sc.duration == pytest.approx(sc.person.walk_time + 10.0, abs=0.06), seed
        # route_length default, plus at most 2 turn-backs of <= 3 m there and back
        assert 15.0 - 1e-6 <= sc.person.length <= 40.0 + 2 * 2 * 3.0 + 1e-6, seed


def test_routes_visit_several_rooms(apartments) -> None:
    checked = 0
    for seed, sc in apartments.items():
        lay = draw_layout(np.random.default_rng(seed))  # the first draw of random_apartment
        if not np.array_equal(rasterise(lay).data, sc.grid.data):
            continue  # that draw was rejected and redrawn
        checked += 1
        wp = sc.person.waypoints
        t = np.linspace(0.0, 1.0, 20)[:, None]
        pts = np.concatenate([a + t * (b - a) for a, b in itertools.pairwise(wp)])
        rooms = {i for p in pts for i, r in enumerate(lay.rooms)
                 if r.x0 < p[0] < r.x1 and r.y0 < p[1] < r.y1}
        assert len(rooms) >= min(2, len(lay.rooms)), seed
    assert checked >= 40


def test_same_seed_identical_different_seeds_differ(apartments) -> None:
    a = load_scenario("random", seed=7)
    b = apartments[7]
    assert np.array_equal(a.grid.data, b.grid.data)
    assert np.array_equal(a.person.waypoints, b.person.waypoints)
    assert a.person.pauses == b.person.pauses
    assert a.robot_start == b.robot_start
    shapes = {sc.grid.shape for sc in apartments.values()}
    routes = {sc.person.waypoints.tobytes() for sc in apartments.values()}
    assert len(shapes) > 25 and len(routes) == len(apartments)


def test_generator_is_the_only_randomness() -> None:
    a = random_apartment(np.random.default_rng(3))
    np.random.random(3)  # noqa: NPY002 - advancing the global state must not matter
    b = random_apartment(np.random.default_rng(3))
    assert np.array_equal(a.grid.data, b.grid.data)
    assert np.array_equal(a.person.waypoints, b.person.waypoints)


def test_rooms_and_doors() -> None:
    rng = np.random.default_rng(11)
    for _ in range(30):
        lay = draw_layout(rng)
        assert 1 <= len(lay.rooms) <= 5
        assert len(lay.doors) == len(lay.rooms) - 1
        assert all(1.0 <= d.width <= 1.25 for d in lay.doors)
        total = sum(r.area for r in lay.rooms)
        inner = (lay.size[0] - 0.12) * (lay.size[1] - 0.12)
        assert total == pytest.approx(inner)


def test_every_room_is_reachable_through_its_doors() -> None:
    rng = np.random.default_rng(5)
    for _ in range(10):
        lay = draw_layout(rng, n_rooms=5)
        grid = rasterise(lay.__class__(lay.size, lay.rooms, lay.doors, lay.walls, (), ()))
        planner = LatticePlanner(grid, 0.4)
        for r in lay.rooms:
            assert planner.nodes_in(r.x0, r.y0, r.x1, r.y1, 0.4).size > 0


def test_simplify_keeps_clearance(box_world) -> None:
    planner = LatticePlanner(box_world, 0.4)
    a = planner.nodes_in(0.5, 0.5, 1.5, 3.5, 0.5)[0]
    b = planner.nodes_in(4.5, 0.5, 5.5, 3.5, 0.5)[-1]
    pts = planner.world(planner.path(int(a), int(b)))
    short = simplify(box_world, pts, 0.4)
    assert len(short) < len(pts) and len(short) >= 2
    assert np.allclose(short[[0, -1]], pts[[0, -1]])
    assert route_segment_problem(box_world, short, 0.4) is None
    # the block at x in [2.5, 3.5] forces a detour: the straight line is not allowed
    assert route_segment_problem(box_world, short[[0, -1]], 0.4) is not None
