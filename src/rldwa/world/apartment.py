"""Procedural apartments for the ``random`` scenario: rooms, doors, furniture and a walkable route.

:func:`random_apartment` draws, from a :class:`numpy.random.Generator` only (same seed, same
scenario):

1. a rectangular flat of ``8-14 m x 6-10 m`` with 0.12 m outer walls;
2. 2-5 rooms by binary space partitioning: the largest room is split across its longer side by an
   interior wall (0.1 m) with one door gap of 1.0-1.25 m, so the rooms always form a connected
   tree; a new wall never ends inside an existing doorway;
3. furniture per room: rectangles against a wall (beds, sofas, shelves) and discs (round tables,
   plants), kept 1 m away from every door centre;
4. a person route visiting several rooms: shortest paths on the cells whose clearance is at least
   ``clearance`` (0.45 m, so the 0.22 m robot can follow) on a 0.1 m lattice (Dijkstra,
   :func:`scipy.sparse.csgraph.dijkstra`, edges weighted ``length * (1 + 2 max(0, 1 - c))`` with
   ``c`` the clearance in m, which keeps the route off the walls), then simplified to the fewest
   waypoints whose straight segments keep that clearance;
5. the robot start 1-2 m behind the person's start (opposite to the first walking direction) with
   clearance >= 0.4 m and a clear line of sight, facing the person; ``duration`` = walk time +
   10 s.

Draws that fail (a room no route can reach, no free start) are redrawn from the same generator,
so the result stays a pure function of the generator state.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from rldwa.errors import ScenarioError
from rldwa.geometry import Pose2D
from rldwa.world.floorplan import Layout, draw_layout, rasterise
from rldwa.world.grid import OccupancyGrid
from rldwa.world.scenario import Pause, PersonRoute, Scenario
from rldwa.world.schema import route_segment_problem, validate_scenario


# ---------------------------------------------------------------------- route planning
class LatticePlanner:
    """Shortest paths on a coarse lattice of the grid's cells with enough clearance.

    Parameters
    ----------
    grid : OccupancyGrid
        The map.
    clearance : float
        Minimum clearance of a walkable node, m.
    stride : int
        Lattice step in grid cells (2 at 0.05 m gives a 0.1 m lattice).
    """

    def __init__(self, grid: OccupancyGrid, clearance: float, stride: int = 2) -> None:
        self.grid = grid
        self.stride = stride
        edt = grid.distance_field()[::stride, ::stride] - 0.5 * grid.resolution
        self.clear = edt
        walk = edt >= clearance
        labels, n = ndimage.label(walk, structure=np.ones((3, 3), dtype=bool))
        if n == 0:
            raise ScenarioError("random apartment: no walkable space")
        sizes = np.bincount(labels.ravel())
        sizes[0] = 0
        self.walkable = labels == int(np.argmax(sizes))
        h, w = walk.shape
        idx = np.full((h, w), -1, dtype=np.int64)
        rows, cols = np.nonzero(self.walkable)
        idx[rows, cols] = np.arange(rows.size)
        self.node_rc = np.stack((rows, cols), axis=1)
        self.index = idx
        # 8-connected edges, weight = step length * (1 + 2 max(0, 1 - clearance))
        src, dst, wts = [], [], []
        penalty = 1.0 + 2.0 * np.maximum(0.0, 1.0 - edt)
        for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
            r0 = slice(max(0, -dr), h - max(0, dr))
            c0 = slice(max(0, -dc), w - max(0, dc))
            r1 = slice(max(0, dr), h - max(0, -dr) if dr < 0 else h)
            c1 = slice(max(0, dc), w + min(0, dc))
            a, b = idx[r0, c0], idx[r1, c1]
            ok = (a >= 0) & (b >= 0)
            step = math.hypot(dr, dc) * stride * grid.resolution
            wt = step * 0.5 * (penalty[r0, c0] + penalty[r1, c1])
            src.append(a[ok])
            dst.append(b[ok])
            wts.append(wt[ok])
        n_nodes = rows.size
        self.graph = coo_matrix(
            (np.concatenate(wts), (np.concatenate(src), np.concatenate(dst))),
            shape=(n_nodes, n_nodes),
        ).tocsr()

    def world(self, nodes: np.ndarray) -> np.ndarray:
        """World points (K, 2) of lattice nodes."""
        rc = self.node_rc[nodes] * self.stride
        return self.grid.cell_to_world(rc[:, 0], rc[:, 1])

    def nodes_in(self, x0: float, y0: float, x1: float, y1: float, min_clear: float) -> np.ndarray:
        """Walkable node ids inside a rectangle (m) with clearance at least ``min_clear``."""
        pts = self.world(np.arange(len(self.node_rc)))
        rc = self.node_rc
        ok = ((pts[:, 0] > x0) & (pts[:, 0] < x1) & (pts[:, 1] > y0) & (pts[:, 1] < y1)
              & (self.clear[rc[:, 0], rc[:, 1]] >= min_clear))
        return np.flatnonzero(ok)

    def path(self, start: int, goal: int) -> np.ndarray:
        """Node ids of the cheapest path start -> goal (inclusive)."""
        _, pred = dijkstra(self.graph, directed=False, indices=start, return_predecessors=True)
        out = [goal]
        while out[-1] != start:
            p = pred[out[-1]]
            if p < 0:
                raise ScenarioError("random apartment: route target unreachable")
            out.append(int(p))
        return np.array(out[::-1])


def simplify(grid: OccupancyGrid, pts: np.ndarray, clearance: float) -> np.ndarray:
    """Fewest points of the polyline ``pts`` (N, 2) whose straight segments keep ``clearance``.

    Greedy string pulling: from each kept point, jump to the farthest later point whose segment
    has sampled clearance (every half cell) at least ``clearance`` (m).
    """
    if len(pts) <= 2:
        return pts.copy()
    step = 0.5 * grid.resolution

    def clear(a: np.ndarray, b: np.ndarray) -> bool:
        n = max(2, math.ceil(float(np.hypot(*(b - a))) / step) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        return bool(grid.clearance(a + t * (b - a)).min() >= clearance)

    keep = [0]
    i = 0
    while i < len(pts) - 1:
        j = i + 1
        while j + 1 < len(pts) and clear(pts[i], pts[j + 1]):
            j += 1
        keep.append(j)
        i = j
    return pts[keep]


# ---------------------------------------------------------------------- scenario
def random_apartment(
    rng: np.random.Generator,
    *,
    size: tuple[float, float] | None = None,
    n_rooms: int | None = None,
    resolution: float = 0.05,
    clearance: float = 0.45,
    route_length: tuple[float, float] = (15.0, 40.0),
    speed: float = 0.5,
    seed: int | None = None,
    max_tries: int = 20,
) -> Scenario:
    """A procedural apartment scenario (see the module docstring).

    Parameters
    ----------
    rng : numpy.random.Generator
        Every random draw comes from it: the same generator state gives the same scenario.
    size : (float, float), optional
        Flat (width, height), m; drawn from [8, 14] x [6, 10] when None.
    n_rooms : int, optional
        Number of rooms (2-5 drawn when None); fewer when the flat is too small to split.
    resolution : float
        Grid cell size, m.
    clearance : float
        Minimum clearance of the route to obstacles, m.
    route_length : (float, float)
        Range the target route length is drawn from, m: the route stops adding rooms once
        past the target (at most 8 legs) and is cut at the upper bound.
    speed : float
        Walking speed, m/s.
    seed : int, optional
        Only used to name the scenario ``random-<seed>``.
    max_tries : int
        Redraws allowed before giving up.

    Returns
    -------
    Scenario
        Validated; ``duration`` = route walk time + 10 s.
    """
    name = "random" if seed is None else f"random-{seed}"
    for _ in range(max_tries):
        layout = draw_layout(rng, size, n_rooms)
        grid = rasterise(layout, resolution)
        scenario = _route_and_start(rng, grid, layout, clearance, route_length, speed, name)
        if scenario is not None:
            return scenario
    raise ScenarioError(f"random apartment: no valid scenario in {max_tries} draws")


def _route_and_start(
    rng: np.random.Generator,
    grid: OccupancyGrid,
    layout: Layout,
    clearance: float,
    route_length: tuple[float, float],
    speed: float,
    name: str,
) -> Scenario | None:
    planner = LatticePlanner(grid, clearance)
    per_room = [planner.nodes_in(r.x0, r.y0, r.x1, r.y1, clearance + 0.15) for r in layout.rooms]
    reachable = [i for i, n in enumerate(per_room) if n.size > 0]
    if len(reachable) < min(2, len(layout.rooms)):
        return None
    target_len = float(rng.uniform(*route_length))
    room = int(reachable[rng.integers(len(reachable))])
    current = int(per_room[room][rng.integers(per_room[room].size)])
    points = [planner.world(np.array([current]))[0]]
    length, visited = 0.0, {room}
    for _leg in range(8):
        others = [i for i in reachable if i != room]
        unseen = [i for i in others if i not in visited]
        pool = unseen or others or [room]
        room = int(pool[rng.integers(len(pool))])
        # of a few random nodes in that room, walk to the farthest: routes spread out
        cand = per_room[room][rng.integers(per_room[room].size, size=6)]
        far = np.hypot(*(planner.world(cand) - planner.world(np.array([current]))).T)
        goal = int(cand[int(np.argmax(far))])
        if goal == current:
            continue
        leg = simplify(grid, planner.world(planner.path(current, goal)), clearance)
        points.extend(leg[1:])
        length += float(np.hypot(*np.diff(leg, axis=0).T).sum())
        visited.add(room)
        current = goal
        if length >= target_len and len(visited) >= min(2, len(reachable)):
            break
    waypoints = _trim(np.asarray(points), route_length[1])
    if len(waypoints) < 2 or route_segment_problem(grid, waypoints, clearance - 0.05):
        return None

    pauses = []
    for k in range(1, len(waypoints) - 1):
        if len(pauses) < 2 and rng.random() < 0.15:
            pauses.append(Pause(k, round(float(rng.uniform(1.0, 3.0)), 2)))

    start = _robot_start(rng, grid, waypoints)
    if start is None:
        return None
    route = PersonRoute(waypoints, speed, tuple(pauses), 0.0)
    scenario = Scenario(
        name=name,
        grid=grid,
        robot_start=start,
        person=route,
        duration=round(route.walk_time + 10.0, 1),
        description=(f"procedural {layout.size[0]:.1f} x {layout.size[1]:.1f} m apartment, "
                     f"{len(layout.rooms)} rooms, {len(layout.rects) + len(layout.circles)} "
                     f"pieces of furniture, {route.length:.1f} m route"),
    )
    try:
        validate_scenario(scenario, name)
    except ScenarioError:
        return None
    return scenario


def _trim(pts: np.ndarray, max_length: float) -> np.ndarray:
    """The polyline ``pts`` (N, 2) cut at arc length ``max_length`` (m)."""
    s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))))
    if s[-1] <= max_length:
        return pts
    k = int(np.searchsorted(s, max_length))  # s[k-1] < max_length <= s[k]
    t = (max_length - s[k - 1]) / (s[k] - s[k - 1])
    return np.vstack((pts[:k], pts[k - 1] + t * (pts[k] - pts[k - 1])))


def _robot_start(
    rng: np.random.Generator, grid: OccupancyGrid, waypoints: np.ndarray,
    min_clear: float = 0.4, n: int = 48,
) -> Pose2D | None:
    """A start 1-2 m behind the person's start, free, in sight of the person, facing them."""
    p0 = waypoints[0]
    d = waypoints[1] - p0
    back = math.atan2(-d[1], -d[0])
    ang = back + rng.uniform(-math.pi, math.pi, n)
    dist = rng.uniform(1.0, 2.0, n)
    cand = p0 + dist[:, None] * np.stack((np.cos(ang), np.sin(ang)), axis=1)
    ok = (grid.clearance(cand) >= min_clear) & grid.line_of_sight(cand, p0[None, :])
    if not ok.any():
        return None
    # the valid candidate most directly behind the person (ties: the first drawn)
    score = np.where(ok, np.cos(ang - back), -np.inf)
    c = cand[int(np.argmax(score))]
    return Pose2D(float(c[0]), float(c[1]), math.atan2(p0[1] - c[1], p0[0] - c[0]))
