"""The simulator's per-step :class:`Observation` and the run's :class:`SimLog`."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from rldwa.geometry import Pose2D
from rldwa.sim.person import PersonState
from rldwa.types import Command, LaserScan, Odometry, PersonMeasurement

__all__ = ["Observation", "SimLog"]


class Observation(NamedTuple):
    """What the world reports after a reset or a step.

    Attributes
    ----------
    time : float
        Simulation time, s.
    odom : Odometry
        Robot pose in the map frame (m, rad) and body velocity (m/s, rad/s): the true pose
        without odometry drift and map localiser (``ideal``), else the odometry's pose corrected
        by the localiser (``robot.odom_drift``, ``robot.loc_*``).
    scan : LaserScan
        The LiDAR scan.
    person_visible : bool
        Whether the person is in the camera's view (FOV, range, line of sight).
    person : PersonMeasurement or None
        The perception's measurement (see the module docstring), else ``None``.
    collided : bool
        Whether this step collided (see the module docstring).
    others : tuple of PersonMeasurement
        The other people the ``keypoints`` perception located this step (empty without
        others in the scenario).
    local_odom : Odometry or None
        With a map localiser (``robot.loc_update_dist > 0``): the pose in the continuous
        odometry frame (ROS ``odom``; ``odom`` is then the localised map-frame pose); else None.
    """

    time: float
    odom: Odometry
    scan: LaserScan
    person_visible: bool
    person: PersonMeasurement | None
    collided: bool
    others: tuple[PersonMeasurement, ...] = ()
    local_odom: Odometry | None = None


_LOG_COLUMNS = 15  # t, robot x y th, vel vx vy w, person x y heading, cmd vx vy w, visible, coll


class SimLog:
    """Ground truth, one record per step (the reset state is the first record).

    Records are appended as tuples (cheap); :meth:`to_arrays` builds the arrays.
    """

    def __init__(self) -> None:
        self._rows: list[tuple[float, ...]] = []
        #: Positions (K, 2) of the other walkers per record (empty without others).
        self.others: list[np.ndarray] = []

    def __len__(self) -> int:
        return len(self._rows)

    def append(
        self,
        t: float,
        pose: Pose2D,
        vel: Command,
        person: PersonState,
        cmd: Command,
        visible: bool,
        collided: bool | int,
    ) -> None:
        """Add one record (times s, poses m/rad, velocities m/s and rad/s).

        ``collided``: a bool, or the contact code (1 map, 2 person, 3 both).
        """
        self._rows.append(
            (t, pose[0], pose[1], pose[2], vel[0], vel[1], vel[2], person[0], person[1],
             person[2], cmd[0], cmd[1], cmd[2], float(visible), float(collided))
        )

    def clear(self) -> None:
        """Drop every record."""
        self._rows.clear()
        self.others.clear()

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The log as arrays (N records).

        Returns
        -------
        dict
            ``t`` (N,) s; ``robot`` (N, 3) x, y, theta; ``robot_vel`` (N, 3) body vx, vy, omega;
            ``person`` (N, 2) x, y; ``person_heading`` (N,) rad; ``command`` (N, 3) the command
            received at that step (zeros for the reset record); ``visible`` (N,) bool;
            ``collision`` (N,) bool; ``wall_collision``, ``person_contact`` (N,) bool: which
            body the robot disc overlapped (a person: the target or another walker); with other
            walkers ``others`` (N, K, 2) their positions, m.
        """
        a = np.array(self._rows, dtype=float).reshape(-1, _LOG_COLUMNS)
        extra = {"others": np.array(self.others, dtype=float)} if self.others else {}
        return {**extra,
            "t": a[:, 0].copy(),
            "robot": a[:, 1:4].copy(),
            "robot_vel": a[:, 4:7].copy(),
            "person": a[:, 7:9].copy(),
            "person_heading": a[:, 9].copy(),
            "command": a[:, 10:13].copy(),
            "visible": a[:, 13] > 0.5,
            "collision": a[:, 14] > 0.5,
            "wall_collision": (a[:, 14].astype(int) & 1) > 0,
            "person_contact": (a[:, 14].astype(int) & 6) > 0,
        }

    def save_npz(self, path: str | Path) -> Path:
        """Write :meth:`to_arrays` to an uncompressed ``.npz`` file atomically; return its path."""
        from rldwa.atomic import atomic_open

        path = Path(path)
        path = path if path.suffix == ".npz" else path.with_name(path.name + ".npz")
        with atomic_open(path, "wb", what="simulation log") as fh:
            np.savez(fh, **self.to_arrays())
        return path
