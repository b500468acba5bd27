"""A short history of odometry poses, looked up at a stamp (what a ``tf2`` lookup does).

A detection captured at ``t_c`` and used at ``t > t_c`` must be placed in the map with the robot
pose **at** ``t_c``: while the robot turns at omega, the pose at use time is off by
``omega (t - t_c)`` (0.18 rad at 1.5 rad/s and 120 ms, far more than the bearing error being
controlled). :class:`PoseHistory` keeps the last ``horizon`` seconds of odometry and
interpolates between the two poses around a stamp (linear in x, y; shortest arc in theta), as
``tf2``'s ``lookupTransform`` at the message stamp does; outside the buffer it returns the
nearest end pose (``tf2`` would raise; the follower prefers a slightly wrong placement over none
and the watchdog catches stale odometry).

:func:`place` turns a :class:`~rldwa.types.PersonMeasurement` into the map frame.
"""

from __future__ import annotations

import bisect
import math
from collections import deque

from rldwa.types import Odometry, PersonMeasurement


class PoseHistory:
    """Odometry poses of the last ``horizon`` seconds, looked up by stamp.

    Parameters
    ----------
    horizon : float
        How long poses are kept, s (tf2's default cache is 10 s; 2 s covers any latency here).
    """

    def __init__(self, horizon: float = 2.0) -> None:
        self.horizon = float(horizon)
        self._t: deque[float] = deque()
        self._p: deque[tuple[float, float, float]] = deque()

    def reset(self) -> None:
        """Forget every pose."""
        self._t.clear()
        self._p.clear()

    def __len__(self) -> int:
        return len(self._t)

    def add(self, odom: Odometry) -> None:
        """Append one odometry pose (ignored when not finite or older than the newest)."""
        t = float(odom.stamp)
        if not all(math.isfinite(v) for v in (t, odom.x, odom.y, odom.theta)):
            return
        if self._t and t < self._t[-1]:
            return
        if self._t and t == self._t[-1]:
            self._p[-1] = (float(odom.x), float(odom.y), float(odom.theta))
            return
        self._t.append(t)
        self._p.append((float(odom.x), float(odom.y), float(odom.theta)))
        while len(self._t) > 2 and self._t[1] < t - self.horizon:
            self._t.popleft()
            self._p.popleft()

    def lookup(self, stamp: float) -> tuple[float, float, float] | None:
        """The pose ``(x, y, theta)`` (m, rad) at ``stamp`` (s), or ``None`` when empty."""
        if not self._t:
            return None
        ts = self._t
        if stamp <= ts[0]:
            return self._p[0]
        if stamp >= ts[-1]:
            return self._p[-1]
        i = bisect.bisect_right(ts, stamp)  # ts[i - 1] <= stamp < ts[i]
        t0, t1 = ts[i - 1], ts[i]
        a = (stamp - t0) / (t1 - t0)
        p0, p1 = self._p[i - 1], self._p[i]
        dth = math.remainder(p1[2] - p0[2], 2.0 * math.pi)
        th = math.remainder(p0[2] + a * dth, 2.0 * math.pi)
        return (p0[0] + a * (p1[0] - p0[0]), p0[1] + a * (p1[1] - p0[1]), th)


def place(z: PersonMeasurement, pose: tuple[float, float, float]) -> PersonMeasurement:
    """``z`` in the map frame: a ``base`` measurement transformed by the robot ``pose``.

    A ``map`` measurement is returned unchanged.
    """
    if z.frame != "base":
        return z
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return PersonMeasurement(pose[0] + c * z.x - s * z.y, pose[1] + s * z.x + c * z.y, z.stamp,
                             z.track_id, "map")


__all__ = ["PoseHistory", "place"]
