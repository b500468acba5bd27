"""The walking person: a deterministic, closed-form function of time.

The person waits ``start_delay`` s at route point 0, then walks the polyline at constant
``speed``; on reaching route point ``i`` (0-based; the start point is point 0) it stands still for
the total ``seconds`` of the pauses with ``at == i``. With ``L_j`` the length of segment
``j -> j+1`` and ``P_i`` the pause time at point ``i``::

    arrival(0)   = start_delay
    departure(i) = arrival(i) + P_i
    arrival(i+1) = departure(i) + L_i / speed

The person has finished once it reaches the last point (``t >= arrival(N-1)``); a pause at the
last point does not delay ``finished``.
"""

from __future__ import annotations

import bisect
import math
from typing import NamedTuple

import numpy as np

from rldwa.errors import ScenarioError
from rldwa.world.grid import OccupancyGrid
from rldwa.world.scenario import PersonRoute


class PersonState(NamedTuple):
    """The person at one instant.

    Attributes
    ----------
    x, y : float
        Position in the map frame, m.
    heading : float
        Walking direction, rad (while standing: the direction it last walked; at the start: the
        direction of the first segment).
    vx, vy : float
        World-frame velocity, m/s.
    finished : bool
        Whether the last route point has been reached.
    """

    x: float
    y: float
    heading: float
    vx: float
    vy: float
    finished: bool


def pause_seconds(route: PersonRoute) -> list[float]:
    """Total pause time ``P_i`` at each route point ``i``, s (the route's pauses summed)."""
    out = [0.0] * len(np.asarray(route.waypoints).reshape(-1, 2))
    for p in route.pauses:
        out[p.at] += float(p.seconds)
    return out


class WalkingPerson:
    """A person walking a :class:`~rldwa.world.scenario.PersonRoute` (see the module docstring).

    Parameters
    ----------
    route : PersonRoute
        Waypoints (N, 2) in m, speed in m/s, pauses and start delay in s.
    radius : float
        Body disc radius, m (LiDAR and collisions).

    Raises
    ------
    ScenarioError
        If the route has no waypoint, a non-positive speed or a pause at a point it does not have.
    """

    def __init__(self, route: PersonRoute, radius: float) -> None:
        wp = np.asarray(route.waypoints, dtype=float).reshape(-1, 2)
        if len(wp) == 0:
            raise ScenarioError("person.route needs at least one waypoint")
        if not (math.isfinite(route.speed) and route.speed > 0):
            raise ScenarioError(f"person.speed must be positive, got {route.speed}")
        n = len(wp)
        pause = [0.0] * n
        for p in route.pauses:
            if not 0 <= p.at < n:
                raise ScenarioError(f"person.pauses: 'at' {p.at} is not a route point (0..{n - 1})")
            pause[p.at] += float(p.seconds)
        self.route = route
        self.radius = float(radius)
        self._wp = [(float(x), float(y)) for x, y in wp]
        seg = np.diff(wp, axis=0)
        self._len = [float(v) for v in np.hypot(seg[:, 0], seg[:, 1])]
        # Unit direction of each segment (a zero-length segment inherits the previous direction).
        dirs: list[tuple[float, float, float]] = []
        last = (1.0, 0.0, 0.0)
        for (dx, dy), ln in zip(seg.tolist(), self._len, strict=True):
            if ln > 1e-12:
                last = (dx / ln, dy / ln, math.atan2(dy, dx))
            dirs.append(last)
        # Segments before the first non-degenerate one take its direction.
        first = next((d for d, ln in zip(dirs, self._len, strict=True) if ln > 1e-12), last)
        for k in range(len(dirs)):
            if self._len[k] > 1e-12:
                break
            dirs[k] = first
        self._dir = dirs
        speed = float(route.speed)
        arr = [float(route.start_delay)]
        dep = []
        for i in range(n):
            dep.append(arr[i] + pause[i])
            if i < n - 1:
                arr.append(dep[i] + self._len[i] / speed)
        self._arr = arr
        self._dep = dep
        self._speed = speed
        self._pause = pause

    @property
    def waypoints(self) -> np.ndarray:
        """Route points, m, shape (N, 2)."""
        return np.array(self._wp)

    def arrival_time(self, i: int) -> float:
        """Time at which the person reaches route point ``i`` (0-based; negative counts back), s."""
        return self._arr[i]

    def departure_time(self, i: int) -> float:
        """Time at which the person leaves route point ``i`` (after its pauses), s."""
        return self._dep[i]

    @property
    def finish_time(self) -> float:
        """Arrival time at the last route point, s."""
        return self._arr[-1]

    def state(self, t: float) -> PersonState:
        """The person at time ``t`` (s): position, heading, world velocity and ``finished``."""
        n = len(self._wp)
        if n == 1 or t >= self._arr[-1]:
            x, y = self._wp[-1]
            h = self._dir[-1][2] if self._dir else 0.0
            return PersonState(x, y, h, 0.0, 0.0, n == 1 or t >= self._arr[-1])
        # Index of the last point whose arrival time is <= t (clamped to 0 before the start).
        i = max(bisect.bisect_right(self._arr, t) - 1, 0)
        x, y = self._wp[i]
        if t < self._dep[i]:  # standing at point i
            h = self._dir[i - 1][2] if i > 0 else self._dir[0][2]
            return PersonState(x, y, h, 0.0, 0.0, False)
        ux, uy, h = self._dir[i]
        s = (t - self._dep[i]) * self._speed
        return PersonState(x + s * ux, y + s * uy, h, self._speed * ux, self._speed * uy, False)

    def positions(self, t: np.ndarray) -> np.ndarray:
        """Positions (M, 2), m, at the times ``t`` (M,) s (a loop over :meth:`state`)."""
        return np.array([self.state(float(ti))[:2] for ti in np.ravel(t)]).reshape(-1, 2)


class SteppedRoute:
    """What a walker stepped with the world keeps of its route (the base of the social-force
    and the avoiding walkers): the route, its closed-form walk (which validates it), the body
    radius, the map, the route points (N, 2) and the pause time at each (s)."""

    def __init__(self, route: PersonRoute, radius: float, grid: OccupancyGrid) -> None:
        self.route = route
        self.scripted = WalkingPerson(route, radius)  # validates the route
        self.radius = float(radius)
        self.grid = grid
        self._wp = np.asarray(route.waypoints, dtype=float).reshape(-1, 2)
        self._pause = pause_seconds(route)
