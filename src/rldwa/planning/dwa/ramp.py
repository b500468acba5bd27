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

**Go, then brake** (``brake_times``, the step-aside planner's): a sample held for the whole
horizon must not run into the wall beyond the place it is going to, so near a wall only slow
samples stay admissible, and a robot stepping aside toward a corridor wall closes on it
exponentially with the horizon as time constant (measured, ``real`` h1-corridor-turn-back seeds
14 and 19: the chosen lateral speed fell 0.51 -> 0.16 m/s over 0.4 s at 0.3-0.2 m from the
wall, and the person passed at 0.42 m, in contact). With brake times ``t_b`` every sample is
also rolled out as "ramp toward ``u`` until ``t_b``, then brake to rest" on the linear axes::

    v(t) = v(t_b) - clip(v(t_b), -a (t - t_b), a (t - t_b))        t > t_b

so the robot can go at full speed to a place by the wall and stop there. Every ``t_b`` is at
least the control period, so the first period of such a rollout is the ramp toward ``u`` and the
command is still ``u``; the next cycle plans again and, when its brake time has come, the
samples that brake at once or go slower are what stays admissible. The base's first-order lag
(``robot.actuator_tau_s``) brakes later than the ramp by ~``v tau`` only once ``v < a tau``: at
most ~5 mm at the ``real`` profile's 0.1 s and 2.5 m/s^2, inside the obstacle critic's margin.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rldwa.config import DwaConfig
from rldwa.geometry import wrap_angle
from rldwa.limits import KinematicLimits
from rldwa.planning.dwa import kernels
from rldwa.planning.dwa.generator import Trajectories, TrajectoryGenerator, _finite_or_zero


class RampTrajectoryGenerator(TrajectoryGenerator):
    """Samples the window reachable within ``sim_time``; rolls each sample out with the
    acceleration ramp from the current velocity (module docstring).

    Parameters are those of :class:`TrajectoryGenerator`, and

    brake_times : sequence of float, optional
        Brake times ``t_b``, s (module docstring): every sample is also rolled out braking to
        rest from each ``t_b``; each must lie in ``[dt, sim_time)``. Empty (default): samples
        held over the whole horizon only. With ``B`` brake times :meth:`generate` returns
        ``N (B + 1)`` candidates, each sample's held rollout first, then its braked ones in the
        order given; :attr:`brakes` (``inf`` for a held rollout) tells them apart.
    """

    def __init__(self, limits: KinematicLimits, dwa: DwaConfig, dt: float = 0.05,
                 sample_omega: bool = False, brake_times: Sequence[float] = ()) -> None:
        super().__init__(limits, dwa, dt, sample_omega)
        self._acc = np.array([limits.acc_lin, limits.acc_lin, limits.acc_ang])
        b = np.asarray(tuple(brake_times), dtype=float).reshape(-1)
        if b.size and not (np.isfinite(b).all() and (b >= self.dt - 1e-12).all()
                           and (b < dwa.sim_time).all()):
            raise ValueError(f"brake_times must lie in [dt, sim_time) = [{self.dt:g}, "
                             f"{dwa.sim_time:g}) s, got {tuple(b.tolist())}")
        #: Per rollout of a sample: ``inf`` (held), then each brake time, s.
        self.brakes = np.concatenate(([np.inf], b))

    def window(self, velocity: np.ndarray) -> np.ndarray:
        """The window (3, 2) reachable within ``sim_time`` from ``velocity``."""
        return self.limits.window(velocity, self.dwa.sim_time)

    def ramp_velocities(self, velocity: np.ndarray, twists: np.ndarray,
                        times: np.ndarray, brake: np.ndarray | None = None) -> np.ndarray:
        """Body velocities (N, K, 3) at ``times`` (K,) ramping from ``velocity`` (3,) toward each
        sample (N, 3) at the acceleration limits; a yaw rate taken from outside stays the
        sample's. ``brake`` (N,), s: each rollout's brake time (``inf``: never), after which
        its linear velocity ramps down to rest (module docstring)."""
        v0 = np.asarray(velocity, dtype=float).reshape(1, 1, 3)
        u = np.asarray(twists, dtype=float).reshape(-1, 1, 3)
        t = np.asarray(times, dtype=float).reshape(1, -1, 1)
        acc = self._acc.reshape(1, 1, 3)
        if brake is None:
            reach = acc * t
            v = v0 + np.clip(u - v0, -reach, reach)
        else:
            tb = np.asarray(brake, dtype=float).reshape(-1, 1, 1)
            reach = acc * np.minimum(t, tb)
            v = v0 + np.clip(u - v0, -reach, reach)
            down = acc[..., :2] * np.maximum(t - tb, 0.0)  # speed shed since t_b
            v[..., :2] -= np.clip(v[..., :2], -down, down)
        if self._mode == 0:  # omni with the heading controller's yaw rate: held as given
            v[..., 2] = u[..., 2]
        if not self.holonomic:
            v[..., 1] = 0.0
        return v

    def rollout_ramp(self, pose: np.ndarray, velocity: np.ndarray,
                     twists: np.ndarray, brake: np.ndarray | None = None) -> np.ndarray:
        """Poses (N, T, 3) at ``times`` of each sample executed with the ramp from ``pose``
        (heading wrapped to ``[-pi, pi)``); ``brake`` (N,) as in :meth:`ramp_velocities`.

        One compiled call (:func:`rldwa.planning.dwa.kernels.ramp_rollout`), bit-identical to
        :meth:`rollout_ramp_reference`."""
        p = np.asarray(pose, dtype=float).reshape(3)
        tw = np.ascontiguousarray(twists, dtype=float).reshape(-1, 3)
        b = (np.full(len(tw), np.inf) if brake is None
             else np.ascontiguousarray(brake, dtype=float).reshape(len(tw)))
        h = 0.5 * self.dt
        n_sub = int(np.ceil(self.times[-1] / h - 1e-9))
        out = kernels.ramp_rollout(float(p[0]), float(p[1]), float(p[2]),
                                   np.ascontiguousarray(velocity, dtype=float).reshape(3), tw, b,
                                   self._acc, self._mode == 0, self.holonomic, h, n_sub,
                                   self.times)
        out[..., 2] = wrap_angle(out[..., 2])
        return out

    def rollout_ramp_reference(self, pose: np.ndarray, velocity: np.ndarray,
                               twists: np.ndarray, brake: np.ndarray | None = None
                               ) -> np.ndarray:
        """NumPy reference of :meth:`rollout_ramp` (the midpoint rule over ``dt / 2`` substeps as
        array operations)."""
        p = np.asarray(pose, dtype=float).reshape(3)
        tw = np.asarray(twists, dtype=float).reshape(-1, 3)
        h = 0.5 * self.dt
        n_sub = int(np.ceil(self.times[-1] / h - 1e-9))
        grid = h * np.arange(n_sub + 1)
        mids = grid[:-1] + 0.5 * h
        v = self.ramp_velocities(np.asarray(velocity, dtype=float), tw, mids, brake)  # (N, S, 3)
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
        ramp (and, with ``brake_times``, braked from each: ``N (B + 1)`` candidates); an
        outside yaw rate (``omega``) is held."""
        tw = self.samples(velocity, omega)
        v = np.asarray(velocity, dtype=float).reshape(3).copy()
        if self._mode == 0:
            v[2] = _finite_or_zero(omega)
        k = len(self.brakes)
        brake = np.tile(self.brakes, len(tw))
        tw = np.repeat(tw, k, axis=0) if k > 1 else tw
        return Trajectories(tw, self.rollout_ramp(pose, v, tw, brake), self.times,
                            np.asarray(pose, float))


__all__ = ["RampTrajectoryGenerator"]
