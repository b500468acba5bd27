"""Scenarios as data: a map, the person's route and the robot's start (DESIGN.md section 4).

The types live here; reading and checking scenario mappings is :mod:`rldwa.world.schema`, and
the catalogue (packaged YAML scenarios, the procedural ``random`` apartment, files) with
``load_scenario`` is :mod:`rldwa.world.registry`. The modules depend one way: scenario <- schema
<- apartment <- registry.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rldwa.geometry import Pose2D
from rldwa.world.grid import OccupancyGrid


@dataclass(frozen=True)
class Pause:
    """The person stands still ``seconds`` s on reaching route point ``at`` (0-based)."""

    at: int
    seconds: float


@dataclass(frozen=True)
class PersonRoute:
    """The walking person's plan.

    Attributes
    ----------
    waypoints : ndarray, shape (N, 2)
        Route points in the map frame, m; the person starts at ``waypoints[0]``.
    speed : float
        Walking speed, m/s.
    pauses : tuple of Pause
        Stops along the route.
    start_delay : float
        Time the person waits at the start before walking, s.
    """

    waypoints: np.ndarray
    speed: float = 0.5
    pauses: tuple[Pause, ...] = ()
    start_delay: float = 0.0

    @property
    def length(self) -> float:
        """Total route length, m."""
        return float(np.hypot(*np.diff(self.waypoints, axis=0).T).sum())

    @property
    def walk_time(self) -> float:
        """Time to walk the route end to end, including pauses and start delay, s."""
        return self.length / self.speed + sum(p.seconds for p in self.pauses) + self.start_delay


@dataclass(frozen=True)
class Scenario:
    """A complete experiment world.

    Attributes
    ----------
    name : str
        Identifier (``s1-u-path``, ...).
    grid : OccupancyGrid
        The static map.
    robot_start : Pose2D
        Initial robot pose, m and rad.
    person : PersonRoute
        The person's route.
    duration : float
        Maximum run length, s.
    source : Path or None
        File the scenario came from.
    description : str
        One line for humans.
    others : tuple of PersonRoute
        Other people walking their routes (they occlude, cross and are seen by the sensors).
    """

    name: str
    grid: OccupancyGrid
    robot_start: Pose2D
    person: PersonRoute
    duration: float = 90.0
    source: Path | None = field(default=None, compare=False)
    description: str = ""
    others: tuple[PersonRoute, ...] = ()
