"""The follower's estimate of the person: filtered, predicted briefly while unseen, then held.

An alpha-beta filter (a steady-state constant-velocity Kalman filter) on the measured position:

    predict:  x^- = x + v dt
    correct:  r = z - x^-;   x = x^- + alpha r;   v = v + (beta / dt) r

While the person is unseen the estimate is extrapolated with the last velocity for at most
``predict_horizon`` seconds and then held, so a person who disappears behind a door is still
approached; after the follower's ``detection_timeout`` the estimate is considered lost.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from rldwa.types import PersonMeasurement


class TargetEstimate(NamedTuple):
    """The person estimate at a given time.

    Attributes
    ----------
    x, y : float
        Estimated position, m (map frame).
    vx, vy : float
        Estimated velocity, m/s.
    age : float
        Time since the last measurement, s.
    """

    x: float
    y: float
    vx: float
    vy: float
    age: float


class TargetEstimator:
    """Alpha-beta tracker of the person's position.

    Parameters
    ----------
    alpha, beta : float
        Position and velocity correction gains, in (0, 1].
    predict_horizon : float
        How long the estimate is extrapolated while unseen, s.
    max_speed : float
        Velocity estimates are clipped to this speed, m/s (a walking person).
    gate : float
        A measurement further than this from the prediction restarts the track, m.
    """

    def __init__(
        self,
        alpha: float = 0.5,
        beta: float = 0.1,
        predict_horizon: float = 3.0,
        max_speed: float = 1.5,
        gate: float = 1.5,
    ) -> None:
        self.alpha, self.beta = alpha, beta
        self.predict_horizon = predict_horizon
        self.max_speed = max_speed
        self.gate = gate
        self.reset()

    def reset(self) -> None:
        """Forget the person."""
        self._x = np.zeros(2)
        self._v = np.zeros(2)
        self._t: float | None = None
        self.last_seen: float | None = None

    @property
    def has_estimate(self) -> bool:
        """Whether the person was ever measured since the last reset."""
        return self.last_seen is not None

    def update(self, z: PersonMeasurement) -> None:
        """Fuse one measurement (ignored when not finite or older than the current estimate)."""
        if not (math.isfinite(z.x) and math.isfinite(z.y) and math.isfinite(z.stamp)):
            return
        zx = np.array([z.x, z.y], dtype=float)
        if self._t is None or self.last_seen is None:
            self._x, self._v, self._t = zx, np.zeros(2), float(z.stamp)
            self.last_seen = float(z.stamp)
            return
        dt = float(z.stamp) - self._t
        if dt < 0:
            return
        pred = self._x + self._v * min(dt, self.predict_horizon)
        r = zx - pred
        if float(np.hypot(*r)) > self.gate or dt > self.predict_horizon:
            self._x, self._v = zx, np.zeros(2)
        elif dt > 0:
            self._x = pred + self.alpha * r
            self._v = self._v + (self.beta / dt) * r
            speed = float(np.hypot(*self._v))
            if speed > self.max_speed:
                self._v *= self.max_speed / speed
        else:
            self._x = self._x + self.alpha * (zx - self._x)
        self._t = float(z.stamp)
        self.last_seen = float(z.stamp)

    def estimate(self, time: float) -> TargetEstimate | None:
        """The estimate at ``time`` (s), or ``None`` if the person was never seen."""
        if self._t is None or self.last_seen is None:
            return None
        age = max(0.0, time - self.last_seen)
        p = self._x + self._v * min(max(0.0, time - self._t), self.predict_horizon)
        return TargetEstimate(float(p[0]), float(p[1]), float(self._v[0]), float(self._v[1]), age)
