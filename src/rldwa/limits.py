"""The base's kinematic limits, derived once from :class:`~rldwa.config.RobotConfig`.

:class:`KinematicLimits` is to the stack what Nav2 DWB's ``KinematicParameters`` is to DWB: the
one object that the follower's output clamp, the DWA's dynamic window, the yaw policy's action
scale and observation bound and the training environment read. The yaw-rate limit has one source
of truth, ``RobotConfig.max_omega``; nothing else holds a copy of the number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rldwa.config import RobotConfig
from rldwa.types import STOP, Command


@dataclass(frozen=True)
class KinematicLimits:
    """Velocity and acceleration limits of the base (body frame).

    Attributes
    ----------
    max_vx, min_vx : float
        Forward speed range, m/s (``min_vx`` = ``-max_vx`` for an omnidirectional base, which may
        back up, 0 for a differential one, as Nav2's ``min_vel_x``).
    max_vy : float
        Lateral speed limit, m/s (0 for a differential base).
    max_omega : float
        Yaw-rate limit, rad/s.
    acc_lin, acc_ang : float
        Linear (per axis) and yaw acceleration limits, m/s^2 and rad/s^2.
    """

    max_vx: float
    min_vx: float
    max_vy: float
    max_omega: float
    acc_lin: float
    acc_ang: float

    @classmethod
    def from_robot(
        cls, robot: RobotConfig | None = None, holonomic: bool = True,
        min_vx: float | None = None,
    ) -> KinematicLimits:
        """The limits of ``robot`` (default :class:`RobotConfig`) on an omni or diff base."""
        r = robot or RobotConfig()
        lo = (-r.max_vx if holonomic else 0.0) if min_vx is None else float(min_vx)
        return cls(r.max_vx, lo, r.max_vy if holonomic else 0.0, r.max_omega, r.acc_lin,
                   r.acc_ang)

    @property
    def holonomic(self) -> bool:
        """Whether the base can move sideways."""
        return self.max_vy > 0.0

    # ------------------------------------------------------------------ dynamic window
    @staticmethod
    def _window(v0: float, acc: float, dt: float, lo: float, hi: float) -> tuple[float, float]:
        """``[max(lo, v0 - acc dt), min(hi, v0 + acc dt)]``, clipped into ``[lo, hi]``."""
        a = min(max(v0 - acc * dt, lo), hi)
        b = max(min(v0 + acc * dt, hi), lo)
        return a, b

    def window(self, velocity: np.ndarray, dt: float) -> np.ndarray:
        """Dynamic window ``[[vx_lo, vx_hi], [vy_lo, vy_hi], [w_lo, w_hi]]`` (3, 2) over ``dt`` s.

        ``velocity`` is the current body twist ``[vx, vy, omega]``; non-finite entries count as 0.
        For a differential base the vy window is ``[0, 0]``.
        """
        v = [x if math.isfinite(x) else 0.0
             for x in np.asarray(velocity, dtype=float).reshape(3).tolist()]
        wx = self._window(v[0], self.acc_lin, dt, self.min_vx, self.max_vx)
        wy = (self._window(v[1], self.acc_lin, dt, -self.max_vy, self.max_vy)
              if self.holonomic else (0.0, 0.0))
        ww = self._window(v[2], self.acc_ang, dt, -self.max_omega, self.max_omega)
        return np.array([wx, wy, ww], dtype=float)

    def executed_omega(self, omega_now: float, omega: float | None, dt: float) -> float:
        """The yaw rate the base will run over the next ``dt`` s for a commanded ``omega``.

        The command (None or non-finite: 0) limited to the yaw window around the current rate
        ``omega_now`` (acceleration ``acc_ang`` over ``dt``), which lies inside ``max_omega``.
        """
        w = 0.0 if omega is None or not math.isfinite(omega) else float(omega)
        w0 = float(omega_now) if math.isfinite(omega_now) else 0.0
        lo, hi = self._window(w0, self.acc_ang, dt, -self.max_omega, self.max_omega)
        return min(max(w, lo), hi)

    # ------------------------------------------------------------------ output
    def clamp(self, cmd: Command) -> Command:
        """``cmd`` clipped to the velocity limits; any non-finite component gives a stop."""
        vals = (cmd.vx, cmd.vy, cmd.omega)
        if not all(math.isfinite(v) for v in vals):
            return STOP
        vy = min(max(float(cmd.vy), -self.max_vy), self.max_vy) if self.holonomic else 0.0
        return Command(min(max(float(cmd.vx), self.min_vx), self.max_vx), vy,
                       min(max(float(cmd.omega), -self.max_omega), self.max_omega))
