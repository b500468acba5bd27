"""Robot base kinematics with velocity and acceleration limits.

Two models share one interface:

* :class:`OmniKinematics` -- an omnidirectional (mecanum) base: the body twist ``(vx, vy, omega)``
  is commanded directly.
* :class:`DifferentialKinematics` -- a differential drive: ``vy`` is forced to 0.

A step first *limits* the command (per axis: clip to the velocity limit, then, with a time
constant ``tau = robot.actuator_tau_s > 0``, the first-order lag
``u = v_cur + (1 - exp(-dt / tau)) (u - v_cur)``, then the acceleration limit relative to the
current velocity, ``|v_new - v_cur| <= a dt``) and then holds the limited twist constant for
``dt`` and integrates it exactly (the constant-twist arc of
:func:`rldwa.geometry.integrate_twist`). Mecanum slip (``robot.slip_vy``, ``robot.slip_omega``)
scales the lateral speed and the yaw rate that reach the floor: the wheels turn at the limited
twist (the returned velocity, what the encoders report), the body moves at
``(vx, (1 - slip_vy) vy, (1 - slip_omega) omega)``. With ``tau = 0`` and no slip a step is the
plain limit-and-integrate.

Example
-------
>>> from rldwa.config import RobotConfig
>>> kin = OmniKinematics(RobotConfig())
>>> pose, vel = kin.step(Pose2D(0.0, 0.0, 0.0), Command(0.6, 0.0, 0.0), Command(), 0.05)
>>> round(vel.vx, 3)   # 1.5 m/s^2 * 0.05 s
0.075
"""

from __future__ import annotations

import math
from typing import Literal

from rldwa.config import RobotConfig
from rldwa.errors import ConfigError
from rldwa.geometry import Pose2D
from rldwa.types import Command


def _clip(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


def integrate_twist_scalar(
    x: float, y: float, theta: float, vx: float, vy: float, omega: float, dt: float
) -> tuple[float, float, float]:
    """Scalar twin of :func:`rldwa.geometry.integrate_twist` (same formula, plain ``math``).

    The NumPy version costs ~18 us per call on scalars; this one ~1 us, which matters at thousands
    of world steps per second. With ``S = sin(theta + omega dt) - sin(theta)`` and
    ``C = cos(theta + omega dt) - cos(theta)``::

        dx = ( vx S + vy C) / omega,   dy = (-vx C + vy S) / omega

    and ``R(theta + omega dt / 2) [vx, vy] dt`` when ``|omega dt| < 1e-6``. Theta is wrapped to
    [-pi, pi).
    """
    th1 = theta + omega * dt
    if abs(omega * dt) < 1e-6:
        mid = theta + 0.5 * omega * dt
        cm, sm = math.cos(mid), math.sin(mid)
        dx = (vx * cm - vy * sm) * dt
        dy = (vx * sm + vy * cm) * dt
    else:
        s = math.sin(th1) - math.sin(theta)
        c = math.cos(th1) - math.cos(theta)
        dx = (vx * s + vy * c) / omega
        dy = (-vx * c + vy * s) / omega
    return x + dx, y + dy, (th1 + math.pi) % (2.0 * math.pi) - math.pi


class OmniKinematics:
    """Omnidirectional (mecanum) base: every body axis is commanded independently.

    Parameters
    ----------
    robot : RobotConfig
        Limits: ``max_vx``, ``max_vy`` (m/s), ``max_omega`` (rad/s), ``acc_lin`` (m/s^2, per
        linear axis), ``acc_ang`` (rad/s^2).
    """

    holonomic: bool = True

    def __init__(self, robot: RobotConfig) -> None:
        self.robot = robot
        self._max = (robot.max_vx, robot.max_vy if self.holonomic else 0.0, robot.max_omega)
        self._acc = (robot.acc_lin, robot.acc_lin, robot.acc_ang)
        self._tau = float(robot.actuator_tau_s)
        self._slip = (1.0 - float(robot.slip_vy), 1.0 - float(robot.slip_omega))

    def limit(self, cmd: Command, current: Command, dt: float) -> Command:
        """The velocity the base reaches after ``dt`` when asked for ``cmd``.

        Per axis ``i``: ``u = clip(cmd_i, -max_i, max_i)``, then
        ``v_i = clip(u, cur_i - acc_i dt, cur_i + acc_i dt)``. A differential base has
        ``max_vy = 0`` (``vy`` forced to 0).

        Parameters
        ----------
        cmd : Command
            Requested body twist, m/s and rad/s.
        current : Command
            Current body twist, m/s and rad/s.
        dt : float
            Step length, s.

        Raises
        ------
        ValueError
            If a command component is not finite.
        """
        vx, vy, w = cmd
        if not (math.isfinite(vx) and math.isfinite(vy) and math.isfinite(w)):
            raise ValueError(f"command must be finite, got {cmd}")
        mx, my, mw = self._max
        ax, ay, aw = self._acc
        cx, cy, cw = current
        vx, vy, w = _clip(vx, -mx, mx), _clip(vy, -my, my), _clip(w, -mw, mw)
        if self._tau > 0.0:
            g = 1.0 - math.exp(-dt / self._tau)
            vx, vy, w = cx + g * (vx - cx), cy + g * (vy - cy), cw + g * (w - cw)
        vx = _clip(vx, cx - ax * dt, cx + ax * dt)
        vy = _clip(vy, cy - ay * dt, cy + ay * dt) if my > 0.0 else 0.0
        w = _clip(w, cw - aw * dt, cw + aw * dt)
        return Command(float(vx), float(vy), float(w))

    def step(
        self, pose: Pose2D, cmd: Command, current: Command, dt: float
    ) -> tuple[Pose2D, Command]:
        """Limit ``cmd`` (see :meth:`limit`) and hold it for ``dt`` s from ``pose``.

        Returns
        -------
        pose : Pose2D
            Pose after ``dt`` (exact constant-twist arc of :meth:`body_twist`), m and rad.
        velocity : Command
            The executed (wheel) twist, m/s and rad/s.
        """
        v = self.limit(cmd, current, dt)
        sy, sw = self._slip
        x, y, th = integrate_twist_scalar(pose[0], pose[1], pose[2], v[0], sy * v[1], sw * v[2],
                                          dt)
        return Pose2D(x, y, th), v

    def body_twist(self, v: Command) -> Command:
        """The twist the body moves at for wheel twist ``v`` (slip applied), m/s and rad/s."""
        sy, sw = self._slip
        return Command(v[0], sy * v[1], sw * v[2])


class DifferentialKinematics(OmniKinematics):
    """Differential drive: as :class:`OmniKinematics` with ``vy`` forced to 0."""

    holonomic = False


def make_kinematics(
    drive: Literal["omni", "diff"], robot: RobotConfig
) -> OmniKinematics | DifferentialKinematics:
    """Build the kinematic model named ``drive`` (``"omni"`` or ``"diff"``).

    Raises
    ------
    ConfigError
        On an unknown drive name.
    """
    if drive == "omni":
        return OmniKinematics(robot)
    if drive == "diff":
        return DifferentialKinematics(robot)
    raise ConfigError(f"drive must be 'omni' or 'diff', got {drive!r}")


__all__ = [
    "DifferentialKinematics",
    "OmniKinematics",
    "integrate_twist_scalar",
    "make_kinematics",
]
