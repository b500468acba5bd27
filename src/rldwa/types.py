"""Small immutable records that flow between the stages of the follower stack.

They are deliberately free of any simulator or ROS dependency so that ``perception``, ``planning``
and ``control`` can be driven identically from :mod:`rldwa.sim` and :mod:`rldwa.ros2`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Command(NamedTuple):
    """A body-frame velocity command.

    Attributes
    ----------
    vx, vy : float
        Linear velocity along the robot's x (forward) and y (left) axes, m/s.
    omega : float
        Yaw rate, rad/s, counter-clockwise positive.
    """

    vx: float = 0.0
    vy: float = 0.0
    omega: float = 0.0

    def as_array(self) -> np.ndarray:
        """Return ``[vx, vy, omega]`` as a float array of shape (3,)."""
        return np.array([self.vx, self.vy, self.omega], dtype=float)


STOP = Command(0.0, 0.0, 0.0)


class LaserScan(NamedTuple):
    """A planar range scan, beams ordered counter-clockwise (as ``sensor_msgs/LaserScan``).

    Attributes
    ----------
    ranges : ndarray, shape (N,)
        Measured ranges, m. Values outside ``[range_min, range_max]`` or non-finite are invalid.
    angle_min : float
        Angle of the first beam in the sensor frame, rad.
    angle_increment : float
        Angle between consecutive beams, rad.
    range_min, range_max : float
        Valid range interval, m.
    stamp : float
        Acquisition time, s.
    """

    ranges: np.ndarray
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    stamp: float = 0.0

    @property
    def angles(self) -> np.ndarray:
        """Beam angles in the sensor frame, rad, shape (N,)."""
        return self.angle_min + self.angle_increment * np.arange(len(self.ranges))

    def valid_mask(self) -> np.ndarray:
        """Boolean mask (N,) of finite ranges inside ``[range_min, range_max]``."""
        r = np.asarray(self.ranges, dtype=float)
        with np.errstate(invalid="ignore"):
            return np.isfinite(r) & (r >= self.range_min) & (r <= self.range_max)

    def points(self, pose: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> np.ndarray:
        """Valid returns as points, shape (M, 2), in the frame where the sensor sits at ``pose``."""
        mask = self.valid_mask()
        r = np.asarray(self.ranges, dtype=float)[mask]
        a = self.angles[mask] + pose[2]
        return np.column_stack((pose[0] + r * np.cos(a), pose[1] + r * np.sin(a)))


class Odometry(NamedTuple):
    """Robot pose in the odom/map frame and body-frame velocity.

    Attributes
    ----------
    x, y, theta : float
        Pose, m and rad.
    vx, vy, omega : float
        Body-frame velocity, m/s and rad/s.
    stamp : float
        Time, s.
    """

    x: float
    y: float
    theta: float
    vx: float = 0.0
    vy: float = 0.0
    omega: float = 0.0
    stamp: float = 0.0


class PersonMeasurement(NamedTuple):
    """A person position measured at a capture time.

    Attributes
    ----------
    x, y : float
        Position, m, in ``frame``.
    stamp : float
        Capture time of the measurement (the camera frame's stamp, not the time of use), s.
    track_id : int
        Tracker identity (-1 when unknown).
    frame : {"map", "base"}
        ``map``: the map (odom) frame; ``base``: the robot frame at ``stamp`` (x forward, y left),
        placed by the follower with its pose at ``stamp``.
    """

    x: float
    y: float
    stamp: float
    track_id: int = -1
    frame: str = "map"
