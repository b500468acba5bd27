"""Walkers stepped with the world: the scripted route walker and a social-force pedestrian.

``person.behaviour`` (:class:`~rldwa.config.PersonConfig`) chooses how the followed person moves,
``person.others_behaviour`` how the scenario's other walkers move:

- ``scripted`` (:class:`ScriptedWalker`): the closed-form route of
  :class:`~rldwa.sim.person.WalkingPerson`; never yields (the worst case for the follower);
- ``avoiding`` (:class:`~rldwa.sim.avoidance.AvoidingWalker`; others only, their default): the
  route, giving way to the robot and the other walkers by velocity obstacles;
- ``yielding`` (:class:`SocialForceWalker`): the social force model of D. Helbing and
  P. Molnar, "Social force model for pedestrian dynamics", Phys. Rev. E 51:4282 (1995), steering
  around the robot, the other walkers and the walls while walking its route.

Social force model (per walker ``i`` of radius ``r_i``, position ``x_i``, velocity ``v_i``)::

    dv_i/dt = (v0 e_i - v_i) / tau                                 drive to the next route point
            + sum_j w(phi_ij) (V0 / sigma) exp(-b_ij / sigma) n_ij  other bodies (robot, walkers)
            + (U0 / R) exp(-d_iW / R) n_iW                          the nearest wall

``e_i`` the unit vector to the next route point, ``b_ij = |x_i - x_j| - r_i - r_j`` the gap
between the discs (the circular simplification of the paper's elliptical potential),
``n_ij`` the unit vector from ``j`` to ``i``, ``d_iW`` the distance to the nearest obstacle cell
and ``n_iW`` the direction away from it (the map's distance-field gradient), and ``w = 1`` when
``j`` lies within +-100 deg of ``e_i`` (in sight), else ``c = 0.5`` (the paper's field of view).
Values from the paper: ``tau = 0.5`` s, ``V0 = 2.1`` m^2/s^2, ``sigma = 0.3`` m, ``U0 = 10``
m^2/s^2, ``R = 0.2`` m; the speed is capped at 1.3 ``v0`` (the paper's ``v_max``). Integrated
with semi-implicit Euler at the control period; a step that would overlap the map is not taken
(the walker stops there). A route point counts as reached within ``REACH`` m; pauses and the
start delay are kept as in the scripted route.

Existing libraries were checked first (issue #10): JuPedSim 1.4.2 (its wheel, read here) walks
agents in its own geometry (shapely polygons, so our occupancy-grid maps would need
polygonising) and its ``Agent.position`` is read-only, so the robot, whose position the host
sets every step, cannot be one of its agents; it does not fit the 20 Hz step loop here. This
model is a few NumPy lines per walker and step.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from rldwa.sim.avoidance import AvoidingWalker
from rldwa.sim.person import PersonState, SteppedRoute, WalkingPerson
from rldwa.world.grid import OccupancyGrid
from rldwa.world.scenario import PersonRoute

TAU = 0.5
V0_BODY = 2.1
SIGMA = 0.3
U0_WALL = 10.0
R_WALL = 0.2
FOV_HALF = math.radians(100.0)
BEHIND_WEIGHT = 0.5
SPEED_CAP = 1.3
#: A route point counts as reached within this distance, m.
REACH = 0.3


class Walker(Protocol):
    """What the simulator steps: a walker that moves given the bodies around it."""

    radius: float

    def reset(self) -> PersonState:
        """Back to the start (time 0)."""
        ...

    def advance(self, t: float, dt: float, bodies: np.ndarray) -> PersonState:
        """The walker at time ``t`` after one step of ``dt`` s among ``bodies`` (K, 3) [x, y, r]."""
        ...


class ClosedFormWalk(Protocol):
    """A walk given as a function of time (:class:`WalkingPerson`, ``GaitPerson``)."""

    radius: float

    def state(self, t: float) -> PersonState:
        """The walker at time ``t``, s."""
        ...


class ScriptedWalker:
    """The closed-form route walker (ignores everyone): ``advance`` is ``WalkingPerson.state``."""

    def __init__(self, route: PersonRoute, radius: float) -> None:
        self.person: WalkingPerson | ClosedFormWalk = WalkingPerson(route, radius)
        self.radius = float(radius)

    @classmethod
    def of(cls, walk: ClosedFormWalk) -> ScriptedWalker:
        """A scripted walker over any closed-form walk (e.g. a
        :class:`~rldwa.sim.gait.GaitPerson` of the ``real`` profile)."""
        w = cls.__new__(cls)
        w.person = walk
        w.radius = float(walk.radius)
        return w

    def state(self, t: float) -> PersonState:
        """The route position at any time ``t``, s."""
        return self.person.state(t)

    def reset(self) -> PersonState:
        """The state at time 0."""
        return self.person.state(0.0)

    def advance(self, t: float, dt: float, bodies: np.ndarray) -> PersonState:
        """The route position at ``t`` (``dt`` and ``bodies`` are ignored)."""
        return self.person.state(t)


class SocialForceWalker(SteppedRoute):
    """A route walker that yields: Helbing & Molnar's social force model (module docstring).

    Parameters
    ----------
    route : PersonRoute
        Waypoints (N, 2) m, desired speed ``v0`` m/s, pauses and start delay s.
    radius : float
        Body radius, m.
    grid : OccupancyGrid
        The map (walls repel; a step into an obstacle is not taken).
    """

    def __init__(self, route: PersonRoute, radius: float, grid: OccupancyGrid) -> None:
        super().__init__(route, radius, grid)
        self.reset()

    def reset(self) -> PersonState:
        """Back to route point 0, standing, at time 0."""
        self._x = self._wp[0].copy()
        self._v = np.zeros(2)
        self._k = 1 if len(self._wp) > 1 else 0
        self._wait_until = float(self.route.start_delay) + self._pause[0]
        self._finished = len(self._wp) == 1
        self._heading = self.scripted.state(0.0).heading
        return self._state()

    def _state(self) -> PersonState:
        return PersonState(float(self._x[0]), float(self._x[1]), self._heading,
                           float(self._v[0]), float(self._v[1]), self._finished)

    def _wall_force(self, x: np.ndarray) -> np.ndarray:
        g = self.grid
        edt = g.distance_field()
        rows, cols = g.world_to_cell(x[None, :])
        r, c = int(rows[0]), int(cols[0])
        h, w = edt.shape
        if not (1 <= r < h - 1 and 1 <= c < w - 1) or not math.isfinite(edt[r, c]):
            return np.zeros(2)
        grad = np.array([edt[r, c + 1] - edt[r, c - 1], edt[r + 1, c] - edt[r - 1, c]])
        norm = float(np.hypot(*grad))
        if norm < 1e-9:
            return np.zeros(2)
        return (U0_WALL / R_WALL) * math.exp(-float(edt[r, c]) / R_WALL) * grad / norm

    def _desired(self, t: float) -> tuple[np.ndarray, float]:
        """Unit direction to the next route point and the desired speed (0 while waiting)."""
        if self._finished or t < self._wait_until:
            return np.zeros(2), 0.0
        d = self._wp[self._k] - self._x
        dist = float(np.hypot(*d))
        if dist < REACH:
            self._wait_until = t + self._pause[self._k]
            if self._k == len(self._wp) - 1:
                self._finished = True
                return np.zeros(2), 0.0
            self._k += 1
            return self._desired(t)
        return d / dist, float(self.route.speed)

    def advance(self, t: float, dt: float, bodies: np.ndarray) -> PersonState:
        """One semi-implicit Euler step of ``dt`` s to time ``t`` among ``bodies`` (K, 3)."""
        e, v0 = self._desired(t)
        acc = (v0 * e - self._v) / TAU
        b = np.asarray(bodies, dtype=float).reshape(-1, 3)
        if len(b):
            rel = self._x[None, :] - b[:, :2]
            dist = np.maximum(np.hypot(rel[:, 0], rel[:, 1]), 1e-6)
            n = rel / dist[:, None]
            gap = dist - self.radius - b[:, 2]
            mag = (V0_BODY / SIGMA) * np.exp(-np.maximum(gap, 0.0) / SIGMA)
            look = e if v0 > 0 else (self._v / max(float(np.hypot(*self._v)), 1e-9))
            cos_phi = -(n @ look)  # direction to the other body vs the walking direction
            weight = np.where(cos_phi >= math.cos(FOV_HALF), 1.0, BEHIND_WEIGHT)
            acc = acc + (weight * mag) @ n
        acc = acc + self._wall_force(self._x)
        v = self._v + acc * dt
        speed = float(np.hypot(*v))
        cap = SPEED_CAP * float(self.route.speed)
        if speed > cap:
            v *= cap / speed
        x = self._x + v * dt
        if float(self.grid.clearance(x[None, :])[0]) < self.radius:
            v = np.zeros(2)
        else:
            self._x = x
        self._v = v
        if float(np.hypot(*v)) > 0.05:
            self._heading = math.atan2(v[1], v[0])
        return self._state()


def make_walker(route: PersonRoute, radius: float, behaviour: str,
                grid: OccupancyGrid) -> ScriptedWalker | SocialForceWalker | AvoidingWalker:
    """The walker for ``person.behaviour`` or ``person.others_behaviour`` (``scripted``,
    ``yielding`` or ``avoiding``)."""
    if behaviour == "avoiding":
        return AvoidingWalker(route, radius, grid)
    if behaviour == "yielding":
        return SocialForceWalker(route, radius, grid)
    if behaviour == "scripted":
        return ScriptedWalker(route, radius)
    raise ValueError(
        f"person.behaviour must be 'scripted', 'yielding' or 'avoiding', got {behaviour!r}")


__all__ = ["ScriptedWalker", "SocialForceWalker", "Walker", "make_walker"]
