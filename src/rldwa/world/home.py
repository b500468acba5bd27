"""Home life for the ``random`` scenario: turn-backs on the person's route and other walkers.

:func:`add_home_life` takes a procedural apartment (:mod:`rldwa.world.apartment`) and, from its
own generator (so the apartment itself is the same as without it):

- **turn-backs**: with probability ``TURN_BACK_P`` per interior route point (at most
  ``MAX_TURN_BACKS``), the person stops ``U(0, 1)`` s, walks back along the way they came for
  ``U(1.5, 3.0)`` m -- toward the robot following them -- and then on again along the route;
- **others**: 0-2 other people (uniform), each wandering: a random start on the walkable
  lattice at least ``OTHER_START_CLEAR`` m from the robot's and the person's start (and
  ``OTHER_START_SPACING`` m from the other walkers' starts), then three
  legs to random lattice nodes (shortest lattice paths, simplified), at ``U(0.4, 0.7)`` m/s
  after ``U(0, 10)`` s.

The duration grows by the added walking time (the apartment's margin over the walk time kept).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from rldwa.errors import ScenarioError
from rldwa.world.scenario import Pause, PersonRoute, Scenario
from rldwa.world.schema import route_segment_problem

TURN_BACK_P = 0.3
MAX_TURN_BACKS = 2
OTHER_START_CLEAR = 2.0
CLEARANCE = 0.45
#: Least distance between two others' starts, m (two bodies and a gap: nobody starts inside
#: another).
OTHER_START_SPACING = 0.6
#: Draws of a start that coincides with an earlier other's before that walker is left out.
START_RETRIES = 20


def _point_back(wp: np.ndarray, k: int, length: float) -> list[np.ndarray]:
    """Vertices walking back from ``wp[k]`` along the route for ``length`` m (ends mid-segment)."""
    out: list[np.ndarray] = []
    left = length
    j = k
    while j > 0 and left > 1e-9:
        seg = wp[j - 1] - wp[j]
        n = float(np.hypot(*seg))
        if n >= left:
            out.append(wp[j] + seg * (left / n))
            return out
        out.append(wp[j - 1].copy())
        left -= n
        j -= 1
    return out


def with_turn_backs(route: PersonRoute, rng: np.random.Generator) -> PersonRoute:
    """The route with turn-backs inserted (module docstring); pauses keep their points."""
    wp = np.asarray(route.waypoints, dtype=float)
    pause_at = {p.at: p.seconds for p in route.pauses}
    points: list[np.ndarray] = [wp[0]]
    pauses: list[Pause] = []
    if 0 in pause_at:
        pauses.append(Pause(0, pause_at[0]))
    done = 0
    for k in range(1, len(wp)):
        points.append(wp[k])
        idx = len(points) - 1
        extra = pause_at.get(k, 0.0)
        if k < len(wp) - 1 and done < MAX_TURN_BACKS and rng.random() < TURN_BACK_P:
            back = _point_back(wp, k, float(rng.uniform(1.5, 3.0)))
            if back:
                extra += round(float(rng.uniform(0.0, 1.0)), 2)
                points.extend(back)
                points.extend(reversed(back[:-1]))
                points.append(wp[k])
                done += 1
        if extra > 0:
            pauses.append(Pause(idx, extra))
    return dataclasses.replace(route, waypoints=np.array(points), pauses=tuple(pauses))


def wandering_routes(scenario: Scenario, rng: np.random.Generator, count: int
                     ) -> tuple[PersonRoute, ...]:
    """``count`` wandering walkers for the apartment (module docstring)."""
    from rldwa.world.apartment import LatticePlanner, simplify

    if count <= 0:
        return ()
    grid = scenario.grid
    planner = LatticePlanner(grid, CLEARANCE)
    nodes = planner.nodes_in(*grid.extent[::2], *grid.extent[1::2], CLEARANCE + 0.15)
    if nodes.size < 4:
        return ()
    xy = planner.world(nodes)
    s = scenario.robot_start
    starts = np.array([[s.x, s.y], scenario.person.waypoints[0]])
    far = np.min(np.hypot(xy[:, None, 0] - starts[None, :, 0],
                          xy[:, None, 1] - starts[None, :, 1]), axis=1) >= OTHER_START_CLEAR
    if not far.any():
        return ()
    out = []
    taken: list[np.ndarray] = []
    for _ in range(count):
        cur = int(rng.choice(nodes[far]))
        for _retry in range(START_RETRIES):  # (draws again only when two starts coincide)
            p0 = planner.world(np.array([cur]))[0]
            if all(float(np.hypot(*(p0 - q))) >= OTHER_START_SPACING for q in taken):
                break
            cur = int(rng.choice(nodes[far]))
        else:
            continue
        taken.append(p0)
        pts = [p0]
        for _leg in range(3):
            goal = int(rng.choice(nodes))
            if goal == cur:
                continue
            try:
                leg = simplify(grid, planner.world(planner.path(cur, goal)), CLEARANCE)
            except ScenarioError:  # unreachable from here: skip this leg
                continue
            pts.extend(leg[1:])
            cur = goal
        wp = np.array(pts)
        if len(wp) < 2 or route_segment_problem(grid, wp, CLEARANCE - 0.05):
            continue
        out.append(PersonRoute(wp, round(float(rng.uniform(0.4, 0.7)), 2), (),
                               round(float(rng.uniform(0.0, 10.0)), 2)))
    return tuple(out)


def add_home_life(scenario: Scenario, rng: np.random.Generator) -> Scenario:
    """The apartment with turn-backs and 0-2 other walkers (module docstring)."""
    route = with_turn_backs(scenario.person, rng)
    others = wandering_routes(scenario, rng, int(rng.integers(0, 3)))
    # the apartment's margin over the walk time (10 s) kept, rounded once as the apartment's
    margin = round(scenario.duration - scenario.person.walk_time)
    return dataclasses.replace(scenario, person=route, others=others,
                               duration=round(route.walk_time + margin, 1))


__all__ = ["add_home_life", "wandering_routes", "with_turn_backs"]
