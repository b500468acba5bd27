"""Sensor timing of the ``real`` profile: frame clocks, bursty misses, latency, drifting odometry,
map localisation.

- :class:`FrameClock`: capture times ``k / rate`` of a sensor running at its own rate, also
  between control steps.
- :class:`MissChain`: a two-state Markov chain (hit, miss) stepped once per frame, the
  Gilbert-Elliott model of bursty losses: with ``pi`` the long-run miss fraction and ``L`` the
  mean burst length in frames, ``P(miss -> hit) = b = 1 / L`` and
  ``P(hit -> miss) = a = b pi / (1 - pi)``; the stationary miss fraction is ``a / (a + b) = pi``.
- :class:`DelayLine`: items released ``latency`` seconds after their capture stamp.
- :class:`DriftingOdometry`: integrates the true body motion with per-run scale errors on the
  travelled distance and on the turned angle (``1 + N(0, drift^2)`` each), as a visual odometry
  (the paper's RealSense T265, < 1 % drift) reports it.
- :class:`MapLocalization`: an AMCL-like map localiser that bounds the drift: at each update
  the map-frame pose is re-anchored to the true pose plus an error that wanders along the path.

All randomness comes from the generator passed in; nothing is drawn when an effect is off.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from rldwa.geometry import Pose2D


class FrameClock:
    """Capture times of a sensor at ``rate_hz`` (0: one capture at every control step).

    Parameters
    ----------
    rate_hz : float
        Frame rate, Hz.
    phase : float
        Time of the first capture, s (in ``[0, 1 / rate_hz)``).
    """

    def __init__(self, rate_hz: float, phase: float = 0.0) -> None:
        self.rate_hz = float(rate_hz)
        self.phase = float(phase)
        self._k = 0

    def reset(self, phase: float = 0.0) -> None:
        """Restart at frame 0 with the first capture at ``phase`` s."""
        self.phase = float(phase)
        self._k = 0

    def due(self, t0: float, t1: float) -> list[float]:
        """Capture times in ``(t0, t1]`` (s); with rate 0 just ``[t1]``. Advances the clock."""
        if self.rate_hz <= 0.0:
            return [t1]
        out: list[float] = []
        while True:
            tc = self.phase + self._k / self.rate_hz
            if tc > t1 + 1e-9:
                return out
            self._k += 1
            if tc > t0 + 1e-9:
                out.append(tc)


class MissChain:
    """Bursty whole-frame misses (see the module docstring).

    Parameters
    ----------
    miss_prob : float
        Long-run fraction of missed frames ``pi``, [0, 1).
    burst_frames : float
        Mean burst length ``L``, frames (>= 1).
    """

    def __init__(self, miss_prob: float, burst_frames: float) -> None:
        self.miss_prob = float(miss_prob)
        self.b = 1.0 / max(float(burst_frames), 1.0)
        pi = self.miss_prob
        self.a = min(1.0, self.b * pi / (1.0 - pi)) if pi > 0 else 0.0
        self.missing = False

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Start in the stationary distribution (one uniform from ``rng``) or in ``hit``."""
        self.missing = bool(rng.random() < self.miss_prob) if (
            rng is not None and self.miss_prob > 0) else False

    def step(self, rng: np.random.Generator) -> bool:
        """Advance one frame (one uniform draw when misses are on); True if it is missed."""
        if self.miss_prob <= 0.0:
            return False
        u = rng.random()
        self.missing = (u >= self.b) if self.missing else (u < self.a)
        return self.missing


class DelayLine:
    """Items released ``latency`` s after their stamp, oldest first."""

    def __init__(self, latency: float) -> None:
        self.latency = float(latency)
        self._q: deque[tuple[float, Any]] = deque()

    def reset(self) -> None:
        """Drop everything in flight."""
        self._q.clear()

    def push(self, stamp: float, item: Any) -> None:
        """Queue ``item`` captured at ``stamp`` (s); stamps must not decrease."""
        self._q.append((float(stamp) + self.latency, item))

    def pop_ready(self, now: float) -> list[Any]:
        """Every item whose release time is ``<= now`` (s), in capture order."""
        out = []
        q = self._q
        while q and q[0][0] <= now + 1e-9:
            out.append(q.popleft()[1])
        return out


def relative_pose(a: Pose2D, b: Pose2D) -> tuple[float, float, float]:
    """``b`` in the frame of ``a``: ``(dx, dy, dtheta)``, m and rad."""
    c, s = math.cos(a[2]), math.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    return c * dx + s * dy, -s * dx + c * dy, math.remainder(b[2] - a[2], 2.0 * math.pi)


def compose(a: tuple[float, float, float], d: tuple[float, float, float]) -> Pose2D:
    """``a`` followed by the relative motion ``d`` = ``(dx, dy, dtheta)`` in ``a``'s frame."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return Pose2D(a[0] + c * d[0] - s * d[1], a[1] + s * d[0] + c * d[1],
                  math.remainder(a[2] + d[2], 2.0 * math.pi))


class DriftingOdometry:
    """Odometry that scales every true motion increment by per-run factors.

    Parameters
    ----------
    drift : float
        Standard deviation of the scale errors on distance and on angle (0.01: 1 %).
    """

    def __init__(self, drift: float) -> None:
        self.drift = float(drift)
        self.scale_lin = 1.0
        self.scale_ang = 1.0
        self.pose = Pose2D(0.0, 0.0, 0.0)

    def reset(self, start: Pose2D, rng: np.random.Generator | None) -> None:
        """Start at the true pose ``start``; draw the run's two scale errors (2 normals)."""
        self.pose = Pose2D(float(start[0]), float(start[1]), float(start[2]))
        if rng is not None and self.drift > 0:
            e = rng.standard_normal(2) * self.drift
            self.scale_lin, self.scale_ang = 1.0 + float(e[0]), 1.0 + float(e[1])
        else:
            self.scale_lin = self.scale_ang = 1.0

    def increment(self, before: Pose2D, after: Pose2D) -> tuple[float, float, float]:
        """The odometry's version of the true motion ``before -> after``, in ``before``'s frame."""
        dx, dy, dth = relative_pose(before, after)
        return self.scale_lin * dx, self.scale_lin * dy, self.scale_ang * dth

    def at(self, before: Pose2D, after: Pose2D) -> Pose2D:
        """The odometry pose when the true pose has moved ``before -> after`` since the last
        :meth:`advance` (does not advance)."""
        return compose(self.pose, self.increment(before, after))

    def advance(self, before: Pose2D, after: Pose2D) -> Pose2D:
        """Advance by the true motion ``before -> after``; returns the new odometry pose."""
        self.pose = self.at(before, after)
        return self.pose


class MapLocalization:
    """A map localiser (Nav2 AMCL's role) on top of the drifting odometry.

    A robot that plans against a static map needs its pose *in the map*; odometry alone drifts
    without bound (measured: random-42, ``real``, 1 % scale drift, 0.23 m off after 29 m, the
    planner then believes furniture 0.3 m closer than it is and the robot is cornered by the
    person it backs away from). Nav2 runs AMCL, which re-estimates the ``map -> odom`` correction
    each time the odometry has moved ``update_dist`` or turned ``update_angle``. Modelled here:
    at each update the corrected pose is the true pose plus an error ``e`` with stationary
    distribution ``(N(0, sigma_xy^2), N(0, sigma_xy^2), N(0, sigma_theta^2))``, correlated from
    update to update as a particle filter's estimate is (its particles move with the odometry
    and are only reweighted by each scan): ``e_k = rho e_{k-1} + sqrt(1 - rho^2) sigma n_k``
    with ``rho = exp(-s / corr_dist)``, ``s`` the odometry travel since the last update and
    ``n_k`` 3 normals from the generator given to :meth:`reset` (``corr_dist = 0``: a fresh
    error at every update). Between updates the correction is held, so the odometry's drift
    since the last update is on top of it. The corrected pose is what the follower gets.

    Parameters
    ----------
    update_dist : float
        Odometry translation that triggers an update, m (0: no localiser, the odometry as is).
    update_angle : float
        Odometry rotation that triggers an update, rad.
    sigma_xy : float
        Position error after an update, per axis, m.
    sigma_theta : float
        Heading error after an update, rad.
    corr_dist : float, optional
        Correlation length of the error along the travelled distance, m (0: independent).
    """

    def __init__(self, update_dist: float, update_angle: float, sigma_xy: float,
                 sigma_theta: float, corr_dist: float = 0.0) -> None:
        self.update_dist = float(update_dist)
        self.update_angle = float(update_angle)
        self.sigma = np.array([sigma_xy, sigma_xy, sigma_theta], dtype=float)
        self.corr_dist = float(corr_dist)
        self._err = np.zeros(3)
        self._rng: np.random.Generator | None = None
        self._corr = Pose2D(0.0, 0.0, 0.0)
        self._anchor = Pose2D(0.0, 0.0, 0.0)
        #: Number of updates since :meth:`reset` (the first one at reset).
        self.updates = 0

    @property
    def active(self) -> bool:
        """Whether a localiser runs (``update_dist > 0``)."""
        return self.update_dist > 0

    def reset(self, odom: Pose2D, true: Pose2D, rng: np.random.Generator | None) -> None:
        """Localise at the start (the odometry pose ``odom``, the true pose ``true``)."""
        self._rng = rng
        self._corr = Pose2D(0.0, 0.0, 0.0)
        self._err = np.zeros(3)
        self.updates = 0
        if self.active:
            self._update(odom, true, math.inf)

    def _update(self, odom: Pose2D, true: Pose2D, travel: float) -> None:
        n = self._rng.standard_normal(3) if self._rng is not None else np.zeros(3)
        rho = math.exp(-travel / self.corr_dist) if self.corr_dist > 0 else 0.0
        self._err = rho * self._err + math.sqrt(1.0 - rho * rho) * self.sigma * n
        e = self._err
        target = (true[0] + float(e[0]), true[1] + float(e[1]), true[2] + float(e[2]))
        # corr such that compose(corr, odom) == target: corr = target (+) odom^-1
        inv = relative_pose(odom, Pose2D(0.0, 0.0, 0.0))
        self._corr = compose(target, inv)
        self._anchor = Pose2D(float(odom[0]), float(odom[1]), float(odom[2]))
        self.updates += 1

    def step(self, odom: Pose2D, true: Pose2D) -> Pose2D:
        """The map-frame pose for the odometry pose ``odom`` now (true pose ``true``); updates
        the correction first if the odometry moved far enough since the last update."""
        if not self.active:
            return Pose2D(float(odom[0]), float(odom[1]), float(odom[2]))
        dx, dy, dth = relative_pose(self._anchor, odom)
        travel = math.hypot(dx, dy)
        if travel >= self.update_dist or abs(dth) >= self.update_angle:
            self._update(odom, true, travel)
        return self.apply(odom)

    def apply(self, odom: Pose2D) -> Pose2D:
        """The map-frame pose for the odometry pose ``odom`` with the current correction."""
        if not self.active:
            return Pose2D(float(odom[0]), float(odom[1]), float(odom[2]))
        return compose(self._corr, (odom[0], odom[1], odom[2]))


__all__ = ["DelayLine", "DriftingOdometry", "FrameClock", "MapLocalization", "MissChain",
           "compose", "relative_pose"]
