"""People who stand (or walk slowly) near the robot: person-wide scan segments off the map.

The personal-space critic keeps ``follow.min_distance`` from the people it knows: the target,
the others the camera located, and the LiDAR tracks that have moved
(:class:`~rldwa.control.lidar_people.LidarPeopleTracker`). Someone standing beside the path
outside the camera's view is none of these: the scan shows them as an obstacle, and the
obstacle critic keeps the robot off their body by its margin only (2 cm). Measured (``real``,
omni-rl, sixteenth session): random-460, a walker milling at 0.1-0.3 m/s 70 deg off the camera's
axis, passed at 0.45 m between centres (4 contact steps); random-135, the robot drove to 0.47 m
of a walker standing against a wall behind it, who then stepped out into it (2 steps).

A static map tells such a person from the furniture: a body's centre lies at least its radius
from any wall, while a segment on a mapped wall, post or piece of furniture has its centre
(:meth:`LidarPeopleTracker._centres`: the returns' mean pushed ``pi w / 8`` behind the surface)
on or behind the mapped surface. :func:`standing_people` reports, for one scan placed with the
map pose, the centres of the segments of at least ``min_points`` returns and at most
``max_width`` m end to end (the LiDAR tracker's candidates) within ``max_range`` m of the robot
whose centre is at least :data:`CLEAR_OF_MAP` m from the map's obstacles. These are people to
the personal-space critic (velocity 0), nothing more: they never feed the target estimate.

Unlike the moving-object test of the LiDAR tracker, this one compares the scan with the map,
so it depends on the map pose: a localiser 5 cm off moves a wall's segment by 5 cm, far below
:data:`CLEAR_OF_MAP` (the tracker's docstring records how a per-return map test mistook walls
for walkers under odometry drift; a segment's centre against a 0.2 m clearance is a coarser
test). An object that is not in the map (a chair moved since the map was made) is kept at the
personal-space distance too, which costs a detour, not safety; the navigator's squeeze rule
lets the robot pass it once held.
"""

from __future__ import annotations

import math

import numpy as np

from rldwa.control import lidar_kernels
from rldwa.control.lidar_people import LidarPeopleTracker
from rldwa.planning.costmap import Costmap, scan_points
from rldwa.planning.dwa.clearance import costmap_arrays
from rldwa.types import LaserScan

#: A segment counts as a person when its body centre lies at least this far from the static
#: map's obstacles, m (a person's body radius is ~0.2-0.25 m; the map localiser's error is a
#: few cm, ``robot.loc_sigma_xy`` 0.05 m in ``real``).
CLEAR_OF_MAP = 0.2
#: Only segments this close to the robot are reported, m (the personal space, 0.8 m, plus what
#: the DWA horizon covers at 0.6 m/s, 1.0 m, with a margin).
NEAR = 2.5


def standing_people(
    scan: LaserScan,
    pose: tuple[float, float, float],
    costmap: Costmap,
    max_range: float = NEAR,
    cluster_gap: float = 0.2,
    min_points: int = 3,
    max_width: float = 0.8,
    clear_of_map: float = CLEAR_OF_MAP,
) -> np.ndarray:
    """Body centres ``[x, y]`` (K, 2), m, map frame, of the person-wide segments off the map.

    Parameters
    ----------
    scan : LaserScan
        One scan, robot frame.
    pose : tuple of float
        The robot's map pose at the scan, ``(x, y, theta)`` m and rad.
    costmap : Costmap
        The static map (its clearance: :meth:`rldwa.planning.costmap.Costmap.clearance_at`).
    max_range, cluster_gap, min_points, max_width, clear_of_map : float or int
        See the module docstring (the segment parameters as
        :class:`~rldwa.control.lidar_people.LidarPeopleTracker`'s). A segment whose returns
        close round the sensor (their mean nearer it than half their mean range: the REP 117
        ``-inf`` scan, a ring at ``range_min``) is no person.
    """
    pts = scan_points(scan, pose)
    if len(pts) == 0:
        return np.empty((0, 2))
    pts = lidar_kernels.within_range(pts, pose[0], pose[1], max_range)
    starts, lengths = lidar_kernels.segment_runs(pts, cluster_gap)
    _, width = lidar_kernels.run_stats(pts, np.zeros(len(pts), dtype=np.bool_), starts, lengths)
    edt, ox, oy, res, outside = costmap_arrays(costmap)
    return lidar_kernels.standing_runs(pts, starts, lengths, width, min_points, max_width,
                                       float(pose[0]), float(pose[1]), edt, ox, oy, res,
                                       outside, clear_of_map)


def standing_people_reference(
    scan: LaserScan,
    pose: tuple[float, float, float],
    costmap: Costmap,
    max_range: float = NEAR,
    cluster_gap: float = 0.2,
    min_points: int = 3,
    max_width: float = 0.8,
    clear_of_map: float = CLEAR_OF_MAP,
) -> np.ndarray:
    """:func:`standing_people` in NumPy statements (the compiled run filter's reference)."""
    pts = scan_points(scan, pose)
    if len(pts) == 0:
        return np.empty((0, 2))
    pts = pts[np.hypot(pts[:, 0] - pose[0], pts[:, 1] - pose[1]) <= max_range]
    starts, lengths = lidar_kernels.segment_runs(np.ascontiguousarray(pts), cluster_gap)
    width = np.array([float(np.hypot(*(pts[(s + n - 1) % len(pts)] - pts[s])))
                      for s, n in zip(starts, lengths, strict=True)])
    runs = []
    for r in np.flatnonzero((lengths >= min_points) & (width <= max_width)):
        p = pts[(starts[r] + np.arange(lengths[r])) % len(pts)]
        mean_range = float(np.hypot(p[:, 0] - pose[0], p[:, 1] - pose[1]).mean())
        if math.hypot(*(p.mean(axis=0) - np.asarray(pose[:2]))) >= 0.5 * mean_range:
            runs.append(r)
    centres = LidarPeopleTracker._centres(pts, starts, lengths, width,
                                          np.array(runs, dtype=np.int64), pose)
    if len(centres) == 0:
        return centres
    return centres[costmap.clearance_at(centres) >= clear_of_map]


__all__ = ["CLEAR_OF_MAP", "NEAR", "standing_people", "standing_people_reference"]
