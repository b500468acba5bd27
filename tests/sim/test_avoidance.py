"""Other walkers who give way: velocity obstacles along a route (rldwa.sim.avoidance)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from rldwa.config import PersonConfig
from rldwa.sim import avoidance
from rldwa.sim.avoidance import AvoidingWalker, choose_velocity_reference, time_to_collision
from rldwa.sim.pedestrians import ScriptedWalker
from rldwa.sim.people import People, walk_alone
from rldwa.world.grid import OccupancyGrid
from rldwa.world.scenario import Pause, PersonRoute

R = 0.25
DT = 0.05


def _corridor(width: float = 1.4) -> OccupancyGrid:
    """An 8 m corridor ``width`` m wide along x, centred on y = 0."""
    g = OccupancyGrid.empty((8.0, width + 0.4), 0.05, origin=(-1.0, -0.5 * width - 0.2))
    g.add_wall((-1.0, -0.5 * width - 0.05), (7.0, -0.5 * width - 0.05), 0.1)
    g.add_wall((-1.0, 0.5 * width + 0.05), (7.0, 0.5 * width + 0.05), 0.1)
    g.add_wall((-0.95, -0.5 * width), (-0.95, 0.5 * width), 0.1)
    g.add_wall((6.95, -0.5 * width), (6.95, 0.5 * width), 0.1)
    return g


def _door_world() -> OccupancyGrid:
    """Two rooms 3 m x 4 m side by side, a wall at x = 3 with a 0.8 m door at y in [-0.4, 0.4]."""
    g = OccupancyGrid.empty((6.4, 4.4), 0.05, origin=(-0.2, -2.2))
    for a, b in (((-0.15, -2.15), (6.15, -2.15)), ((6.15, -2.15), (6.15, 2.15)),
                 ((6.15, 2.15), (-0.15, 2.15)), ((-0.15, 2.15), (-0.15, -2.15)),
                 ((3.0, -2.15), (3.0, -0.45)), ((3.0, 0.45), (3.0, 2.15))):
        g.add_wall(a, b, 0.1)
    return g


# ---------------------------------------------------------------------- time to collision
@settings(max_examples=200, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-2, 2), st.floats(-2, 2),
       st.floats(0.1, 1.0))
@example(1.3647465097877472e-07, 1.0, 0.0, 1.3647465097877472e-07, 1.0)  # 0.14 um/s, grazing
def test_time_to_collision_is_the_first_touch(px: float, py: float, ux: float, uy: float,
                                              rad: float) -> None:
    p, u = np.array([px, py]), np.array([ux, uy])
    t = float(time_to_collision(p, u, np.array(rad)))
    ts = np.linspace(0.0, 10.0, 20001)
    gap = np.hypot(px - ux * ts, py - uy * ts) - rad
    if math.hypot(px, py) <= rad:  # overlapping: 0 unless moving apart
        assert t == (0.0 if px * ux + py * uy >= 0 else math.inf)
    elif ux * ux + uy * uy <= 1e-12:  # below the function's speed floor, 1 um/s: no motion
        assert math.isinf(t)
    elif math.isinf(t):
        assert gap.min() > -1e-6  # never touches
    else:
        assert abs(math.hypot(px - ux * t, py - uy * t) - rad) < 1e-6  # touches at t
        assert (gap[ts < t - 1e-3] > -1e-6).all()  # and not before


# ---------------------------------------------------------------------- kernel vs reference
@settings(max_examples=150, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_compiled_choice_equals_the_numpy_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    grid = _door_world()
    x = np.array([rng.uniform(0.3, 5.7), rng.uniform(-1.8, 1.8)])
    v0 = float(rng.uniform(0.3, 0.8))
    ang = rng.uniform(-math.pi, math.pi)
    v_pref = (v0 * rng.choice([0.0, 0.5, 1.0])) * np.array([math.cos(ang), math.sin(ang)])
    m = int(rng.integers(0, 4))
    bodies = np.column_stack((x + rng.uniform(-1.5, 1.5, (m, 2)), np.full(m, R),
                              rng.uniform(-0.7, 0.7, (m, 2))))
    k = int(rng.integers(0, m + 1))
    heading = float(rng.uniform(-math.pi, math.pi))
    blocked = float(rng.choice([0.0, 0.5, 2.0]))
    ref_v, ref_b = choose_velocity_reference(x, v_pref, heading, v0, DT, bodies, k, grid, R,
                                             blocked)
    vx, vy, b = avoidance._choose_kernel(
        x[0], x[1], v_pref[0], v_pref[1], heading, v0, DT, np.ascontiguousarray(bodies), k,
        grid.distance_field(), grid.origin[0], grid.origin[1], grid.resolution, 0.0, R,
        blocked, np.cos(avoidance.TURNS), np.sin(avoidance.TURNS), avoidance.SPEEDS)
    np.testing.assert_allclose([vx, vy], ref_v, rtol=0, atol=1e-12)
    assert b == pytest.approx(ref_b)


# ---------------------------------------------------------------------- behaviour
def test_two_walkers_pass_head_on_in_a_corridor_without_touching() -> None:
    grid = _corridor(1.4)
    target = ScriptedWalker(PersonRoute(np.array([[6.5, 10.0], [6.5, 10.05]]), 0.01), R)
    a = AvoidingWalker(PersonRoute(np.array([[0.0, 0.0], [6.0, 0.0]]), 0.6), R, grid)
    b = AvoidingWalker(PersonRoute(np.array([[6.0, 0.0], [0.0, 0.0]]), 0.5), R, grid)
    people = People(target, [a, b], 0.2)
    people.reset(np.random.default_rng(0))
    out = walk_alone(people, grid, 25.0)
    assert out.closest[1, 2] >= 2 * R - 1e-9  # they never overlap
    assert out.wall_clearance >= R - 1e-9  # nor touch a wall
    assert not math.isnan(out.arrived[1]) and not math.isnan(out.arrived[2])  # both arrive
    # the same two as scripted walkers walk straight through each other
    ghosts = People(target, [ScriptedWalker(a.route, R), ScriptedWalker(b.route, R)], 0.2)
    ghosts.reset(np.random.default_rng(0))
    assert walk_alone(ghosts, grid, 25.0).closest[1, 2] < 0.05


def test_at_a_door_one_walker_waits_and_both_get_through() -> None:
    grid = _door_world()
    target = ScriptedWalker(PersonRoute(np.array([[0.5, 1.8], [0.5, 1.85]]), 0.01), R)
    first = AvoidingWalker(PersonRoute(np.array([[1.0, 0.0], [5.0, 0.0]]), 0.5), R, grid)
    second = AvoidingWalker(PersonRoute(np.array([[5.0, 0.0], [1.0, 0.0]]), 0.5), R, grid)
    people = People(target, [first, second], 0.2)
    people.reset(np.random.default_rng(0))
    out = walk_alone(people, grid, 40.0)
    assert out.closest[1, 2] >= 2 * R - 1e-9
    assert out.wall_clearance >= R - 1e-9
    free = 4.0 / 0.5
    assert out.arrived[1] < free + 1.5  # the first (higher priority) barely slows down
    assert free + 1.0 < out.arrived[2] < free + 20.0  # the second waited, then went through


def test_a_walker_steps_aside_for_the_person_who_never_yields() -> None:
    grid = _door_world()
    # the person walks straight through where the other stands waiting (its start delay)
    target = ScriptedWalker(PersonRoute(np.array([[0.5, -1.0], [2.5, -1.0]]), 0.5), R)
    other = AvoidingWalker(PersonRoute(np.array([[1.5, -1.0], [1.5, 1.0]]), 0.5,
                                       start_delay=30.0), R, grid)
    people = People(target, [other], 0.2)
    people.reset(np.random.default_rng(0))
    out = walk_alone(people, grid, 8.0)
    assert out.closest[0, 1] >= 2 * R - 1e-9
    assert out.wall_clearance >= R - 1e-9


def test_pauses_and_the_start_delay_are_kept() -> None:
    grid = _corridor(1.4)
    route = PersonRoute(np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]]), 0.5,
                        (Pause(1, 3.0),), start_delay=2.0)
    w = AvoidingWalker(route, R, grid)
    w.reset()
    xs = [w.advance_among(k * DT, DT, np.zeros((0, 5)), np.zeros((0, 5))).x
          for k in range(1, 400)]
    t = DT * np.arange(1, 400)
    assert max(abs(x) for x, tt in zip(xs, t, strict=True) if tt < 2.0) < 1e-9  # waits 2 s
    at_pause = [tt for x, tt in zip(xs, t, strict=True) if abs(x - 2.0) < 0.11]
    assert at_pause[-1] - at_pause[0] > 2.9  # stands ~3 s at the pause
    scripted = ScriptedWalker(route, R)
    assert abs(w.advance_among(20.0, DT, np.zeros((0, 5)), np.zeros((0, 5))).x
               - scripted.state(20.0).x) < 0.15  # and ends where the script ends
    assert w.advance_among(20.05, DT, np.zeros((0, 5)), np.zeros((0, 5))).finished


def test_random_apartments_others_neither_overlap_nor_stall() -> None:
    from rldwa.sim.pedestrians import make_walker
    from rldwa.world.registry import load_scenario

    checked = 0
    for seed in range(12):
        sc = load_scenario("random", seed=seed)
        if not sc.others:
            continue
        checked += 1
        people = People(make_walker(sc.person, R, "scripted", sc.grid),
                        [make_walker(o, R, "avoiding", sc.grid) for o in sc.others], 0.2)
        people.reset(np.random.default_rng(seed))
        out = walk_alone(people, sc.grid, sc.duration)
        closest = out.closest
        assert closest[1:, 1:].min() >= 2 * R - 0.03, seed  # others: at most 3 cm of squeeze
        assert out.wall_clearance >= R - 1e-9, seed
        assert not any(math.isnan(t) for t in out.arrived[1:]), seed  # everyone arrives
    assert checked >= 5


def test_the_others_model_is_a_validated_option() -> None:
    assert PersonConfig().others_behaviour == "avoiding"
    with pytest.raises(ValueError, match="others_behaviour"):
        PersonConfig(others_behaviour="ghost")  # type: ignore[arg-type]


def test_random_apartments_start_the_others_apart() -> None:
    from rldwa.world.registry import load_scenario

    for seed in range(40):
        starts = [o.waypoints[0] for o in load_scenario("random", seed=seed).others]
        for i in range(len(starts)):
            for j in range(i):
                assert math.hypot(*(starts[i] - starts[j])) >= 0.6 - 1e-9, seed


def test_someone_who_has_arrived_makes_way_in_a_corridor() -> None:
    grid = _corridor(1.2)
    target = ScriptedWalker(PersonRoute(np.array([[6.5, 10.0], [6.5, 10.05]]), 0.01), R)
    # the first other has arrived and stands in the middle of the corridor; the second can
    # only pass if it steps aside (centres >= 0.5 m apart, yet |y| <= 0.35 m from the walls)
    arrived = AvoidingWalker(PersonRoute(np.array([[3.0, 0.0], [3.02, 0.0]]), 0.5), R, grid)
    walker = AvoidingWalker(PersonRoute(np.array([[0.0, 0.0], [6.0, 0.0]]), 0.5), R, grid)
    people = People(target, [arrived, walker], 0.2)
    people.reset(np.random.default_rng(0))
    out = walk_alone(people, grid, 40.0)
    assert out.closest[1, 2] >= 2 * R - 0.03
    assert out.wall_clearance >= R - 1e-9
    assert not math.isnan(out.arrived[2])  # got past


def test_a_passer_by_gives_way_to_a_standing_robot() -> None:
    grid = _corridor(1.6)
    target = ScriptedWalker(PersonRoute(np.array([[6.5, 10.0], [6.5, 10.05]]), 0.01), R)
    other = AvoidingWalker(PersonRoute(np.array([[0.0, 0.0], [6.0, 0.0]]), 0.6), R, grid)
    robot_radius = 0.2
    people = People(target, [other], robot_radius)
    people.reset(np.random.default_rng(0))
    robot = (3.0, 0.1, 0.0)  # standing in the middle of the corridor, on the walker's route
    closest = math.inf
    for k in range(1, 400):
        people.advance(k * DT, DT, robot)
        s = people.states()[1]
        closest = min(closest, math.hypot(s.x - robot[0], s.y - robot[1]))
        assert float(grid.clearance(np.array([s.x, s.y]))) >= R - 1e-9
    assert closest >= robot_radius + R  # never touched the robot
    assert people.states()[1].finished  # and went on past it
