"""The robot base: footprint, velocity and acceleration limits, actuation and odometry effects."""

from __future__ import annotations

from dataclasses import dataclass

from rldwa.dataclass_io import _fraction, _nonnegative, _positive

__all__ = ["RobotConfig"]


@dataclass(frozen=True)
class RobotConfig:
    """The robot base (Marvin: four mecanum wheels).

    Attributes
    ----------
    radius : float
        Circular footprint radius, m.
    max_vx, max_vy : float
        Body-frame linear speed limits, m/s (``max_vy`` is ignored by a differential drive).
    max_omega : float
        Yaw rate limit, rad/s.
    acc_lin : float
        Linear acceleration limit per axis, m/s^2.
    acc_ang : float
        Yaw acceleration limit, rad/s^2.
    actuator_tau_s : float
        Time constant of the first-order lag between the commanded and the executed twist, s
        (0: executed at once, the ``ideal`` profile).
    slip_vy, slip_omega : float
        Mecanum slip: fraction of the commanded lateral speed and yaw rate lost at the floor,
        [0, 1) (0: no slip).
    odom_drift : float
        Odometry scale error: each run draws per-run factors ``1 + N(0, odom_drift^2)`` for the
        travelled distance and the turned angle that the odometry reports (0: exact odometry).
    loc_update_dist, loc_update_angle : float
        A map localiser (AMCL's role, :class:`~rldwa.sim.timing.MapLocalization`) re-anchors the
        map-frame pose each time the odometry moved this far, m, or turned this much, rad
        (``loc_update_dist = 0``: no localiser, the follower plans with the odometry pose).
    loc_sigma_xy, loc_sigma_theta : float
        The localiser's error after an update: per axis, m, and in heading, rad.
    loc_corr_dist : float
        Correlation length of that error along the travelled distance, m (0: independent from
        update to update).
    """

    radius: float = 0.22
    max_vx: float = 0.6
    max_vy: float = 0.6
    max_omega: float = 1.5
    acc_lin: float = 1.5
    acc_ang: float = 3.0
    actuator_tau_s: float = 0.0
    slip_vy: float = 0.0
    slip_omega: float = 0.0
    odom_drift: float = 0.0
    loc_update_dist: float = 0.0
    loc_update_angle: float = 0.2
    loc_sigma_xy: float = 0.0
    loc_sigma_theta: float = 0.0
    loc_corr_dist: float = 0.0

    def __post_init__(self) -> None:
        _positive(self, "radius", "max_vx", "max_vy", "max_omega", "acc_lin", "acc_ang")
        _nonnegative(self, "actuator_tau_s", "odom_drift", "loc_update_dist", "loc_sigma_xy",
                     "loc_sigma_theta", "loc_corr_dist")
        _positive(self, "loc_update_angle")
        _fraction(self, "slip_vy", "slip_omega")
