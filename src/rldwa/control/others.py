"""Other people near the robot: positions and velocities for the personal-space critic.

The perception reports, besides the followed person, the other people it located in a frame
(``FollowerInput.others``). :class:`OthersTracker` keeps a short memory of them: each
measurement is associated with the nearest known person within ``GATE`` m (greedy nearest
first), whose velocity becomes an exponentially smoothed finite difference; unmatched
measurements start a new entry (velocity 0); an entry unseen for ``FORGET`` s is dropped. The
robot then keeps ``min_distance`` from them too, on their predicted motion.

An entry is extrapolated while unseen, and the scan can show that nobody is where it is
predicted: :meth:`OthersTracker.clear_free` drops an entry unseen for ``CLEAR_AFTER`` s whose
predicted body (a disc of ``BODY_RADIUS``) the newest scan sees through: every beam within the
disc's angular extent reaches more than ``BODY_RADIUS`` beyond its centre (the free-space
clearing of Nav2's obstacle layer, for the people it remembers). Measured before (``real``,
omni-rl, random apartments 0-29): 13 % of the rows the navigator got (1,523 of 11,550) lay
more than 0.5 m from every person, 267 of them within 1.6 m of the robot; in random-394 an
entry of a walker seen 2 s before, extrapolated at a velocity of camera noise, stood 0.8 m
east of the robot in free space while the lost target walked at it from the west and the other
walker stood north, and the step-aside went south-west, into the target's way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from rldwa.types import LaserScan, PersonMeasurement

#: Association radius, m.
GATE = 0.8
#: An entry unseen this long is forgotten, s (as the target's ``predict_horizon``: someone who
#: walked at the robot and left the camera's view beside it is most likely still there). On
#: random-0, run seed 2, a scripted walker seen in a few frames only walks into the robot from
#: the side: 24 contact steps at 1 s, 20 at 3 s (its velocity is under-estimated; tracking people
#: in the LiDAR scan would be needed).
FORGET = 3.0
#: Weight of a new finite-difference velocity, (0, 1].
SMOOTH = 0.3
#: Velocities are clipped to this walking speed, m/s.
MAX_SPEED = 1.5
#: An entry unseen this long may be cleared by the scan, s (a few camera frames: one measured
#: now is where it was measured).
CLEAR_AFTER = 0.2
#: The body the scan must see through to clear an entry: its radius, m (the simulated person's
#: ``person.radius``, a shoulder half-width).
BODY_RADIUS = 0.25


class OthersTracker:
    """Nearest-neighbour memory of the other people (module docstring)."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Forget everyone."""
        self._x: list[np.ndarray] = []
        self._v: list[np.ndarray] = []
        self._t: list[float] = []

    def update(self, time: float, measurements: Sequence[PersonMeasurement]) -> None:
        """Fuse this step's measurements (non-finite ones are ignored) and forget stale entries."""
        free = list(range(len(self._x)))
        for m in measurements:
            if not (math.isfinite(m.x) and math.isfinite(m.y) and math.isfinite(m.stamp)):
                continue
            z = np.array([m.x, m.y], dtype=float)
            best, best_d = -1, GATE
            for i in free:
                d = float(np.hypot(*(z - self._x[i])))
                if d < best_d:
                    best, best_d = i, d
            if best < 0:
                self._x.append(z)
                self._v.append(np.zeros(2))
                self._t.append(float(m.stamp))
                continue
            free.remove(best)
            dt = float(m.stamp) - self._t[best]
            if dt > 1e-6:
                v = (z - self._x[best]) / dt
                s = float(np.hypot(*v))
                if s > MAX_SPEED:
                    v *= MAX_SPEED / s
                self._v[best] = (1 - SMOOTH) * self._v[best] + SMOOTH * v
            self._x[best], self._t[best] = z, float(m.stamp)
        keep = [i for i, t in enumerate(self._t) if time - t <= FORGET]
        self._keep(keep)

    def clear_free(self, time: float, scan: LaserScan | None,
                   pose: tuple[float, float, float]) -> None:
        """Drop the entries unseen for :data:`CLEAR_AFTER` s whose predicted body the scan
        (robot frame, taken at ``pose``, map frame) sees through (module docstring). Beams that
        are NaN, negative or ``-inf`` (REP 117: something closer than ``range_min``) never
        clear; ``+inf`` (nothing in range) does."""
        if scan is None or not self._x:
            return
        r = np.asarray(scan.ranges, dtype=float)
        n = r.size
        inc = float(scan.angle_increment)
        if n == 0 or not (math.isfinite(inc) and inc > 0.0 and math.isfinite(scan.angle_min)):
            return
        with np.errstate(invalid="ignore"):
            reach = np.where(np.isnan(r) | (r < 0.0), 0.0, r)  # -inf is < 0: blocked
        full = n * inc >= 2.0 * math.pi - 1.5 * inc
        keep = []
        for i, (x, v, t) in enumerate(zip(self._x, self._v, self._t, strict=True)):
            if time - t < CLEAR_AFTER:
                keep.append(i)
                continue
            p = x + v * max(0.0, time - t)
            dx, dy = float(p[0]) - pose[0], float(p[1]) - pose[1]
            d = math.hypot(dx, dy)
            if d <= BODY_RADIUS:
                keep.append(i)
                continue
            half = math.asin(BODY_RADIUS / d)
            bearing = math.remainder(math.atan2(dy, dx) - pose[2], 2.0 * math.pi)
            lo = math.ceil((bearing - half - float(scan.angle_min)) / inc)
            hi = math.floor((bearing + half - float(scan.angle_min)) / inc)
            j = np.arange(lo, hi + 1)
            if full:
                j = np.mod(j, n)
            elif lo < 0 or hi >= n:
                keep.append(i)  # partly outside the scan's field of view
                continue
            if hi < lo or not bool(np.all(reach[j] > d + BODY_RADIUS)):
                keep.append(i)
        self._keep(keep)

    def _keep(self, keep: list[int]) -> None:
        """Keep only the entries at the indices ``keep`` (in order)."""
        self._x = [self._x[i] for i in keep]
        self._v = [self._v[i] for i in keep]
        self._t = [self._t[i] for i in keep]

    def states(self, time: float, max_age: float = math.inf) -> np.ndarray:
        """``[x, y, vx, vy]`` rows (K, 4) predicted to ``time`` (s), m and m/s, of the entries
        seen within ``max_age`` s."""
        rows = [np.r_[x + v * max(0.0, time - t), v]
                for x, v, t in zip(self._x, self._v, self._t, strict=True)
                if time - t <= max_age]
        return np.array(rows, dtype=float).reshape(-1, 4)


__all__ = ["OthersTracker"]
