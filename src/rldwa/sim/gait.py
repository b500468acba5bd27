"""A walking person with gait effects: lateral sway, speed jitter and short unscripted stops.

:class:`GaitPerson` wraps a :class:`~rldwa.sim.person.WalkingPerson` (the scripted route) with
a random **time warp**: the person is where the route puts it at route time ``tau(t)``, with

    d tau / d t = f(t) = 0                                  during a stop,
                       = max(0, 1 + speed_jitter n(t))       otherwise,

``n`` an Ornstein-Uhlenbeck process of unit variance and correlation time :data:`JITTER_TAU`
(s), and stops a Poisson process of rate ``stop_rate_hz`` with exponential lengths of mean
``stop_s``. While walking, the body centre also sways sideways by
``sway_amplitude sin(2 pi sway_freq_hz tau + phi)`` (m, perpendicular to the heading; the phase
advances with the route time, so the sway stops when the person stands). Velocities are the
route's scaled by ``f``. Everything is drawn at construction from the given generator on a
:data:`GRID_DT` grid up to the horizon, so :meth:`GaitPerson.state` is a deterministic function
of time (sources of the values: :mod:`rldwa.profiles`).
"""

from __future__ import annotations

import math

import numpy as np

from rldwa.config import PersonConfig
from rldwa.sim.person import PersonState, WalkingPerson

#: Correlation time of the speed modulation, s (*assumption*: a few steps).
JITTER_TAU = 2.0
#: Time grid of the warp, s.
GRID_DT = 0.05


def has_gait(cfg: PersonConfig) -> bool:
    """Whether ``cfg`` asks for any gait effect."""
    return cfg.sway_amplitude > 0 or cfg.speed_jitter > 0 or cfg.stop_rate_hz > 0


class GaitPerson:
    """The scripted walker with sway, speed jitter and stops (see the module docstring).

    Parameters
    ----------
    base : WalkingPerson
        The scripted route.
    cfg : PersonConfig
        ``sway_amplitude`` (m), ``sway_freq_hz`` (Hz), ``speed_jitter`` (relative),
        ``stop_rate_hz`` (1/s), ``stop_s`` (s).
    rng : numpy.random.Generator
        Draws the whole warp (OU noise, stops, sway phase) at construction.
    horizon : float
        Longest time queried, s (beyond it the warp continues at ``f = 1``).
    """

    def __init__(self, base: WalkingPerson, cfg: PersonConfig, rng: np.random.Generator,
                 horizon: float) -> None:
        self.base = base
        self.radius = base.radius
        self.cfg = cfg
        n = math.ceil(max(horizon, 0.0) / GRID_DT) + 2
        a = math.exp(-GRID_DT / JITTER_TAU)
        w = rng.standard_normal(n)
        ou = np.empty(n)
        ou[0] = w[0]
        scale = math.sqrt(1.0 - a * a)
        for k in range(1, n):
            ou[k] = a * ou[k - 1] + scale * w[k]
        f = np.maximum(0.0, 1.0 + cfg.speed_jitter * ou)
        if cfg.stop_rate_hz > 0:
            t = 0.0
            while True:
                t += float(rng.exponential(1.0 / cfg.stop_rate_hz))
                if t >= n * GRID_DT:
                    break
                length = float(rng.exponential(cfg.stop_s))
                f[int(t / GRID_DT):int((t + length) / GRID_DT) + 1] = 0.0
                t += length
        self._phase = float(rng.uniform(0.0, 2.0 * math.pi))
        self._f = f
        self._tau = np.concatenate(([0.0], np.cumsum(f[:-1]) * GRID_DT))
        self._n = n

    def warp(self, t: float) -> tuple[float, float]:
        """Route time ``tau(t)`` (s) and rate ``f(t)`` at time ``t`` (s)."""
        k = int(t / GRID_DT) if t > 0 else 0
        if k >= self._n - 1:
            return float(self._tau[-1] + self._f[-1] * GRID_DT + (t - (self._n - 1) * GRID_DT)), 1.0
        f = float(self._f[k])
        return float(self._tau[k] + f * (t - k * GRID_DT)), f

    def state(self, t: float) -> PersonState:
        """The person at time ``t`` (s): position with sway, heading, velocity, ``finished``."""
        tau, f = self.warp(t)
        s = self.base.state(tau)
        x, y = s.x, s.y
        walking = (s.vx != 0.0 or s.vy != 0.0) and f > 0.0
        if walking and self.cfg.sway_amplitude > 0:
            off = self.cfg.sway_amplitude * math.sin(
                2.0 * math.pi * self.cfg.sway_freq_hz * tau + self._phase)
            x -= off * math.sin(s.heading)
            y += off * math.cos(s.heading)
        return PersonState(x, y, s.heading, s.vx * f, s.vy * f, s.finished)


__all__ = ["GRID_DT", "JITTER_TAU", "GaitPerson", "has_gait"]
