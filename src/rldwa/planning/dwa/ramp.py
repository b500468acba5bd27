"""Acceleration-limited rollouts over the whole reachable window (Nav2 DWB's
``StandardTrajectoryGenerator``), for the retreat planner.

:class:`~rldwa.planning.dwa.generator.TrajectoryGenerator` samples the window reachable within
*one control period* and holds each sample constant over ``sim_time`` (DWB's
``LimitedAccelGenerator``, the original DWA). That is right for following, but it cannot see a
manoeuvre that needs more than one period of acceleration: a robot driving at 0.6 m/s toward a
person who turned back only has candidates that keep driving at >= 0.47 m/s for 1.7 s, so the
best of them is a fast swerve past the person (toward the wall beside them) and never "brake and
back off" (measured: random-17, ``real``, the retreat held 0.5-0.6 m/s forward for 0.9 s and
ended cornered with 1 of 100 candidates admissible).

Here the window is the set reachable within ``sim_time`` (``KinematicLimits.window(v0,
sim_time)``: for the robot's limits the whole velocity space), sampled on the same grid, and
every sample ``u`` is rolled out as the base would execute it: each axis accelerates from the
current velocity ``v0`` toward ``u`` at its acceleration limit ``a`` (``acc_lin`` for vx, vy,
``acc_ang`` for omega) and then holds it::

    v(t) = v0 + clip(u - v0, -a t, a t)

integrated with the midpoint rule (step ``dt / 2``) and sampled at the generator's ``times``. An
omnidirectional base whose yaw rate comes from outside keeps that yaw rate (as
:class:`TrajectoryGenerator`). The command is the sample ``u`` itself (DWB's ``cmd_vel``): the
base ramps to it under its acceleration limit, as the rollout assumed.
"""

from __future__ import annotations

import numpy as np

from rldwa.config import DwaConfig
from rldwa.geometry import wrap_angle
from rldwa.limits import KinematicLimits
from rldwa.planning.dwa.generator import Trajectories, TrajectoryGenerator, _finite_or_zero


class RampTrajectoryGenerator(TrajectoryGenerator):
    """Samples the window reachable within ``sim_time``; rolls each sample out with the
    acceleration ramp from the current velocity (module docstring).

    Parameters are those of :class:`TrajectoryGenerator`.
    """

    def __init__(self, limits: KinematicLimits, dwa: DwaConfig, dt: float = 0.05,
                 sample_omega: bool = False) -> None:
        super().__init__(limits, dwa, dt, sample_omega)
        self._acc = np.array([limits.acc_lin, limits.acc_lin, limits.acc_ang])

    def window(self, velocity: np.ndarray) -> np.ndarray:
        """The window (3, 2) reachable within ``sim_time`` from ``velocity``."""
        return self.limits.window(velocity, self.dwa.sim_time)

    def ramp_velocities(self, velocity: np.ndarray, twists: np.ndarray,
                        times: np.ndarray) -> np.ndarray:
        """Body velocities (N, K, 3) at ``times`` (K,) ramping from ``velocity`` (3,) toward each
        sample (N, 3) at the acceleration limits; a yaw rate taken from outside stays the
        sample's."""
        v0 = np.asarray(velocity, dtype=float).reshape(1, 1, 3)
        u = np.asarray(twists, dtype=float).reshape(-1, 1, 3)
        reach = self._acc.reshape(1, 1, 3) * np.asarray(times, dtype=float).reshape(1, -1, 1)
        v = v0 + np.clip(u - v0, -reach, reach)
        if self._mode == 0:  # omni with the heading controller's yaw rate: held as given
            v[..., 2] = u[..., 2]
        if not self.holonomic:
            v[..., 1] = 0.0
        return v

    def rollout_ramp(self, pose: np.ndarray, velocity: np.ndarray,
                     twists: np.ndarray) -> np.ndarray:
        """Poses (N, T, 3) at ``times`` of each sample executed with the ramp from ``pose``
        (heading wrapped to ``[-pi, pi)``)."""
        p = np.asarray(pose, dtype=float).reshape(3)
        tw = np.asarray(twists, dtype=float).reshape(-1, 3)
        h = 0.5 * self.dt
        n_sub = int(np.ceil(self.times[-1] / h - 1e-9))
        grid = h * np.arange(n_sub + 1)
        mids = grid[:-1] + 0.5 * h
        v = self.ramp_velocities(np.asarray(velocity, dtype=float), tw, mids)  # (N, S, 3)
        th_steps = np.concatenate((np.zeros((len(tw), 1)), np.cumsum(v[..., 2] * h, axis=1)),
                                  axis=1) + p[2]  # heading at the grid points (N, S+1)
        th_mid = 0.5 * (th_steps[:, :-1] + th_steps[:, 1:])
        c, s = np.cos(th_mid), np.sin(th_mid)
        dx = (c * v[..., 0] - s * v[..., 1]) * h
        dy = (s * v[..., 0] + c * v[..., 1]) * h
        xs = np.concatenate((np.zeros((len(tw), 1)), np.cumsum(dx, axis=1)), axis=1) + p[0]
        ys = np.concatenate((np.zeros((len(tw), 1)), np.cumsum(dy, axis=1)), axis=1) + p[1]
        out = np.empty((len(tw), len(self.times), 3))
        for k, t in enumerate(self.times):  # times lie on or between grid points: interpolate
            j = min(int(t / h + 1e-9), n_sub - 1)
            f = (t - grid[j]) / h
            out[:, k, 0] = xs[:, j] + f * (xs[:, j + 1] - xs[:, j])
            out[:, k, 1] = ys[:, j] + f * (ys[:, j + 1] - ys[:, j])
            out[:, k, 2] = th_steps[:, j] + f * (th_steps[:, j + 1] - th_steps[:, j])
        out[..., 2] = wrap_angle(out[..., 2])
        return out

    def generate(self, pose: np.ndarray, velocity: np.ndarray,
                 omega: float | None = None) -> Trajectories:
        """Sample the window reachable within ``sim_time`` and roll every sample out with the
        ramp; an outside yaw rate (``omega``) is held."""
        tw = self.samples(velocity, omega)
        v = np.asarray(velocity, dtype=float).reshape(3).copy()
        if self._mode == 0:
            v[2] = _finite_or_zero(omega)
        return Trajectories(tw, self.rollout_ramp(pose, v, tw), self.times,
                            np.asarray(pose, float))


__all__ = ["RampTrajectoryGenerator"]
