"""Personal space in the DWA: a person-proximity critic and a speed critic for retreating.

The followed person is not a static obstacle: when they turn back or pass the robot in a corridor
they walk *at* it, and a follower that only stops on arrival is walked into. The critic here uses
the person's predicted motion over the DWA horizon (constant velocity from the follower's
estimate, ``q(t) = q_0 + v t``) and scores every candidate rollout ``p_i(t_k)`` by how far it
would intrude into the person's personal space of radius ``m`` (``follow.min_distance``)::

    d_ik  = |p_i(t_k) - q(t_k)|                      (centre to centre, m)
    raw_i = max(0, m - min_k d_ik) + mean_k max(0, m - d_ik)

the worst intrusion over the horizon (so the robot picks the motion that keeps the largest
distance when it cannot keep ``m``) plus the mean intrusion (so that among motions with the same
worst case the one that is close for a shorter time wins).

**Looking past the rollout** (``hold_time``, the retreat planner's): a person who walks at the
robot for longer than the DWA horizon is not gone when the rollout ends. Scored over the horizon
alone, backing away always looks best, even when the person walks faster than the robot can
reverse or the robot is backing into a dead end, and the run ends in contact (measured, ``real``:
h1-corridor-turn-back, the person at 0.6-0.7 m/s against the base's 0.6 m/s, and random-42,
cornered between the target and another walker). With ``hold_time = H`` the rollout's last pose
``p_i(T)`` is also scored at the times ``T + dt_s, ..., T + H`` (``dt_s`` the rollout's step)
against the person's continued prediction: the robot is assumed to *stop* there (braking is
always possible; driving on is not, a wall may be next). A motion that steps aside out of the
person's way then scores better than one that only delays the contact.

The critic is soft (never ``inf``): the obstacle critic alone decides what is admissible, so a
retreat never goes into a wall and a robot cornered between a wall and the person still picks
its best move instead of stopping.

The default ``m = 0.8`` m lies in Hall's *personal* zone (0.45-1.2 m; E. T. Hall, *The Hidden
Dimension*, 1966), the zone socially-aware navigation keeps clear of a person it is not
interacting with (R. Rios-Martinez, A. Spalanzani, C. Laugier, "From Proxemics Theory to
Socially-Aware Navigation: A Survey", Int. J. Social Robotics 7:137-153, 2015).
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from rldwa.planning.costmap import Costmap
from rldwa.planning.dwa import kernels
from rldwa.planning.dwa.critics import Critic, CriticContext
from rldwa.planning.dwa.generator import Trajectories


def predicted_person(person: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Constant-velocity predictions ``q(t) = q_0 + v t`` (K, T, 2) from ``[x, y, vx, vy]`` rows
    (shape (4,) or (K, 4): the followed person and any other people)."""
    p = np.asarray(person, dtype=float).reshape(-1, 4)
    t = np.asarray(times, dtype=float).reshape(1, -1, 1)
    return p[:, None, :2] + p[:, None, 2:] * t


def predicted_distances(traj: Trajectories, person: np.ndarray,
                        offsets: np.ndarray | None = None) -> np.ndarray:
    """Centre distances ``d_ik`` (N, T) of every rollout pose to the nearest predicted person, m.

    ``offsets`` (K,), m: added to each person's distance before the nearest is taken (a person
    whose personal space is ``s`` smaller than the critic's ``m`` is ``m - s`` farther away).
    """
    people = np.ascontiguousarray(person, dtype=float).reshape(-1, 4)
    if len(people) == 0:
        return kernels.person_distances_reference(traj.poses, traj.times, people)
    off = (np.zeros(len(people)) if offsets is None
           else np.ascontiguousarray(offsets, dtype=float).reshape(len(people)))
    return kernels.person_distances(np.ascontiguousarray(traj.poses, dtype=float),
                                    np.ascontiguousarray(traj.times, dtype=float), people, off)


def space_offsets(space: np.ndarray | None, min_distance: float) -> np.ndarray | None:
    """Offsets for :func:`predicted_distances` from per-person personal-space radii ``space``
    (K,; m): ``min_distance - space`` (None when ``space`` is None)."""
    if space is None:
        return None
    return min_distance - np.asarray(space, dtype=float).reshape(-1)


def intrusion(d: np.ndarray, min_distance: float) -> np.ndarray:
    """``max(0, m - min_k d_k) + mean_k max(0, m - d_k)`` per row of ``d`` (N, T) -> (N,), m."""
    gap = np.maximum(min_distance - d, 0.0)
    return gap.max(axis=-1) + gap.mean(axis=-1)


class PersonProximityCritic(Critic):
    """Intrusion into the person's personal space over the horizon (module docstring), m.

    Reads ``ctx.person`` (``[x, y, vx, vy]`` rows in the map frame, m and m/s: the followed
    person and any other people tracked, (4,) or (K, 4); None: all zeros). With several people
    ``d_ik`` is the distance to the nearest of them. ``ctx.person_space`` (K,; m), when given,
    is each person's own radius in place of ``min_distance`` (a bystander the robot squeezes
    past, :class:`~rldwa.planning.navigator.Navigator`): the intrusion is then into the nearest
    person's own space, ``max_j max(0, m_j - d_ijk)``.

    Parameters
    ----------
    scale : float
        Weight.
    min_distance : float
        Personal-space radius ``m`` between body centres, m.
    hold_time : float, optional
        Also score the robot standing at the rollout's last pose for this long past the
        horizon, s (module docstring; 0: the horizon only).
    drive_on : float, optional
        With ``hold_time``: the robot does not stand but drives on at its last velocity until
        a wall (:func:`held_rollouts` with ``ctx.costmap``), its footprint a disc of this
        radius, m (0: it stands).
    project : float, optional
        Also score the last distance carried on for this long at its rate there, s
        (:func:`projected_distances`; 0: no projection): a motion that still loses ground to
        the person when the scored time ends is scored by where that leads.
    """

    name: ClassVar[str] = "person_proximity"
    reason: ClassVar[str] = "too close to the person"

    def __init__(self, scale: float, min_distance: float, hold_time: float = 0.0,
                 drive_on: float = 0.0, project: float = 0.0) -> None:
        super().__init__(scale)
        self.min_distance = float(min_distance)
        if not (math.isfinite(hold_time) and hold_time >= 0):
            raise ValueError(f"hold_time must be >= 0 s, got {hold_time!r}")
        if not (math.isfinite(drive_on) and drive_on >= 0):
            raise ValueError(f"drive_on must be a radius >= 0 m, got {drive_on!r}")
        if not (math.isfinite(project) and project >= 0):
            raise ValueError(f"project must be >= 0 s, got {project!r}")
        self.hold_time = float(hold_time)
        self.drive_on = float(drive_on)
        self.project = float(project)

    def score(self, traj: Trajectories, ctx: CriticContext) -> np.ndarray:
        """Raw scores (N,), m."""
        person = getattr(ctx, "person", None)
        if person is None or self.min_distance <= 0:
            return np.zeros(len(traj.twists))
        if self.hold_time > 0 and traj.poses.shape[1] > 0:
            costmap = getattr(ctx, "costmap", None) if self.drive_on > 0 else None
            traj = held_rollouts(traj, self.hold_time, costmap, self.drive_on)
        off = space_offsets(getattr(ctx, "person_space", None), self.min_distance)
        d = predicted_distances(traj, person, off)
        if self.project > 0:
            d = projected_distances(d, traj.times, self.project)
        return intrusion(d, self.min_distance)


def projected_distances(d: np.ndarray, times: np.ndarray, project: float) -> np.ndarray:
    """The distances ``d`` (N, T) with one more column: the last distance carried on for
    ``project`` s at its closing rate there, ``d_T + project * min((d_T - d_{T-1}) / dt, 0)``
    (N, T + 1), m; ``d`` itself for fewer than two times.

    A person who walks faster than the robot can back away is still gaining on it when the
    scored time ends; the extra column scores where that leads (a person who passes by or
    falls behind adds nothing).
    """
    if d.shape[-1] < 2 or len(times) < 2:
        return d
    step = float(times[-1] - times[-2])
    if not step > 0:
        return d
    rate = np.minimum((d[:, -1] - d[:, -2]) / step, 0.0)
    return np.concatenate([d, (d[:, -1] + project * rate)[:, None]], axis=1)


def held_rollouts(traj: Trajectories, hold_time: float, costmap: Costmap | None = None,
                  radius: float = 0.0) -> Trajectories:
    """The rollouts extended by ``hold_time`` s past their last pose.

    The extra times continue the rollout's last step ``times[-1] - times[-2]`` (or ``times[-1]``
    for a one-pose rollout) up to ``times[-1] + hold_time``. Without ``costmap`` the robot stands
    at its last pose. With it, the robot drives on at its last step's velocity until the next
    pose would bring its footprint (a disc of ``radius``, m) closer to an obstacle than
    ``radius`` (``costmap.clearance_at``), and stands at the last free pose. Poses (N, T + H, 3).
    """
    t = traj.times
    step = float(t[-1] - t[-2]) if len(t) > 1 else float(t[-1])
    if not step > 0:
        return traj
    h = max(1, math.ceil(hold_time / step - 1e-9))
    extra = t[-1] + step * np.arange(1, h + 1)
    n = len(traj.poses)
    last = traj.poses[:, -1, :]
    ext = np.broadcast_to(last[:, None, :], (n, h, last.shape[1])).copy()
    if costmap is not None and traj.poses.shape[1] > 1 and n:
        v = (traj.poses[:, -1, :2] - traj.poses[:, -2, :2]) / step
        k = step * np.arange(1, h + 1)
        xy = last[:, None, :2] + v[:, None, :] * k[None, :, None]
        blocked = costmap.clearance_at(xy.reshape(-1, 2)).reshape(n, h) < radius
        free = np.where(blocked.any(axis=1), blocked.argmax(axis=1), h)  # poses before a block
        src = np.minimum(np.arange(h)[None, :], free[:, None] - 1)
        moved = np.take_along_axis(xy, np.maximum(src, 0)[..., None], axis=1)
        ext[..., :2] = np.where((src >= 0)[..., None], moved, last[:, None, :2])
    poses = np.concatenate([traj.poses, ext], axis=1)
    return traj._replace(poses=poses, times=np.concatenate([t, extra]))


class SpeedCritic(Critic):
    """Planar speed of the candidate, ``|(vx_i, vy_i)|`` m/s: the least motion that will do.

    Used by the retreat planner, which has no path: among motions that keep the personal space
    it prefers standing still.
    """

    name: ClassVar[str] = "speed"

    def score(self, traj: Trajectories, ctx: CriticContext) -> np.ndarray:
        """Raw scores (N,), m/s."""
        return np.hypot(traj.twists[:, 0], traj.twists[:, 1])


class ContinuityCritic(Critic):
    """Change of the planar motion from the previous cycle's choice, in the map frame, m/s:
    ``|R(theta_0) (vx_i, vy_i) - u_prev|``.

    A stateful tie-breaker for the retreat planner, the soft form of Nav2 DWB's
    ``OscillationCritic``: when the person walks straight at the robot, stepping aside to the
    left and to the right score alike, and a planner that re-decides every period alternates
    between them, so the base, ramping toward each in turn, never leaves the person's way
    (measured: a person walking down a corridor's centre line at 0.72 m/s was backed away from
    at 0.6 m/s, ``vy`` commands alternating +-0.34 m/s, until contact). Scoring the change from
    the last choice keeps the side once chosen; at a weight of 1 per m/s a reversal costs what
    ~1 cm of intrusion costs in the person-proximity critic (weight 100 per m), so it never
    outweighs a real difference in the person's space.

    Call :meth:`commit` with the chosen twist after each cycle and :meth:`reset` when the
    manoeuvre ends; without a previous choice the scores are 0.
    """

    name: ClassVar[str] = "continuity"

    def __init__(self, scale: float) -> None:
        super().__init__(scale)
        self.previous: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the previous choice."""
        self.previous = None

    def commit(self, twist: np.ndarray, theta: float) -> None:
        """Remember the chosen body twist ``[vx, vy, ...]`` (m/s) at heading ``theta`` (rad)."""
        c, s = math.cos(theta), math.sin(theta)
        self.previous = np.array([c * twist[0] - s * twist[1], s * twist[0] + c * twist[1]])

    def score(self, traj: Trajectories, ctx: CriticContext) -> np.ndarray:
        """Raw scores (N,), m/s."""
        if self.previous is None:
            return np.zeros(len(traj.twists))
        th = float(traj.start[2])
        c, s = math.cos(th), math.sin(th)
        vx, vy = traj.twists[:, 0], traj.twists[:, 1]
        return np.hypot(c * vx - s * vy - self.previous[0], s * vx + c * vy - self.previous[1])


def threatened(xy: np.ndarray, person: np.ndarray | None, min_distance: float,
               horizon: float, steps: int = 18, space: np.ndarray | None = None) -> bool:
    """Whether a robot standing at ``xy`` would have a person (rows of ``person``) within
    ``min_distance`` (or within each person's own radius ``space`` (K,), m).

    Checks the constant-velocity prediction at ``steps`` times over ``[0, horizon]`` s.
    """
    if person is None or min_distance <= 0:
        return False
    q = predicted_person(person, np.linspace(0.0, horizon, steps))
    d = np.hypot(q[..., 0] - xy[0], q[..., 1] - xy[1])
    if space is None:
        return bool(d.min() < min_distance)
    return bool((d < np.asarray(space, dtype=float).reshape(-1, 1)).any())


__all__ = ["ContinuityCritic", "PersonProximityCritic", "SpeedCritic", "held_rollouts", "intrusion",
           "predicted_distances", "predicted_person", "projected_distances", "space_offsets",
           "threatened"]
