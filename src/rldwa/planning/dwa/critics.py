"""DWA critics (Nav2 DWB's ``BaseObstacle``, ``PathDist``, ``GoalDist``, ``PathAlign``), vectorised.

Each critic scores all candidate trajectories at once: ``score(trajectories, ctx) -> (N,)`` raw
scores, lower is better, ``inf`` for an infeasible candidate (whose cause is the critic's
``reason``). The planner sums ``scale * raw`` over the critics. Scores are in metres (or cost
units for the obstacle critic), not in cells as DWB's, so the scales differ from Nav2's numbers.

Notation: trajectory ``i`` has poses ``p_i(t_1..t_T)``; ``e_i = p_i(t_T)`` is its end point; the
local path has vertices ``v_0..v_{P-1}`` with arc length ``s_j``; ``j*(q) = argmin_j |q - v_j|``.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from rldwa.planning.costmap import MAX_NON_OBSTACLE, Costmap
from rldwa.planning.dwa import kernels
from rldwa.planning.dwa.clearance import (
    clearances_kernel,
    costmap_arrays,
    obstacle_scores,
    pose_clearances,
    sorted_points,
)
from rldwa.planning.dwa.generator import Trajectories
from rldwa.planning.path import arc_length


class CriticContext:
    """What the critics see besides the trajectories (built once per planning cycle).

    Parameters
    ----------
    path : ndarray, shape (P, 2) or (P, 3)
        The local path (pruned to the robot, clipped to the local horizon), m. May be empty.
    obstacles : ndarray, shape (M, 2)
        Finite scan points in the map frame, m.
    costmap : Costmap or None
        The inflated static map (None: scan points only).
    goal : ndarray, shape (2,), optional
        The local goal; default the path's last point.
    path_remaining : float, optional
        Length of the global path beyond the local path's end, m (added to the goal distance).
    person : ndarray, shape (4,) or (K, 4), optional
        The followed person (and other people) ``[x, y, vx, vy]`` (map frame, m and m/s) for the
        person-proximity critic (:mod:`rldwa.planning.dwa.proximity`); None: unknown.
    person_space : ndarray, shape (K,), optional
        Each person row's personal-space radius, m (None: the critic's ``min_distance`` for
        all); rows dropped with ``person``'s non-finite ones.
    path_s : ndarray, shape (P,), optional
        The path's cumulative arc length if the caller has it (:func:`arc_length` of ``path``),
        m; default computed here.
    """

    def __init__(
        self,
        path: np.ndarray,
        obstacles: np.ndarray,
        costmap: Costmap | None,
        goal: np.ndarray | None = None,
        path_remaining: float = 0.0,
        person: np.ndarray | None = None,
        path_s: np.ndarray | None = None,
        person_space: np.ndarray | None = None,
    ) -> None:
        p = np.asarray(path, dtype=float)
        self.path = np.ascontiguousarray(p[:, :2]) if p.ndim == 2 and len(p) else np.empty((0, 2))
        self.path_s = (arc_length(self.path) if path_s is None or len(path_s) != len(self.path)
                       else path_s)
        self.obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 2)
        self.costmap = costmap
        if goal is None:
            goal = self.path[-1] if len(self.path) else np.full(2, np.nan)
        self.goal = np.asarray(goal, dtype=float).reshape(2)
        self.path_remaining = float(path_remaining)
        self.person = None
        self.person_space = None
        if person is not None and np.size(person) % 4 == 0 and np.size(person) > 0:
            q = np.asarray(person, dtype=float).reshape(-1, 4)
            keep = np.isfinite(q).all(axis=1)
            self.person = q[keep] if keep.any() else None
            if self.person is not None and person_space is not None \
                    and np.size(person_space) == len(q):
                self.person_space = np.asarray(person_space, dtype=float).reshape(-1)[keep]
        self._cache: tuple[tuple, np.ndarray, np.ndarray] | None = None
        # Per trajectory set (held, so its identity stays unique): nearest vertex of the end
        # points, and of the forward points per (d_f, heading).
        self._near: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def nearest_vertex(self, q: np.ndarray, cache: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """For points (N, 2): index ``j*`` (N,) of the nearest path vertex and its distance (N,).

        With ``cache`` the last query is cached by memory address, shape and strides (the path
        critics query views of the same end points, which live as long as the trajectories); pass
        ``cache=False`` for temporary arrays, whose memory may be reused by a later query. Needs a
        non-empty path.
        """
        key: tuple = ()
        if cache:
            key = (q.__array_interface__["data"][0], q.shape, q.strides)
            if self._cache is not None and self._cache[0] == key:
                return self._cache[1], self._cache[2]
        j, d = kernels.nearest_vertex(np.ascontiguousarray(q, dtype=float), self.path)
        if cache:
            self._cache = (key, j, d)
        return j, d

    def end_vertex(self, traj: Trajectories) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`nearest_vertex` of the rollouts' end points ``e_i`` (N, 2), computed once per
        trajectory set (PathDist and GoalDist share it). Needs a non-empty path."""
        hit = self._near.get(("end",))
        if hit is not None and hit[0] is traj.poses:
            return hit[1], hit[2]
        j, d = kernels.end_nearest_vertex(traj.poses, self.path)
        self._near[("end",)] = (traj.poses, j, d)
        return j, d

    def forward_vertex(self, traj: Trajectories, distance: float, heading: bool
                       ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`nearest_vertex` of PathAlign's forward points ``f_i`` (``distance`` ahead
        along the heading or the motion), once per trajectory set and ``(distance, heading)``
        (PathAlign and GoalAlign share it). Needs a non-empty path."""
        key = ("forward", distance, heading)
        hit = self._near.get(key)
        if hit is not None and hit[0] is traj.poses:
            return hit[1], hit[2]
        j, d = kernels.forward_nearest_vertex(np.ascontiguousarray(traj.poses, dtype=float),
                                              np.asarray(traj.start, dtype=float), distance,
                                              heading, self.path)
        self._near[key] = (traj.poses, j, d)
        return j, d

    def progress_left(self, j: np.ndarray) -> np.ndarray:
        """``s_{P-1} - s_j + path_remaining`` (N,) for vertex indices ``j``, m."""
        return kernels.progress_left(self.path_s, j, self.path_remaining)


class Critic:
    """Base class: a named, scaled, vectorised trajectory score."""

    name: ClassVar[str] = "critic"
    reason: ClassVar[str] = "infeasible"

    def __init__(self, scale: float) -> None:
        self.scale = float(scale)

    def score(self, traj: Trajectories, ctx: CriticContext) -> np.ndarray:  # pragma: no cover
        """Raw scores (N,), lower is better, inf when infeasible."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}(scale={self.scale})"


# ---------------------------------------------------------------------------- obstacle
_NO_POINTS = np.empty(0)
_NO_XY = np.empty((0, 2))


class ObstacleCritic(Critic):
    """Clearance of the footprint along the trajectory (DWB ``BaseObstacle`` with a disc robot).

    With ``c_i(t)`` the clearance of pose ``p_i(t)`` (:func:`pose_clearances`) and ``r`` the robot
    radius:

    * infeasible (``inf``, reason ``collision``) if ``min_t c_i(t) < min(r + margin, c_0)``,
      ``c_0`` the clearance of the start pose: a robot already closer than ``r + margin`` (grazing)
      may move only where its clearance does not shrink, so it can leave but never creep closer;
      the rule holds for the map and for the scan points each on its own (a localised pose a few
      cm off puts the map's wall nearer than it is; against that minimum a robot could creep
      toward the wall the scan sees on the other side: measured, ``real`` random-259, the pose
      8 cm off, the map's wall 0.125 m away, the scan's closed from 0.2 to 0.17 m, wall
      collisions).
    * otherwise the Nav2 inflation cost ``C(c) = 252 exp(-k (c - r))`` for ``c <= R_infl`` (0
      beyond) is aggregated over the poses: ``mean_t C(c_i(t))`` (``aggregate="mean"``) or the end
      pose's ``C(c_i(t_T))`` (``"last"``, DWB's default ``sum_scores: false``).

    Parameters
    ----------
    scale : float
        Weight.
    robot_radius, inflation_radius, cost_scaling_factor : float
        m, m, 1/m.
    margin : float
        Extra clearance required beyond the radius, m.
    aggregate : {"mean", "last"}
        How pose costs combine.
    """

    name = "obstacle"
    reason = "collision"

    def __init__(
        self,
        scale: float,
        robot_radius: float,
        inflation_radius: float,
        cost_scaling_factor: float,
        margin: float = 0.02,
        aggregate: str = "mean",
    ) -> None:
        super().__init__(scale)
        if aggregate not in ("mean", "last"):
            raise ValueError(f"aggregate must be 'mean' or 'last', got {aggregate!r}")
        self.robot_radius = float(robot_radius)
        self.inflation_radius = float(max(inflation_radius, robot_radius + margin))
        self.cost_scaling_factor = float(cost_scaling_factor)
        self.margin = float(margin)
        self.aggregate = aggregate

    @property
    def cap(self) -> float:
        """Clearances beyond this do not change any score, m."""
        return self.inflation_radius + 0.05

    def relevant_points(self, traj: Trajectories, points: np.ndarray) -> np.ndarray:
        """Scan points that can be within ``cap`` of some pose (M', 2): a disc around the start."""
        pts = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
        if len(pts) == 0:
            return pts
        return kernels.relevant_points(np.ascontiguousarray(traj.poses, dtype=float),
                                       np.asarray(traj.start, dtype=float), pts, self.cap)

    def cost_of(self, c: np.ndarray) -> np.ndarray:
        """``C(c)``: 252 exp(-k (c - r)) inside the inflation radius, else 0 (float)."""
        r = self.robot_radius
        return np.where(
            c <= self.inflation_radius,
            MAX_NON_OBSTACLE * np.exp(-self.cost_scaling_factor * (c - r)),
            0.0,
        )

    def score(self, traj: Trajectories, ctx: CriticContext) -> np.ndarray:
        """Inflation cost aggregated over the poses; inf where the footprint would touch.

        One compiled pass (:func:`~rldwa.planning.dwa.clearance.obstacle_scores`), bit-identical
        to :meth:`score_reference`.
        """
        edt, ox, oy, res, ob = costmap_arrays(ctx.costmap)
        raw = obstacle_scores(traj.poses, np.ascontiguousarray(traj.start, dtype=float),
                              ctx.obstacles, edt, ox, oy, res, ob,
                              self.cap, self.robot_radius, self.margin, self.inflation_radius,
                              self.cost_scaling_factor, self.aggregate == "last")
        return self._grazing(traj, ctx, raw)

    def _start_clearance(self, costmap: Costmap | None, points: np.ndarray | None, x: float,
                         y: float) -> float:
        """The clearance at ``(x, y)`` (m, at most ``cap``) to the map alone (``points`` None)
        or to the points alone (``costmap`` None), as :func:`pose_clearances` computes it (its
        kernel, points unsorted)."""
        edt, ox, oy, res, ob = costmap_arrays(costmap)
        if points is None or len(points) == 0:
            px = py = _NO_POINTS
        else:
            px = np.ascontiguousarray(points[:, 0], dtype=float)
            py = np.ascontiguousarray(points[:, 1], dtype=float)
        return float(clearances_kernel(np.array([[x]]), np.array([[y]]), edt, ox, oy, res, ob,
                                       px, py, float(self.cap), False)[0, 0])

    def _grazing(self, traj: Trajectories, ctx: CriticContext, raw: np.ndarray) -> np.ndarray:
        """``raw`` with ``inf`` where a grazing robot (start clearance below ``r + margin``)
        would come closer to the map's obstacles or to the scan points than it is to each of
        them (the class docstring's rule, applied to each source on its own)."""
        limit = self.robot_radius + self.margin
        sx, sy = float(traj.start[0]), float(traj.start[1])
        bad = np.zeros(len(raw), dtype=bool)
        if ctx.costmap is not None:
            c0 = self._start_clearance(ctx.costmap, None, sx, sy)
            if c0 < limit:
                bad |= pose_clearances(traj.poses, ctx.costmap, _NO_XY, self.cap).min(axis=1) < c0
        c0 = self._start_clearance(None, ctx.obstacles, sx, sy)
        if c0 < limit:  # the nearest point lies within reach: it is among the relevant ones
            pts = self.relevant_points(traj, ctx.obstacles)
            bad |= pose_clearances(traj.poses, None, pts, self.cap).min(axis=1) < c0
        return np.where(bad, np.inf, raw) if bad.any() else raw

    def score_reference(self, traj: Trajectories, ctx: CriticContext) -> np.ndarray:
        """NumPy reference of :meth:`score`: relevant points, :func:`pose_clearances` of the
        start and of every pose, then the test, :meth:`cost_of` and the aggregate in NumPy."""
        pts = sorted_points(self.relevant_points(traj, ctx.obstacles))  # sorted once for both
        c0 = float(pose_clearances(traj.start[None, None, :], ctx.costmap, pts, self.cap,
                                   presorted=True)[0, 0])
        c = pose_clearances(traj.poses, ctx.costmap, pts, self.cap, presorted=True)
        limit = min(self.robot_radius + self.margin, c0)
        bad = c.min(axis=1) < limit
        cost = self.cost_of(c)
        raw = cost.mean(axis=1) if self.aggregate == "mean" else cost[:, -1]
        return self._grazing(traj, ctx, np.where(bad, np.inf, raw))


# ---------------------------------------------------------------------------- path critics
class PathDistCritic(Critic):
    """Distance of the trajectory's end to the path (DWB ``PathDist``): ``min_j |e_i - v_j|``, m.

    All zeros when the path is empty.
    """

    name = "path_dist"

    def score(self, traj: Trajectories, ctx: CriticContext) -> np.ndarray:
        """Raw scores (N,), m."""
        e = traj.poses[:, -1, :2]
        if len(ctx.path) == 0:
            return np.zeros(len(e))
        return ctx.end_vertex(traj)[1]


class GoalDistCritic(Critic):
    """Distance still to go along the path from the trajectory's end (DWB ``GoalDist``), m.

    ``s_{P-1} - s_{j*(e_i)} + path_remaining``: the arc length from the path vertex nearest to the
    end point to the path's end (DWB measures it by a flood fill from the local goal; along a
    pruned, clipped path this is the same quantity without a grid). Without a path,
    ``|e_i - goal|``, and zeros without either.
    """

    name = "goal_dist"

    def score(self, traj: Trajectories, ctx: CriticContext) -> np.ndarray:
        """Raw scores (N,), m."""
        e = traj.poses[:, -1, :2]
        if len(ctx.path) == 0:
            if not np.isfinite(ctx.goal).all():
                return np.zeros(len(e))
            return np.hypot(e[:, 0] - ctx.goal[0], e[:, 1] - ctx.goal[1])
        j, _ = ctx.end_vertex(traj)
        return ctx.progress_left(j)


class PathAlignCritic(Critic):
    """Alignment with the path (DWB ``PathAlign``): distance of a point ahead of the end to it.

    ``f_i = e_i + d_f u_i`` with ``u_i`` either

    * the end heading ``(cos theta_i(t_T), sin theta_i(t_T))`` (``heading=True``; the default for
      a differential base, and DWB's choice for any base): the critic then aligns the *robot's
      heading* with the path -- on an omnidirectional base whose DWA samples omega too
      (:class:`~rldwa.planning.dwa.planner.OmniDWA`) this is what turns the robot, so it faces
      along the path toward the person; or
    * the unit direction of motion over the last rollout step, ``(e_i - p_i(t_{T-1})) / |.|``
      (``heading=False``; the default for an omnidirectional base whose heading belongs to the
      heading controller; ``u_i = 0`` when it does not move): it aligns the *motion* instead.

    Raw score ``min_j |f_i - v_j|``, m: 0 when the forward point is on the path, up to about
    ``d_f`` when ``u_i`` points across or back along the (pruned) path. As in DWB it is switched
    off (zeros) when the path left is shorter than ``d_f`` or empty.

    Parameters
    ----------
    scale : float
        Weight.
    forward_point_distance : float
        ``d_f``, m (Nav2 default 0.325).
    holonomic : bool
        Which ``u_i`` to use by default: motion direction if ``True``, heading if ``False``.
    heading : bool, optional
        Force the heading (``True``) or the motion direction (``False``); default
        ``not holonomic``.
    """

    name = "path_align"

    def __init__(self, scale: float, forward_point_distance: float = 0.325,
                 holonomic: bool = True, heading: bool | None = None) -> None:
        super().__init__(scale)
        self.forward_point_distance = float(forward_point_distance)
        self.holonomic = bool(holonomic)
        self.heading = (not self.holonomic) if heading is None else bool(heading)

    def active(self, ctx: CriticContext) -> bool:
        """Whether the critic scores at all: a path of 2+ vertices and at least ``d_f`` left."""
        return len(ctx.path) >= 2 and (
            ctx.path_s[-1] + ctx.path_remaining >= self.forward_point_distance
        )

    def forward_points(self, traj: Trajectories) -> np.ndarray:
        """The forward points ``f_i = e_i + d_f u_i`` (N, 2), m."""
        return kernels.forward_points(np.ascontiguousarray(traj.poses, dtype=float),
                                      np.asarray(traj.start, dtype=float),
                                      self.forward_point_distance, self.heading)

    def score(self, traj: Trajectories, ctx: CriticContext) -> np.ndarray:
        """Raw scores (N,), m."""
        if not self.active(ctx):
            return np.zeros(traj.poses.shape[0])
        return ctx.forward_vertex(traj, self.forward_point_distance, self.heading)[1]


class GoalAlignCritic(PathAlignCritic):
    """Progress of the forward point along the path (DWB ``GoalAlign``), m.

    The :class:`GoalDistCritic` score of the forward point ``f_i = e_i + d_f u_i`` (heading by
    default, ``heading=True``): ``s_{P-1} - s_{j*(f_i)} + path_remaining``. Where the path is
    straight, ``GoalAlign - GoalDist ~ -d_f cos(theta_i - path direction)``: least when the
    heading points forward along the path, greatest when it points back -- the term that tells
    forward from backward, which :class:`PathAlignCritic` alone cannot (a point projected back
    along the path is on the path too). Switched off (zeros) like :class:`PathAlignCritic`.
    """

    name = "goal_align"

    def __init__(self, scale: float, forward_point_distance: float = 0.325,
                 holonomic: bool = True, heading: bool | None = True) -> None:
        super().__init__(scale, forward_point_distance, holonomic, heading)

    def score(self, traj: Trajectories, ctx: CriticContext) -> np.ndarray:
        """Raw scores (N,), m."""
        if not self.active(ctx):
            return np.zeros(traj.poses.shape[0])
        j, _ = ctx.forward_vertex(traj, self.forward_point_distance, self.heading)
        return ctx.progress_left(j)
