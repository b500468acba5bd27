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
worst case the one that is close for a shorter time wins). The critic is soft (never ``inf``):
the obstacle critic alone decides what is admissible, so a retreat never goes into a wall and a
robot cornered between a wall and the person still picks its best move instead of stopping.

The default ``m = 0.8`` m lies in Hall's *personal* zone (0.45-1.2 m; E. T. Hall, *The Hidden
Dimension*, 1966), the zone socially-aware navigation keeps clear of a person it is not
interacting with (R. Rios-Martinez, A. Spalanzani, C. Laugier, "From Proxemics Theory to
Socially-Aware Navigation: A Survey", Int. J. Social Robotics 7:137-153, 2015).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from rldwa.planning.dwa import kernels
from rldwa.planning.dwa.critics import Critic, CriticContext
from rldwa.planning.dwa.generator import Trajectories


def predicted_person(person: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Constant-velocity predictions ``q(t) = q_0 + v t`` (K, T, 2) from ``[x, y, vx, vy]`` rows
    (shape (4,) or (K, 4): the followed person and any other people)."""
    p = np.asarray(person, dtype=float).reshape(-1, 4)
    t = np.asarray(times, dtype=float).reshape(1, -1, 1)
    return p[:, None, :2] + p[:, None, 2:] * t


def predicted_distances(traj: Trajectories, person: np.ndarray) -> np.ndarray:
    """Centre distances ``d_ik`` (N, T) of every rollout pose to the nearest predicted person, m."""
    people = np.ascontiguousarray(person, dtype=float).reshape(-1, 4)
    if len(people) == 0:
        return kernels.person_distances_reference(traj.poses, traj.times, people)
    return kernels.person_distances(np.ascontiguousarray(traj.poses, dtype=float),
                                    np.ascontiguousarray(traj.times, dtype=float), people)


def intrusion(d: np.ndarray, min_distance: float) -> np.ndarray:
    """``max(0, m - min_k d_k) + mean_k max(0, m - d_k)`` per row of ``d`` (N, T) -> (N,), m."""
    gap = np.maximum(min_distance - d, 0.0)
    return gap.max(axis=-1) + gap.mean(axis=-1)


class PersonProximityCritic(Critic):
    """Intrusion into the person's personal space over the horizon (module docstring), m.

    Reads ``ctx.person`` (``[x, y, vx, vy]`` rows in the map frame, m and m/s: the followed
    person and any other people tracked, (4,) or (K, 4); None: all zeros). With several people
    ``d_ik`` is the distance to the nearest of them.

    Parameters
    ----------
    scale : float
        Weight.
    min_distance : float
        Personal-space radius ``m`` between body centres, m.
    """

    name: ClassVar[str] = "person_proximity"
    reason: ClassVar[str] = "too close to the person"

    def __init__(self, scale: float, min_distance: float) -> None:
        super().__init__(scale)
        self.min_distance = float(min_distance)

    def score(self, traj: Trajectories, ctx: CriticContext) -> np.ndarray:
        """Raw scores (N,), m."""
        person = getattr(ctx, "person", None)
        if person is None or self.min_distance <= 0:
            return np.zeros(len(traj.twists))
        return intrusion(predicted_distances(traj, person), self.min_distance)


class SpeedCritic(Critic):
    """Planar speed of the candidate, ``|(vx_i, vy_i)|`` m/s: the least motion that will do.

    Used by the retreat planner, which has no path: among motions that keep the personal space
    it prefers standing still.
    """

    name: ClassVar[str] = "speed"

    def score(self, traj: Trajectories, ctx: CriticContext) -> np.ndarray:
        """Raw scores (N,), m/s."""
        return np.hypot(traj.twists[:, 0], traj.twists[:, 1])


def threatened(xy: np.ndarray, person: np.ndarray | None, min_distance: float,
               horizon: float, steps: int = 18) -> bool:
    """Whether a robot standing at ``xy`` would have a person (rows of ``person``) within
    ``min_distance``.

    Checks the constant-velocity prediction at ``steps`` times over ``[0, horizon]`` s.
    """
    if person is None or min_distance <= 0:
        return False
    q = predicted_person(person, np.linspace(0.0, horizon, steps))
    d = np.hypot(q[..., 0] - xy[0], q[..., 1] - xy[1])
    return bool(d.min() < min_distance)


__all__ = ["PersonProximityCritic", "SpeedCritic", "intrusion", "predicted_distances",
           "predicted_person", "threatened"]
