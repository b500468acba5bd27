"""Other walkers who do not walk through each other: velocity obstacles along a route.

Two people in a home give way to each other: they step aside in a corridor and one waits at a
door. Scripted walkers (:class:`~rldwa.sim.pedestrians.ScriptedWalker`) are closed-form
functions of time, so two of them pass *through* each other, which no person does and which
merges their LiDAR segments into one. :class:`AvoidingWalker` walks the same route but chooses
its velocity each step by **sampling velocity obstacles**, the method of J. van den Berg, M. Lin
and D. Manocha, "Reciprocal velocity obstacles for real-time multi-agent navigation", ICRA 2008
(section V: sampled candidate velocities, the penalty below).

The route. The walker's *progress* ``s`` is the arc length of its projection on the route: the
nearest route point within :data:`PROJECTION_WINDOW` m ahead that it can walk to in a straight
line (so a route that comes back near itself, or runs behind a wall, is not mistaken for here);
``s`` never goes back and never passes the next stop (a pause, or the end) before the walker
has reached it within :data:`REACH`. ``v_pref`` points at the carrot :data:`LOOKAHEAD` m along
the route from ``s``, at the walking speed ``v0``, slowing into a stop; this pulls the walker
back onto the route after a detour. When a wall hides the carrot, it walks to the furthest route
point it can reach in a straight line (ahead of the carrot back to :data:`RETURN_REACH` m behind
``s``). Pauses and the start delay are kept as in the scripted walk.

The velocity, each step:

- candidates ``v``: ``v_pref``'s direction turned by :data:`TURNS` at the speed fractions
  :data:`SPEEDS` (the facing direction while it stands), and standing still;
- a candidate is **inadmissible** when the step ``x + v dt`` or the point ``x + v t_w``
  (:data:`WALL_LOOKAHEAD`) lies closer than the body radius to the map's obstacles, or when the
  step moves into another walker's body, where that body is at the end of the step;
- each admissible ``v`` is scored ``w / t_c(v) + |v_pref - v|`` and the least is taken, where
  ``t_c`` is the first time within :data:`HORIZON` s at which the discs ``x + v t`` and
  ``x_j + v_j t`` come within ``r + r_j +`` :data:`PASSING_GAP` of each other, over the bodies
  the walker gives way to (:func:`time_to_collision`; ``1 / t_c = 0`` beyond the horizon,
  ``t_c`` at least :data:`TC_FLOOR`; for a body already inside the gap, the radii alone);
- standing still while wanting to walk costs ``|v_pref| (1 +`` :data:`IMPATIENCE` ``t_s)``
  after ``t_s`` s of it, which walks a walker out of the penalty's local minimum at a wall
  corner (the straight way blocked, every way round a little dearer than waiting).

Who gives way to whom is a fixed **priority**: the followed person never yields (``scripted``),
and other walker ``i`` gives way to the robot (its velocity from its last two poses), the
target and the others listed before it, treating
them as not reciprocating (the plain velocity obstacle, ``v - v_j``); it keeps its body off
those listed after it (where they are and where they would walk to) and gives way to them only
while it stands (waiting, or arrived). The walkers are stepped in that order, each seeing where
those before it have just stepped (:class:`~rldwa.sim.people.People`), so no step of a walker
moves into one of higher priority. In a doorway one therefore waits, or backs off, while the
other passes, instead of both freezing face to face (the deadlock of symmetric avoidance with
no order).

The choice runs as one compiled kernel (:func:`_choose_kernel`);
:func:`choose_velocity_reference` is the plain NumPy definition the tests compare it with.

Values (assumptions, not measurements): :data:`PENALTY_WEIGHT` ``w = 1`` m (a walker at
0.5 m/s prefers standing still to a collision less than 2 s ahead), :data:`HORIZON` 3 s,
:data:`PASSING_GAP` 0.1 m (people pass with a gap of a hand's breadth or more),
:data:`IMPATIENCE` 1 per s. Only the followed person never yields to the robot (the
``scripted`` worst case); people passing by do, as people do.
"""

from __future__ import annotations

import math

import numpy as np

from rldwa.jit import njit_cached
from rldwa.sim.person import PersonState, SteppedRoute
from rldwa.world.grid import OccupancyGrid
from rldwa.world.scenario import PersonRoute

#: Weight ``w`` of the collision term ``w / t_c`` of the penalty, m.
PENALTY_WEIGHT = 1.0
#: Collisions further ahead than this are not penalised, s.
HORIZON = 3.0
#: Extra gap between two bodies the velocity obstacle keeps, m.
PASSING_GAP = 0.1
#: Shortest time to collision the penalty divides by, s (one control period: a body already
#: touching costs ``w / TC_FLOOR``, finite, so the least bad way out is still chosen).
TC_FLOOR = 0.05
#: Distance of the route carrot ahead of the walker's projection on its segment, m.
LOOKAHEAD = 0.8
#: Spacing and reach of the route points tried, ahead of the carrot back to behind the
#: walker's progress, when the carrot is hidden behind a corner, m.
RETURN_STEP = 0.2
RETURN_REACH = 5.0
#: Time ahead at which a candidate velocity must still keep the body off the walls, s.
WALL_LOOKAHEAD = 0.4
#: How far ahead of its progress the walker's projection on the route is looked for, m (a
#: detour is shorter; a route that comes back near itself later is not mistaken for here).
PROJECTION_WINDOW = 1.5
#: A route point where the walker stops (a pause, or the end) counts as reached within this, m.
REACH = 0.1
#: Growth of the cost of standing still while wanting to walk, per s of standing (times
#: ``|v_pref|``): after a second it equals stopping's own cost, so a walker held at a wall corner
#: by the penalty's local minimum walks around it.
IMPATIENCE = 1.0
#: Turns of the preferred direction sampled, rad (0 first: ties keep to the route).
TURNS = np.radians([0.0, -20.0, 20.0, -40.0, 40.0, -60.0, 60.0, -90.0, 90.0, -120.0, 120.0,
                    -150.0, 150.0, 180.0])
#: Fractions of the walking speed sampled.
SPEEDS = np.array([1.0, 0.6, 0.3])


def time_to_collision(p: np.ndarray, u: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """First time (s) at which two discs, ``p`` apart and closing at ``u``, touch.

    Solves ``|p - u t| = R`` for the smallest ``t >= 0``: with ``b = p . u``,
    ``c = |p|^2 - R^2`` and ``a = |u|^2``, ``t = (b - sqrt(b^2 - a c)) / a``.

    Parameters
    ----------
    p : ndarray, shape (..., 2)
        Position of the other body relative to this one, m.
    u : ndarray, shape (..., 2)
        Velocity of this body relative to the other (``v - v_j``), m/s.
    radius : ndarray, shape (...)
        Sum of the radii (plus any gap), m.

    Returns
    -------
    ndarray, shape (...)
        ``t_c`` in s; ``inf`` when they never touch; ``0`` when they already overlap and
        are not moving apart.
    """
    b = np.einsum("...i,...i->...", p, u)
    c = np.einsum("...i,...i->...", p, p) - radius**2
    a = np.einsum("...i,...i->...", u, u)
    disc = b * b - a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (b - np.sqrt(np.maximum(disc, 0.0))) / a
    hit = (disc >= 0.0) & (a > 1e-12) & (t >= 0.0)
    out = np.where(hit, t, np.inf)
    return np.where((c <= 0.0) & (b >= 0.0), 0.0, out)


class AvoidingWalker(SteppedRoute):
    """A route walker that gives way to other walkers (module docstring).

    Parameters
    ----------
    route : PersonRoute
        Waypoints (N, 2) m, speed ``v0`` m/s, pauses and start delay s, as a scripted walk.
    radius : float
        Body radius, m.
    grid : OccupancyGrid
        The map (walls bound the candidate velocities).
    """

    def __init__(self, route: PersonRoute, radius: float, grid: OccupancyGrid) -> None:
        super().__init__(route, radius, grid)
        self._stops = {len(self._wp) - 1} | {i for i, s in enumerate(self._pause) if s > 0}
        seg = np.hypot(*np.diff(self._wp, axis=0).T) if len(self._wp) > 1 else np.zeros(0)
        self._arc = np.concatenate(([0.0], np.cumsum(seg)))  # arc length at each point, m
        self._cos = np.cos(TURNS)
        self._sin = np.sin(TURNS)
        self.reset()

    def reset(self) -> PersonState:
        """Back to route point 0, standing, at time 0."""
        self._x = self._wp[0].copy()
        self._v = np.zeros(2)
        self._s = 0.0  # progress along the route, m (never decreases)
        self._stop = self._next_stop(1)  # the next route point where the walker must stop
        self._wait_until = float(self.route.start_delay) + self._pause[0]
        self._finished = len(self._wp) == 1
        self._heading = self.scripted.state(0.0).heading
        self._blocked_s = 0.0  # how long it has stood while wanting to walk
        return self._state()

    def _state(self) -> PersonState:
        return PersonState(float(self._x[0]), float(self._x[1]), self._heading,
                           float(self._v[0]), float(self._v[1]), self._finished)

    # ------------------------------------------------------------------ the route
    def _next_stop(self, k: int) -> int:
        """The first stop at or after route point ``k``."""
        return min(i for i in self._stops if i >= min(k, len(self._wp) - 1))

    def _segment_of(self, s: float) -> int:
        """Index ``j`` of the route segment ``j -> j + 1`` that holds arc length ``s``."""
        return min(max(int(np.searchsorted(self._arc, s, side="right")) - 1, 0),
                   len(self._wp) - 2)

    def _point_at(self, s: float) -> np.ndarray:
        """The route point ``s`` m along the route (2,)."""
        j = self._segment_of(s)
        n = self._arc[j + 1] - self._arc[j]
        f = 0.0 if n < 1e-12 else min(max((s - self._arc[j]) / n, 0.0), 1.0)
        return self._wp[j] + f * (self._wp[j + 1] - self._wp[j])

    def _project(self) -> None:
        """Progress ``_s`` to the route point nearest the walker within :data:`PROJECTION_WINDOW`
        m ahead of it that it can walk to in a straight line (not through a wall; never past
        the next stop, never back)."""
        lo = self._s
        hi = min(lo + PROJECTION_WINDOW, self._arc[self._stop])
        found: list[tuple[float, float]] = []
        j = self._segment_of(lo)
        while j < len(self._wp) - 1 and self._arc[j] <= hi:
            a, b = self._wp[j], self._wp[j + 1]
            seg = b - a
            n2 = float(seg @ seg)
            f = 0.0 if n2 < 1e-12 else float((self._x - a) @ seg) / n2
            s = min(max(self._arc[j] + f * math.sqrt(n2), lo), hi)
            found.append((math.hypot(*(self._point_at(s) - self._x)), s))
            j += 1
        for _d, s in sorted(found):
            if s <= lo:
                return  # the nearest visible point is where it is already
            if self._clear_line(self._point_at(s)):
                self._s = s
                return

    def _preferred(self, t: float, dt: float) -> np.ndarray:
        """``v_pref`` (2,) m/s: toward the route carrot at ``v0``; 0 while waiting or done."""
        if self._finished or t < self._wait_until:
            return np.zeros(2)
        self._project()
        k = self._stop
        if math.hypot(*(self._wp[k] - self._x)) <= REACH:
            self._s = self._arc[k]
            self._wait_until = t + self._pause[k]
            if k == len(self._wp) - 1:
                self._finished = True
                return np.zeros(2)
            self._stop = self._next_stop(k + 1)
            if t < self._wait_until:
                return np.zeros(2)
        end = self._arc[self._stop]
        stop = self._s + LOOKAHEAD >= end
        carrot = self._point_at(min(self._s + LOOKAHEAD, end))
        if not self._clear_line(carrot):
            # off the route behind a corner: to the furthest route point it can walk to in a
            # straight line, back to where it left the route if need be, not into the wall
            for back in np.arange(LOOKAHEAD - RETURN_STEP, -RETURN_REACH, -RETURN_STEP):
                p = self._point_at(min(max(self._s + back, 0.0), end))
                if self._clear_line(p):
                    carrot, stop = p, False
                    break
        d = carrot - self._x
        dist = math.hypot(*d)
        if dist < 1e-9:
            return np.zeros(2)
        speed = float(self.route.speed)
        if stop:
            speed = min(speed, dist / dt)  # arrive at the stop, not past it
        return d * (speed / dist)

    def _clear_line(self, to: np.ndarray) -> bool:
        """Whether the body can walk straight from where it is to ``to`` (clearance >= its
        radius at points half a cell apart along the line)."""
        return _clear_line_kernel(*self._map_args(), float(self._x[0]), float(self._x[1]),
                                  float(to[0]), float(to[1]), self.radius)

    def _map_args(self) -> tuple[np.ndarray, float, float, float, float]:
        """The map arguments of the kernels: ``(distance field (H, W) in m, origin x, origin y,
        resolution, clearance outside the map)`` (the field is the grid's own cache)."""
        g = self.grid
        return (g.distance_field(), float(g.origin[0]), float(g.origin[1]), float(g.resolution),
                0.0 if g.unknown_is_obstacle else math.inf)

    # ------------------------------------------------------------------ the step
    def advance_among(self, t: float, dt: float, yield_to: np.ndarray,
                      keep_off: np.ndarray) -> PersonState:
        """One step of ``dt`` s to time ``t``.

        Parameters
        ----------
        t, dt : float
            Time after the step and its length, s.
        yield_to : ndarray, shape (K, 5)
            Bodies ``[x, y, r, vx, vy]`` (m, m/s) this walker gives way to, with their
            positions at the end of the step (the time ``t``).
        keep_off : ndarray, shape (M, 5)
            Bodies it must not step into but does not give way to.
        """
        v_pref = self._preferred(t, dt)
        yield_to = np.asarray(yield_to, float).reshape(-1, 5)
        bodies = np.ascontiguousarray(np.concatenate(
            (yield_to, np.asarray(keep_off, float).reshape(-1, 5))))
        # a walker who stands (waits, or has arrived) makes way for anyone walking at it
        k = len(yield_to) if (v_pref[0] != 0.0 or v_pref[1] != 0.0) else len(bodies)
        vx, vy, self._blocked_s = _choose_kernel(
            float(self._x[0]), float(self._x[1]), float(v_pref[0]), float(v_pref[1]),
            self._heading, float(self.route.speed), float(dt), bodies, k,
            *self._map_args(), self.radius, self._blocked_s,
            self._cos, self._sin, SPEEDS)
        v = np.array([vx, vy])
        self._x = self._x + v * dt
        self._v = v
        if math.hypot(vx, vy) > 0.05:
            self._heading = math.atan2(vy, vx)
        return self._state()

    def advance(self, t: float, dt: float, bodies: np.ndarray) -> PersonState:
        """The :class:`~rldwa.sim.pedestrians.Walker` step: ``bodies`` (K, 3) are kept off
        (no velocities, no giving way); :class:`~rldwa.sim.people.People` calls
        :meth:`advance_among` with the priorities."""
        b = np.asarray(bodies, float).reshape(-1, 3)
        return self.advance_among(t, dt, np.zeros((0, 5)),
                                  np.column_stack((b, np.zeros((len(b), 2)))))


# ---------------------------------------------------------------------- the velocity choice
def choose_velocity_reference(
    x: np.ndarray,
    v_pref: np.ndarray,
    heading: float,
    v0: float,
    dt: float,
    bodies: np.ndarray,
    k: int,
    grid: OccupancyGrid,
    radius: float,
    blocked_s: float,
) -> tuple[np.ndarray, float]:
    """The step's velocity in plain NumPy (the definition the compiled kernel is tested on).

    Parameters
    ----------
    x, v_pref : ndarray, shape (2,)
        Position (m) and preferred velocity (m/s).
    heading : float
        Direction the walker faces, rad (the candidates' axis while it stands).
    v0 : float
        Walking speed, m/s.
    dt : float
        Step, s.
    bodies : ndarray, shape (M, 5)
        ``[x, y, r, vx, vy]``, positions at the end of the step (m, m/s); the first ``k`` are
        given way to, all are kept off.
    grid : OccupancyGrid
        The walls (:meth:`~rldwa.world.grid.OccupancyGrid.clearance`).
    radius : float
        Body radius, m.
    blocked_s : float
        How long the walker has stood while wanting to walk, s.

    Returns
    -------
    (ndarray (2,), float)
        The velocity, m/s, and the new ``blocked_s``.
    """
    speed = math.hypot(*v_pref)

    def admissible(v: np.ndarray) -> np.ndarray:
        step = x[None, :] + v * dt
        ahead = x[None, :] + v * WALL_LOOKAHEAD
        ok = (grid.clearance(step) >= radius) & (grid.clearance(ahead) >= radius)
        ok |= np.hypot(v[:, 0], v[:, 1]) < 1e-12  # standing still is always possible
        if len(bodies):
            nxt = bodies[:, :2]
            gap = radius + bodies[:, 2]
            now = np.hypot(x[0] - nxt[:, 0], x[1] - nxt[:, 1])
            after = np.hypot(step[:, None, 0] - nxt[None, :, 0],
                             step[:, None, 1] - nxt[None, :, 1])
            # into a body: overlapping after the step, and closer than now
            ok &= ~((after < gap[None, :]) & (after < now[None, :] - 1e-9)).any(axis=1)
        return ok

    def collision(v: np.ndarray) -> np.ndarray:
        if k == 0:
            return np.zeros(len(v))
        b = bodies[:k]
        p = b[None, :, :2] - x[None, None, :]
        u = v[:, None, :] - b[None, :, 3:5]
        soft = radius + b[:, 2] + PASSING_GAP
        inside = (p[..., 0] * p[..., 0] + p[..., 1] * p[..., 1]) <= soft**2
        rr = np.where(inside, radius + b[:, 2], soft)  # inside the gap: only touching counts
        tc = time_to_collision(p, u, rr).min(axis=1)
        return np.where(tc < HORIZON, PENALTY_WEIGHT / np.maximum(tc, TC_FLOOR), 0.0)

    if speed > 0.0:
        vp = v_pref[None, :]
        if admissible(vp)[0] and collision(vp)[0] == 0.0:
            return v_pref.copy(), 0.0  # the way is free
        e = v_pref / speed
    else:
        if collision(np.zeros((1, 2)))[0] == 0.0:
            return np.zeros(2), 0.0  # waiting or done, and nobody coming at it
        e = np.array([math.cos(heading), math.sin(heading)])
    dirs = np.column_stack((e[0] * np.cos(TURNS) - e[1] * np.sin(TURNS),
                            e[0] * np.sin(TURNS) + e[1] * np.cos(TURNS)))  # (T, 2)
    cand = (SPEEDS[:, None, None] * v0 * dirs[None]).reshape(-1, 2)  # (S * T, 2)
    if 0.0 < speed < v0:  # the slowed approach to a stop is a candidate too
        cand = np.vstack((v_pref[None, :], cand))
    cand = np.vstack((cand, np.zeros((1, 2))))
    cost = collision(cand) + np.hypot(cand[:, 0] - v_pref[0], cand[:, 1] - v_pref[1])
    if speed > 0.0:  # standing still while wanting to walk grows costly (impatience)
        cost[-1] += IMPATIENCE * speed * blocked_s
    cost = np.where(admissible(cand), cost, np.inf)
    best = int(np.argmin(cost))
    v = cand[best] if np.isfinite(cost[best]) else np.zeros(2)
    stands = speed > 0.0 and math.hypot(*v) < 1e-12
    return v, (blocked_s + dt if stands else 0.0)


@njit_cached(inline="always")
def _clearance_at(edt: np.ndarray, ox: float, oy: float, res: float, outside: float,
                  px: float, py: float) -> float:
    """:meth:`OccupancyGrid.clearance` of one point, m (outside the map, NaN included:
    ``outside``)."""
    fx = (px - ox) / res
    fy = (py - oy) / res
    h, w = edt.shape
    if not (0.0 <= fx < w and 0.0 <= fy < h):  # checked as floats: no cast of NaN or inf
        return outside
    return max(edt[int(fy), int(fx)] - 0.5 * res, 0.0)


@njit_cached()
def _clear_line_kernel(edt: np.ndarray, ox: float, oy: float, res: float, outside: float,
                       x0: float, y0: float, x1: float, y1: float, radius: float) -> bool:
    """Clearance >= ``radius`` at points half a cell apart from ``(x0, y0)`` (excluded) to
    ``(x1, y1)``."""
    n = max(int(math.hypot(x1 - x0, y1 - y0) / (0.5 * res)), 1)
    for i in range(1, n + 1):
        f = i / n
        if _clearance_at(edt, ox, oy, res, outside, x0 + (x1 - x0) * f,
                         y0 + (y1 - y0) * f) < radius:
            return False
    return True


@njit_cached(inline="always")
def _admissible_one(x: float, y: float, vx: float, vy: float, dt: float, bodies: np.ndarray,
                    edt: np.ndarray, ox: float, oy: float, res: float, outside: float,
                    radius: float) -> bool:
    if vx * vx + vy * vy >= 1e-24:
        if _clearance_at(edt, ox, oy, res, outside, x + vx * dt, y + vy * dt) < radius:
            return False
        if _clearance_at(edt, ox, oy, res, outside, x + vx * WALL_LOOKAHEAD,
                         y + vy * WALL_LOOKAHEAD) < radius:
            return False
    sx = x + vx * dt
    sy = y + vy * dt
    for m in range(bodies.shape[0]):
        nx = bodies[m, 0]
        ny = bodies[m, 1]
        gap = radius + bodies[m, 2]
        now = math.hypot(x - nx, y - ny)
        after = math.hypot(sx - nx, sy - ny)
        if after < gap and after < now - 1e-9:
            return False
    return True


@njit_cached(inline="always")
def _collision_one(x: float, y: float, vx: float, vy: float, bodies: np.ndarray, k: int,
                   radius: float) -> float:
    tc = math.inf
    for m in range(k):
        px = bodies[m, 0] - x
        py = bodies[m, 1] - y
        ux = vx - bodies[m, 3]
        uy = vy - bodies[m, 4]
        pp = px * px + py * py
        rr = radius + bodies[m, 2] + PASSING_GAP
        if pp <= rr * rr:  # inside the passing gap already: only touching counts
            rr = radius + bodies[m, 2]
        b = px * ux + py * uy
        c = pp - rr * rr
        a = ux * ux + uy * uy
        if c <= 0.0 and b >= 0.0:
            t = 0.0
        else:
            disc = b * b - a * c
            t = math.inf
            if disc >= 0.0 and a > 1e-12:
                t = (b - math.sqrt(disc)) / a
                if t < 0.0:
                    t = math.inf
        if t < tc:
            tc = t
    if tc < HORIZON:
        return PENALTY_WEIGHT / max(tc, TC_FLOOR)
    return 0.0


@njit_cached()
def _choose_kernel(x: float, y: float, vpx: float, vpy: float, heading: float, v0: float,
                   dt: float, bodies: np.ndarray, k: int, edt: np.ndarray, ox: float,
                   oy: float, res: float, outside: float, radius: float, blocked_s: float,
                   cos_t: np.ndarray, sin_t: np.ndarray, speeds: np.ndarray,
                   ) -> tuple[float, float, float]:
    """:func:`choose_velocity_reference`, compiled: ``(vx, vy, blocked_s)``."""
    speed = math.hypot(vpx, vpy)
    if speed > 0.0:
        if (_admissible_one(x, y, vpx, vpy, dt, bodies, edt, ox, oy, res, outside, radius)
                and _collision_one(x, y, vpx, vpy, bodies, k, radius) == 0.0):
            return vpx, vpy, 0.0
        ex = vpx / speed
        ey = vpy / speed
    else:
        if _collision_one(x, y, 0.0, 0.0, bodies, k, radius) == 0.0:
            return 0.0, 0.0, 0.0
        ex = math.cos(heading)
        ey = math.sin(heading)
    best_c = math.inf
    bx = 0.0
    by = 0.0
    n_t = cos_t.shape[0]
    first = 1 if 0.0 < speed < v0 else 0
    total = first + speeds.shape[0] * n_t + 1
    for i in range(total):
        if i < first:
            cx, cy = vpx, vpy
        elif i == total - 1:
            cx, cy = 0.0, 0.0
        else:
            j = i - first
            s = speeds[j // n_t] * v0
            q = j % n_t
            cx = s * (ex * cos_t[q] - ey * sin_t[q])
            cy = s * (ex * sin_t[q] + ey * cos_t[q])
        cost = _collision_one(x, y, cx, cy, bodies, k, radius) + math.hypot(cx - vpx, cy - vpy)
        if i == total - 1 and speed > 0.0:
            cost += IMPATIENCE * speed * blocked_s
        if cost < best_c and _admissible_one(x, y, cx, cy, dt, bodies, edt, ox, oy, res,
                                             outside, radius):
            best_c = cost
            bx = cx
            by = cy
    if not math.isfinite(best_c):
        bx = 0.0
        by = 0.0
    stands = speed > 0.0 and math.hypot(bx, by) < 1e-12
    return bx, by, (blocked_s + dt if stands else 0.0)


__all__ = ["AvoidingWalker", "choose_velocity_reference", "time_to_collision"]
