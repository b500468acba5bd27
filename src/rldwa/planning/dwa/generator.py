"""DWA trajectory generator (Nav2 DWB ``StandardTrajectoryGenerator`` semantics, vectorised).

The dynamic window is the set of velocities reachable within one control period ``dt`` from the
current velocity ``v0`` under the acceleration limits, intersected with the velocity limits::

    [max(v_min, v0 - a dt), min(v_max, v0 + a dt)]          per axis

(if ``v0`` lies outside the limits the window is clipped into them). The window is sampled on a
regular grid -- ``vx_samples x vy_samples`` for an omnidirectional base, whose yaw rate is the one
the base will execute for the heading controller's command (given by the caller:
:meth:`rldwa.limits.KinematicLimits.executed_omega`), ``vx_samples x vy_samples x
vtheta_samples`` for an omnidirectional base whose DWA chooses the yaw rate too
(``sample_omega``: plain Nav2 DWB on a holonomic robot), or ``vx_samples x vtheta_samples``
for a differential base --
and every candidate twist is held constant over ``sim_time`` and rolled out in closed form
(:func:`rldwa.geometry.integrate_twist`) at ``t = dt, sim_step, 2 sim_step, ..., sim_time``
(``dt``, the control period, is where the robot really is at the next cycle), all at once.

The sampling and the rollouts run in compiled kernels (:mod:`rldwa.planning.dwa.kernels`), bit for
bit equal to their NumPy references (:meth:`TrajectoryGenerator.samples_reference`,
:meth:`TrajectoryGenerator.rollout_reference`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from rldwa.config import DwaConfig
from rldwa.limits import KinematicLimits
from rldwa.planning.dwa import kernels


class Trajectories(NamedTuple):
    """All candidate rollouts of one planning cycle.

    Attributes
    ----------
    twists : ndarray, shape (N, 3)
        Candidate body twists ``[vx, vy, omega]``, m/s and rad/s.
    poses : ndarray, shape (N, T, 3)
        World poses ``[x, y, theta]`` at ``times``, m and rad.
    times : ndarray, shape (T,)
        Rollout times after now, s: ``dt``, then multiples of ``sim_step`` up to ``sim_time``.
    start : ndarray, shape (3,)
        The start pose.
    """

    twists: np.ndarray
    poses: np.ndarray
    times: np.ndarray
    start: np.ndarray


class TrajectoryGenerator:
    """Samples the dynamic window and rolls the samples out.

    Parameters
    ----------
    limits : KinematicLimits
        Velocity and acceleration limits; a base with ``max_vy > 0`` is holonomic: it samples
        (vx, vy) with the given yaw rate, else (vx, omega) with vy = 0.
    dwa : DwaConfig
        Sample counts, ``sim_time`` and ``sim_step``.
    dt : float
        Control period over which the window is reachable, s.
    sample_omega : bool
        Holonomic only: sample (vx, vy, omega) over the whole window instead of taking the yaw rate
        from outside (ignored for a differential base, which always samples omega).
    """

    def __init__(
        self,
        limits: KinematicLimits,
        dwa: DwaConfig,
        dt: float = 0.05,
        sample_omega: bool = False,
    ) -> None:
        self.limits = limits
        self.dwa = dwa
        self.dt = float(dt)
        self.holonomic = limits.holonomic
        self.sample_omega = bool(sample_omega) and self.holonomic
        n = max(1, round(dwa.sim_time / dwa.sim_step))
        times = dwa.sim_step * np.arange(1, n + 1, dtype=float)
        times[-1] = dwa.sim_time
        # The first control period is where the robot really goes next: check it too.
        self.times = np.unique(np.concatenate(([min(self.dt, dwa.sim_time)], times)))
        self._counts = np.array([dwa.vx_samples, dwa.vy_samples, dwa.vtheta_samples],
                                dtype=np.int64)
        self._mode = 1 if self.sample_omega else (0 if self.holonomic else 2)

    # ------------------------------------------------------------------ window
    def window(self, velocity: np.ndarray) -> np.ndarray:
        """Dynamic window (3, 2) over one control period: :meth:`KinematicLimits.window`."""
        return self.limits.window(velocity, self.dt)

    def samples(self, velocity: np.ndarray, omega: float | None = None) -> np.ndarray:
        """Candidate twists (N, 3) on a regular grid over the window.

        Holonomic: ``vx_samples x vy_samples`` with the yaw rate ``omega`` (the one the base will
        execute; None or non-finite: 0);
        holonomic with ``sample_omega``: ``vx_samples x vy_samples x vtheta_samples`` (``omega``
        ignored); differential: ``vx_samples x vtheta_samples`` with ``vy = 0``. Order: vx varies
        slowest, omega fastest.
        """
        win = self.window(velocity)
        w = _finite_or_zero(omega) if self._mode == 0 else 0.0
        return kernels.linspace_grid(win, self._counts, w, self._mode)

    def samples_reference(self, velocity: np.ndarray, omega: float | None = None) -> np.ndarray:
        """NumPy reference of :meth:`samples` (``np.linspace`` and ``np.meshgrid``)."""
        win = self.window(velocity)
        w = _finite_or_zero(omega) if self._mode == 0 else 0.0
        return kernels.linspace_grid_reference(win, self._counts, w, self._mode)

    # ------------------------------------------------------------------ rollout
    def rollout(self, pose: np.ndarray, twists: np.ndarray) -> np.ndarray:
        """Poses (N, T, 3) of each constant twist from ``pose`` = ``[x, y, theta]`` at ``times``."""
        p = np.asarray(pose, dtype=float).reshape(3)
        tw = np.ascontiguousarray(twists, dtype=float).reshape(-1, 3)
        return kernels.rollout(float(p[0]), float(p[1]), float(p[2]), tw, self.times)

    def rollout_reference(self, pose: np.ndarray, twists: np.ndarray) -> np.ndarray:
        """NumPy reference of :meth:`rollout` (:func:`~rldwa.geometry.integrate_twist`)."""
        p = np.asarray(pose, dtype=float).reshape(3)
        return kernels.rollout_reference(float(p[0]), float(p[1]), float(p[2]), twists,
                                         self.times)

    def generate(
        self, pose: np.ndarray, velocity: np.ndarray, omega: float | None = None
    ) -> Trajectories:
        """Sample the window around ``velocity`` and roll every sample out from ``pose``."""
        tw = self.samples(velocity, omega)
        return Trajectories(tw, self.rollout(pose, tw), self.times, np.asarray(pose, float))


def _finite_or_zero(omega: float | None) -> float:
    """The executed yaw rate given to the holonomic DWA (None or non-finite: 0)."""
    return 0.0 if omega is None or not math.isfinite(omega) else float(omega)
