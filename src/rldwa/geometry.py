"""Planar geometry: angle wrapping and SE(2) poses.

All angles are radians, counter-clockwise positive; all lengths metres.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Wrap angle(s) to ``[-pi, pi)``.

    ``wrap(a) = (a + pi) mod 2 pi - pi``, vectorised over arrays.
    """
    return (
        (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi
        if isinstance(a, np.ndarray)
        else ((a + math.pi) % (2.0 * math.pi) - math.pi)
    )


def bearing_error(
    robot_xy_theta: tuple[float, float, float], target_xy: tuple[float, float]
) -> float:
    """Angle ``dtheta`` from the robot's heading to the line robot->target, rad in [-pi, pi).

    ``dtheta = wrap(atan2(y_t - y_r, x_t - x_r) - theta_r)``: positive when the target is to the
    robot's left. This is the paper's Delta-theta.
    """
    x, y, th = robot_xy_theta
    return float(wrap_angle(math.atan2(target_xy[1] - y, target_xy[0] - x) - th))


class Pose2D(NamedTuple):
    """An SE(2) pose: position (x, y) in metres and heading theta in radians."""

    x: float
    y: float
    theta: float = 0.0

    def compose(self, other: Pose2D) -> Pose2D:
        """Return ``self (+) other``: ``other`` expressed in this pose's frame, mapped out."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2D(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            float(wrap_angle(self.theta + other.theta)),
        )

    def inverse(self) -> Pose2D:
        """Return the inverse transform, so that ``p.compose(p.inverse())`` is the identity."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2D(
            -c * self.x - s * self.y, s * self.x - c * self.y, float(wrap_angle(-self.theta))
        )

    def transform_points(self, pts: np.ndarray) -> np.ndarray:
        """Map points (N, 2) from this pose's local frame to the parent frame."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        c, s = math.cos(self.theta), math.sin(self.theta)
        return np.column_stack(
            (self.x + c * pts[:, 0] - s * pts[:, 1], self.y + s * pts[:, 0] + c * pts[:, 1])
        )

    def to_local(self, pts: np.ndarray) -> np.ndarray:
        """Map points (N, 2) from the parent frame into this pose's local frame."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        dx, dy = pts[:, 0] - self.x, pts[:, 1] - self.y
        c, s = math.cos(self.theta), math.sin(self.theta)
        return np.column_stack((c * dx + s * dy, -s * dx + c * dy))


def map_from_local(pose_map: tuple[float, float, float],
                   pose_local: tuple[float, float, float]) -> Pose2D | None:
    """The ``map <- local`` transform from one robot pose given in both frames, or None.

    ``T_map_local = T_map_base (T_local_base)^-1``: with ``dth = theta_map - theta_local``,
    ``t = p_map - R(dth) p_local``. ``local`` is a continuous frame (ROS ``odom``, REP 105) and
    ``map`` the one a localiser corrects in steps. None when a value is not finite.
    """
    vals = (*pose_map[:3], *pose_local[:3])
    if not all(math.isfinite(float(v)) for v in vals):
        return None
    dth = math.remainder(float(pose_map[2]) - float(pose_local[2]), 2.0 * math.pi)
    c, s = math.cos(dth), math.sin(dth)
    lx, ly = float(pose_local[0]), float(pose_local[1])
    return Pose2D(float(pose_map[0]) - (c * lx - s * ly), float(pose_map[1]) - (s * lx + c * ly),
                  dth)


def integrate_twist(
    x: np.ndarray | float,
    y: np.ndarray | float,
    theta: np.ndarray | float,
    vx: np.ndarray | float,
    vy: np.ndarray | float,
    omega: np.ndarray | float,
    dt: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact pose after holding a constant body twist ``(vx, vy, omega)`` for ``dt`` seconds.

    With ``theta(t) = theta + omega t`` the world velocity is ``R(theta(t)) [vx, vy]``; integrating,
    with ``S = sin(theta + omega dt) - sin(theta)`` and ``C = cos(theta + omega dt) - cos(theta)``::

        dx = ( vx S + vy C) / omega
        dy = (-vx C + vy S) / omega

    and, as ``omega -> 0``, the straight-line limit ``R(theta) [vx, vy] dt``. Vectorised: every
    argument broadcasts (e.g. (N, 1) candidates against scalars).

    Returns
    -------
    x, y, theta : ndarray
        The new pose (theta wrapped to [-pi, pi)).
    """
    x, y, theta, vx, vy, omega = (np.asarray(a, dtype=float) for a in (x, y, theta, vx, vy, omega))
    th1 = theta + omega * dt
    small = np.abs(omega * dt) < 1e-6
    safe_w = np.where(small, 1.0, omega)
    s = np.sin(th1) - np.sin(theta)
    c = np.cos(th1) - np.cos(theta)
    mid = theta + 0.5 * omega * dt
    cm, sm = np.cos(mid), np.sin(mid)
    dx = np.where(small, (vx * cm - vy * sm) * dt, (vx * s + vy * c) / safe_w)
    dy = np.where(small, (vx * sm + vy * cm) * dt, (-vx * c + vy * s) / safe_w)
    return x + dx, y + dy, wrap_angle(np.asarray(th1))
