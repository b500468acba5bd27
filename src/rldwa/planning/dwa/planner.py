"""The DWA local planners: :class:`HolonomicDWA` (vx, vy), :class:`OmniDWA` (vx, vy, omega) and
:class:`DifferentialDWA` (vx, omega).

One planning cycle (Nav2 DWB's ``computeVelocityCommands``):

1. sanitise the inputs (non-finite pose or velocity -> zero command; non-finite path rows and scan
   points are dropped);
2. prune the path to the robot and clip it to the local horizon;
3. sample the dynamic window and roll all candidates out (:class:`TrajectoryGenerator`);
4. score them with every critic: ``J_i = sum_c scale_c raw_c(i)``, ``inf`` if any critic rejects;
5. command the candidate of least ``J``; none admissible -> zero command and the reason.

The result keeps every candidate's rollout and scores for the debug figures.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from typing import Literal, NamedTuple

import numpy as np

from rldwa.config import CostmapConfig, DwaConfig, RobotConfig
from rldwa.geometry import Pose2D
from rldwa.limits import KinematicLimits
from rldwa.planning import path_kernels
from rldwa.planning.costmap import Costmap
from rldwa.planning.dwa import kernels
from rldwa.planning.dwa.critics import (
    Critic,
    CriticContext,
    GoalAlignCritic,
    GoalDistCritic,
    ObstacleCritic,
    PathAlignCritic,
    PathDistCritic,
)
from rldwa.planning.dwa.generator import Trajectories, TrajectoryGenerator
from rldwa.planning.dwa.proximity import PersonProximityCritic
from rldwa.planning.dwa.ramp import RampTrajectoryGenerator
from rldwa.planning.path import arc_length, prune_path
from rldwa.types import Command
from rldwa.world.grid import OccupancyGrid

DwaStatus = Literal["ok", "no_admissible", "invalid_pose", "invalid_velocity"]


class DwaResult(NamedTuple):
    """Outcome of one DWA cycle, with a debug record of every candidate.

    Attributes
    ----------
    command : Command
        The chosen body twist (zero unless ``status == "ok"``).
    best_index : int
        Index of the chosen candidate, -1 if none.
    trajectories : ndarray, shape (N, T, 3)
        Every candidate's rollout (world poses), m and rad; (0, 0, 3) on invalid input.
    twists : ndarray, shape (N, 3)
        Every candidate's twist ``[vx, vy, omega]``.
    scores : ndarray, shape (N,)
        Total weighted score, inf for infeasible candidates.
    critic_scores : dict of str to ndarray (N,)
        Each critic's weighted contribution ``scale * raw`` (inf where it rejects).
    reasons : tuple of str
        Per candidate: ``""`` if admissible, else the rejecting critic's reason.
    status : {"ok", "no_admissible", "invalid_pose", "invalid_velocity"}
        Outcome.
    message : str
        One line for humans.
    """

    command: Command
    best_index: int
    trajectories: np.ndarray
    twists: np.ndarray
    scores: np.ndarray
    critic_scores: dict[str, np.ndarray]
    reasons: tuple[str, ...]
    status: DwaStatus
    message: str


def _empty(status: DwaStatus, message: str) -> DwaResult:
    return DwaResult(Command(0.0, 0.0, 0.0), -1, np.empty((0, 0, 3)), np.empty((0, 3)),
                     np.empty(0), {}, (), status, message)


def _finite_rows(a: np.ndarray | None, cols: int) -> np.ndarray:
    """The rows of ``a`` whose first ``cols`` entries are finite, as (M', D) float; ``a`` itself
    (no copy) when all are, which the planner only reads."""
    if a is None:
        return np.empty((0, cols))
    arr = np.asarray(a, dtype=float)
    if arr.size == 0:
        return np.empty((0, cols))
    if arr.ndim != 2:
        arr = arr.reshape(-1, arr.shape[-1]) if arr.ndim > 2 else arr.reshape(-1, cols)
    keep, count = kernels.finite_row_mask(arr, min(cols, arr.shape[1]))
    return arr if count == len(arr) else arr[keep]


class _DwaPlanner:
    """Shared implementation; use :class:`HolonomicDWA`, :class:`OmniDWA` or
    :class:`DifferentialDWA`. ``ramp=True`` samples the window reachable within ``sim_time``
    and rolls the samples out with the acceleration ramp
    (:class:`~rldwa.planning.dwa.ramp.RampTrajectoryGenerator`, the retreat planner's);
    ``brake_times`` (with ``ramp``) also rolls each sample out braking to rest from each of
    those times (the step-aside planner's)."""

    holonomic: bool = True
    #: The DWA chooses the yaw rate itself (always true for a differential base).
    sample_omega: bool = False

    def __init__(
        self,
        robot: RobotConfig | None = None,
        dwa: DwaConfig | None = None,
        costmap: CostmapConfig | None = None,
        dt: float = 0.05,
        critics: Sequence[Critic] | None = None,
        local_path_length: float | None = None,
        obstacle_margin: float = 0.02,
        min_vx: float | None = None,
        min_person_distance: float = 0.0,
        ramp: bool = False,
        brake_times: Sequence[float] = (),
    ) -> None:
        self.robot = robot or RobotConfig()
        self.dwa = dwa or DwaConfig()
        self.costmap_config = costmap or CostmapConfig()
        self.limits = KinematicLimits.from_robot(self.robot, self.holonomic, min_vx)
        if ramp:
            self.generator: TrajectoryGenerator = RampTrajectoryGenerator(
                self.limits, self.dwa, dt, sample_omega=self.sample_omega,
                brake_times=brake_times)
        elif len(brake_times):
            raise ValueError("brake_times need ramp=True")
        else:
            self.generator = TrajectoryGenerator(self.limits, self.dwa, dt,
                                                 sample_omega=self.sample_omega)
        if critics is None:
            d, c = self.dwa, self.costmap_config
            critics = (
                ObstacleCritic(d.obstacle_scale, self.robot.radius, c.inflation_radius,
                               c.cost_scaling_factor, margin=obstacle_margin),
                PathDistCritic(d.path_dist_scale),
                GoalDistCritic(d.goal_dist_scale),
                PathAlignCritic(
                    d.heading_align_scale if self.sample_omega and self.holonomic
                    else d.path_align_scale,
                    holonomic=self.holonomic, heading=True if self.sample_omega else None),
            )
            if self.sample_omega and self.holonomic:
                # DWB's GoalAlign on the heading, weighted as GoalDist (Nav2's defaults: 24, 24).
                critics = (*critics, GoalAlignCritic(d.goal_dist_scale))
            if min_person_distance > 0 and d.person_scale > 0:
                critics = (*critics, PersonProximityCritic(d.person_scale, min_person_distance))
        self.critics = tuple(critics)
        vmax = math.hypot(self.limits.max_vx, self.limits.max_vy)
        self.local_path_length = (
            vmax * self.dwa.sim_time + 1.0 if local_path_length is None else local_path_length
        )
        self._grid_cache: tuple[OccupancyGrid, Costmap] | None = None

    def _as_costmap(self, costmap: Costmap | OccupancyGrid | None) -> Costmap | None:
        if costmap is None or isinstance(costmap, Costmap):
            return costmap
        if self._grid_cache is None or self._grid_cache[0] is not costmap:
            self._grid_cache = (costmap, Costmap.from_grid(costmap, self.robot,
                                                           self.costmap_config))
        return self._grid_cache[1]

    def local_path(self, pose: np.ndarray, path: np.ndarray) -> tuple[np.ndarray, float]:
        """Pruned and clipped path (P, 2) and the length of the global path beyond it, m."""
        local, remaining, _ = self._local_path(pose, path)
        return local, remaining

    def _local_path(self, pose: np.ndarray, path: np.ndarray
                    ) -> tuple[np.ndarray, float, np.ndarray | None]:
        """:meth:`local_path` and the local path's arc length (None if not computed).

        One compiled call (:func:`rldwa.planning.path_kernels.local_path`) for a path of 2+
        finite points; :meth:`local_path_reference` states it in NumPy."""
        p = _finite_rows(path, 2)
        if len(p) <= 1 or p.shape[1] < 2:
            local, remaining = self.local_path_reference(pose, p)
            return local, remaining, None
        local, remaining, s = path_kernels.local_path(p[:, :2], float(pose[0]), float(pose[1]),
                                                      2.0, self.local_path_length)
        return local, remaining, s

    def local_path_reference(self, pose: np.ndarray, path: np.ndarray
                             ) -> tuple[np.ndarray, float]:
        """NumPy statement of :meth:`local_path` (prune, then clip by arc length)."""
        p = _finite_rows(path, 2)
        if len(p) == 0:
            return np.empty((0, 2)), 0.0
        p = prune_path(p[:, :2], pose[:2])
        if len(p) <= 1:
            return p, 0.0
        # clip_path(p, L) is a prefix of p, so its arc length is a prefix of p's.
        s = arc_length(p)
        n = len(p) if len(p) <= 2 else max(int(np.searchsorted(s, self.local_path_length,
                                                               side="right")) + 1, 2)
        n = min(n, len(p))
        return p[:n].copy(), max(float(s[-1]) - float(s[n - 1]), 0.0)

    def plan(
        self,
        pose: Pose2D | Sequence[float] | np.ndarray,
        velocity: Command | Sequence[float] | np.ndarray,
        path: np.ndarray | None,
        scan_points: np.ndarray | None = None,
        costmap: Costmap | OccupancyGrid | None = None,
        omega: float | None = None,
        person: np.ndarray | None = None,
        person_space: np.ndarray | None = None,
    ) -> DwaResult:
        """Choose the velocity command for this control period.

        Parameters
        ----------
        pose : Pose2D or (3,)
            Robot pose ``[x, y, theta]`` in the map frame, m and rad.
        velocity : Command or (3,)
            Current body twist ``[vx, vy, omega]`` (odometry), m/s and rad/s.
        path : ndarray, shape (P, 2) or (P, 3)
            Global (truncated) path in the map frame, m; None or empty: no path critics.
        scan_points : ndarray, shape (M, 2), optional
            Obstacle points in the map frame, m (non-finite rows dropped).
        costmap : Costmap or OccupancyGrid, optional
            The static map.
        omega : float, optional
            :class:`HolonomicDWA` only: the yaw rate the base will execute over the next period
            for the heading controller's command (:meth:`KinematicLimits.executed_omega`; None:
            0); every candidate is rolled out with it and the command carries it. Ignored by the
            planners that sample omega.
        person : ndarray, shape (4,) or (K, 4), optional
            The person (and other people) ``[x, y, vx, vy]`` (m, m/s) for the person-proximity
            critic.
        person_space : ndarray, shape (K,), optional
            Each row's personal-space radius, m (None: ``follow.min_distance`` for all).

        Returns
        -------
        DwaResult
        """
        p = np.asarray(pose, dtype=float).reshape(-1)
        if p.size != 3 or not all(map(math.isfinite, p.tolist())):
            return _empty("invalid_pose", "pose is not finite: stopping")
        v = np.asarray(velocity, dtype=float).reshape(-1)
        if v.size != 3 or not all(map(math.isfinite, v.tolist())):
            return _empty("invalid_velocity", "velocity is not finite: stopping")
        if omega is not None and not math.isfinite(omega):
            omega = None
        cm = self._as_costmap(costmap)
        local, remaining, local_s = self._local_path(p, path)  # type: ignore[arg-type]
        pts = _finite_rows(scan_points, 2)[:, :2]
        external = self.holonomic and not self.sample_omega
        traj = self.generator.generate(p, v, omega if external else None)
        ctx = CriticContext(local, pts, cm, path_remaining=remaining, person=person,
                            path_s=local_s, person_space=person_space)
        return self._select(traj, ctx)

    def _select(self, traj: Trajectories, ctx: CriticContext) -> DwaResult:
        critics = self.critics
        n = len(traj.twists)
        raws = np.empty((len(critics), n))
        for k, critic in enumerate(critics):
            raws[k] = critic.score(traj, ctx)
        scales = np.array([c.scale for c in critics], dtype=float)
        parts_kn, total, first_bad, best, n_bad = kernels.combine_scores(raws, scales)
        parts = dict(zip([c.name for c in critics], parts_kn, strict=True))
        if n_bad == 0:
            reasons: tuple[str, ...] = ("",) * n
        else:
            names = np.array(["", *(c.reason for c in critics)], dtype=object)
            reasons = tuple(names[first_bad + 1].tolist())
        if not math.isfinite(total[best]):
            counts = Counter(reasons)
            why = ", ".join(f"{k} x{c}" for k, c in counts.most_common())
            return DwaResult(Command(0.0, 0.0, 0.0), -1, traj.poses, traj.twists, total, parts,
                             reasons, "no_admissible",
                             f"no admissible candidate ({why}): stopping")
        vx, vy, w = traj.twists[best].tolist()
        return DwaResult(Command(vx, vy, w), best, traj.poses, traj.twists, total, parts,
                         reasons, "ok", "ok")


class HolonomicDWA(_DwaPlanner):
    """DWA over (vx, vy) for an omnidirectional base; the yaw rate comes from outside.

    ``vx_samples x vy_samples`` candidates rolled out with the yaw rate that will actually be
    executed (the ``omega`` passed to :meth:`plan`: the caller limits the heading controller's
    command by the acceleration over one period with :meth:`KinematicLimits.executed_omega`), so
    the predicted footprint path is the real one; the result is the chosen (vx, vy) with that
    ``omega``. ``vx`` may be negative (``min_vx`` default ``-max_vx``).
    """

    holonomic = True


class OmniDWA(_DwaPlanner):
    """DWA over (vx, vy, omega) for an omnidirectional base: plain Nav2 DWB on a holonomic robot.

    The naive omnidirectional baseline (no heading controller): ``vx_samples x vy_samples x
    vtheta_samples`` candidates (2000 with the defaults) over the whole dynamic window, and the
    command is the chosen candidate's full twist. Nothing but the critics decides the heading: as
    in DWB, :class:`PathAlignCritic` projects a point ``d_f`` ahead along each rollout's end
    *heading* (``heading=True``) and scores its distance to the path, so the robot turns to face
    along the path (toward the person it follows), and :class:`GoalAlignCritic` (weight
    ``goal_dist_scale``, as Nav2's defaults weight GoalAlign like GoalDist) scores that point's
    distance to go along the path, which tells facing forward from facing back. ``vx`` may be
    negative as for :class:`HolonomicDWA`. The ``omega`` argument of :meth:`plan` is ignored.
    """

    holonomic = True
    sample_omega = True


class DifferentialDWA(_DwaPlanner):
    """DWA over (vx, omega) for a differential base: ``vx_samples x vtheta_samples``, vy = 0.

    ``vx >= 0`` by default (Nav2's ``min_vel_x: 0``); the ``omega`` argument of :meth:`plan` is
    ignored.
    """

    holonomic = False
