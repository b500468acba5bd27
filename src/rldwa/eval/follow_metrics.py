"""Following-in-a-home diagnostics: contacts, personal space, identity, losses, being stuck.

Computed from the simulator's ground-truth log and the follower's per-step :class:`FollowTrace`
(what it did and why), so a failed run says what went wrong (DESIGN.md section 5 keys):

- ``wall_collisions``, ``person_contacts``: steps whose robot disc overlapped the map, resp. a
  person's disc (the target or another walker; a person walking into a standing robot counts);
- ``time_too_close_s``: time with the target closer than ``follow.min_distance`` (centres);
- ``target_switches``: times the follower's person estimate moved onto someone else (it is
  within ``WRONG_GATE`` of another walker and farther than ``WRONG_GATE`` from the target: a
  walker brushing past the target, both near the estimate, is not a switch) while the estimate
  is fresh (a measurement accepted within ``FRESH_AGE``: an estimate held or extrapolated while
  the target is unseen, that a walker happens to pass, was not taken over by anyone);
  ``crossings``: times another walker's centre entered the corridor of half-width
  ``CROSS_WIDTH`` around the robot-target segment (between them, not behind either), the
  occasions for a switch (the issue's rate: switches per 100 crossings);
  ``time_on_wrong_person_s``: time spent so;
- ``lost_events``: entries into the ``search`` mode after the first ``follow`` step (before the
  first sighting the robot only looks for the person); ``reacquire_time_s``: mean time from an
  entry to the next ``follow`` step (a search that never ends counts up to the run's end; 0 when
  the person was never lost);
- ``stuck_s``: time the robot stood (planar speed < ``STUCK_SPEED``) while following, neither
  arrived nor retreating, the target farther than ``truncate_distance + STUCK_MARGIN``;
- ``final_mode``, ``final_reason``: the follower's last mode and reason; and
  ``final_person_distance_m``: the centre distance at the end.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

#: The estimate counts as on another walker within this distance of them, m.
WRONG_GATE = 0.6
#: The estimate counts as fed by measurements (not held) up to this age, s.
FRESH_AGE = 0.5
#: Half-width of the robot-target corridor a crossing walker enters, m (two body radii).
CROSS_WIDTH = 0.5
#: Below this planar speed the robot counts as standing, m/s.
STUCK_SPEED = 0.05
#: Standing farther than ``truncate_distance`` plus this from the person counts as stuck, m.
STUCK_MARGIN = 0.5
#: A run "ends near the person" when its final centre distance is at most this, m (issue 10).
NEAR_END = 1.5


class FollowTrace:
    """The follower's output per step, collected by the episode loop.

    One :meth:`append` per control step (the reset record of the simulator log has none).
    """

    def __init__(self) -> None:
        self.mode: list[str] = []
        self.reason: list[str] = []
        self.goal: list[tuple[float, float]] = []
        self.age: list[float] = []

    def __len__(self) -> int:
        return len(self.mode)

    def append(self, mode: str, reason: str, goal: tuple[float, float] | None,
               age: float = float("nan")) -> None:
        """Record one step: the mode, its reason, the person estimate used (m) or None, and
        the estimate's age (s; NaN: unknown, counts as fresh)."""
        self.age.append(float(age))
        self.mode.append(str(mode))
        self.reason.append(str(reason))
        self.goal.append((float("nan"), float("nan")) if goal is None else
                         (float(goal[0]), float(goal[1])))

    def to_arrays(self) -> dict[str, np.ndarray]:
        """``mode`` (N,) str, ``reason`` (N,) str, ``goal`` (N, 2) m (NaN when none), ``age``
        (N,) s."""
        return {"mode": np.array(self.mode, dtype=object),
                "reason": np.array(self.reason, dtype=object),
                "age": np.array(self.age, dtype=float),
                "goal": np.array(self.goal, dtype=float).reshape(-1, 2)}


class FollowDiagnostics(NamedTuple):
    """See the module docstring (times in s, distances in m)."""

    wall_collisions: int
    person_contacts: int
    time_too_close_s: float
    target_switches: int
    time_on_wrong_person_s: float
    lost_events: int
    reacquire_time_s: float
    stuck_s: float
    final_person_distance_m: float
    final_mode: str
    final_reason: str
    crossings: int = 0


def crossings(robot: np.ndarray, person: np.ndarray, others: np.ndarray) -> int:
    """Entries of other walkers into the robot-target corridor (module docstring).

    ``robot`` (N, >=2), ``person`` (N, 2), ``others`` (N, K, 2) positions, m.
    """
    a, b = robot[:, None, :2], person[:, None, :]
    ab = b - a
    n2 = np.maximum(np.sum(ab * ab, axis=-1), 1e-12)
    u = np.sum((others - a) * ab, axis=-1) / n2  # (N, K) along the segment
    foot = a + np.clip(u, 0.0, 1.0)[..., None] * ab
    d = np.hypot(*(others - foot).transpose(2, 0, 1))
    inside = (u > 0.0) & (u < 1.0) & (d < CROSS_WIDTH)
    return int(sum(_rising(inside[:, k]) for k in range(inside.shape[1])))


def _rising(flags: np.ndarray) -> int:
    f = np.asarray(flags, bool)
    return int(np.count_nonzero(f[1:] & ~f[:-1]) + (1 if len(f) and f[0] else 0))


def diagnostics(
    log: Mapping[str, np.ndarray],
    trace: Mapping[str, np.ndarray] | None = None,
    min_distance: float = 0.8,
    truncate_distance: float = 1.0,
) -> FollowDiagnostics:
    """The diagnostics of one run (module docstring).

    Parameters
    ----------
    log : mapping
        :meth:`~rldwa.sim.simulator.SimLog.to_arrays`: ``t`` (N,), ``robot`` (N, 3),
        ``robot_vel`` (N, 3), ``person`` (N, 2), ``collision`` (N,); optional ``wall_collision``
        and ``person_contact`` (N,) (else every collision counts as a wall collision) and
        ``others`` (N, K, 2) other walkers. The first record (reset) is excluded.
    trace : mapping, optional
        :meth:`FollowTrace.to_arrays` with N - 1 steps; without it the follower-side figures
        are 0 and the final mode and reason empty.
    min_distance, truncate_distance : float
        ``follow.min_distance`` and ``follow.truncate_distance``, m.
    """
    t = np.asarray(log["t"], float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    robot = np.asarray(log["robot"], float)[1:]
    person = np.asarray(log["person"], float)[1:]
    coll = np.asarray(log["collision"], bool)[1:]
    wall = np.asarray(log.get("wall_collision", coll), bool)[1:]
    contact = np.asarray(log.get("person_contact", np.zeros(len(coll) + 1, bool)), bool)[1:]
    dist = np.hypot(*(person - robot[:, :2]).T)
    speed = np.hypot(*np.asarray(log["robot_vel"], float)[1:, :2].T)
    n = len(robot)
    switches, wrong_s, lost, reacq, stuck = 0, 0.0, 0, 0.0, 0.0
    others = log.get("others")
    n_cross = 0
    if others is not None and np.asarray(others).size:
        n_cross = crossings(robot, person, np.asarray(others, float)[1:])
    mode_last, reason_last = "", ""
    if trace is not None and len(trace["mode"]) == n and n > 0:
        mode = np.asarray(trace["mode"], dtype=object)
        reason = np.asarray(trace["reason"], dtype=object)
        goal = np.asarray(trace["goal"], float).reshape(-1, 2)
        mode_last, reason_last = str(mode[-1]), str(reason[-1])
        if others is not None and np.asarray(others).size:
            oth = np.asarray(others, float)[1:]  # (n, K, 2)
            d_oth = np.hypot(oth[..., 0] - goal[:, None, 0], oth[..., 1] - goal[:, None, 1])
            d_tgt = np.hypot(*(goal - person).T)
            with np.errstate(invalid="ignore"):
                near = np.nanmin(np.where(np.isfinite(d_oth), d_oth, np.inf), axis=1)
                wrong = np.isfinite(goal).all(axis=1) & (near < WRONG_GATE) & (d_tgt > WRONG_GATE)
                age = np.asarray(trace.get("age", np.full(n, np.nan)), float)
                wrong &= ~(age > FRESH_AGE)  # NaN (unknown): fresh
            switches = _rising(wrong)
            wrong_s = float(np.count_nonzero(wrong) * dt)
        search = mode == "search"
        seen = np.flatnonzero(mode == "follow")
        search &= np.arange(n) > (seen[0] if len(seen) else n)  # not before the first sighting
        lost = _rising(search)
        if lost:
            starts = np.flatnonzero(search & ~np.r_[False, search[:-1]])
            follow = np.flatnonzero(mode == "follow")
            waits = []
            for s in starts:
                later = follow[follow > s]
                waits.append(((later[0] if len(later) else n) - s) * dt)
            reacq = float(np.mean(waits))
        standing = (mode == "follow") & (speed < STUCK_SPEED) \
            & ~np.isin(reason, ("arrived", "retreat")) & (dist > truncate_distance + STUCK_MARGIN)
        stuck = float(np.count_nonzero(standing) * dt)
    return FollowDiagnostics(
        wall_collisions=int(np.count_nonzero(wall)),
        person_contacts=int(np.count_nonzero(contact)),
        time_too_close_s=float(np.count_nonzero(dist < min_distance) * dt),
        target_switches=switches,
        time_on_wrong_person_s=wrong_s,
        lost_events=lost,
        reacquire_time_s=reacq,
        stuck_s=stuck,
        final_person_distance_m=float(dist[-1]) if n else float("nan"),
        final_mode=mode_last,
        final_reason=reason_last,
        crossings=n_cross,
    )


class FollowSummary(NamedTuple):
    """Issue 10's acceptance counts over a set of runs (:func:`follow_summary`).

    Attributes
    ----------
    runs : int
        Runs counted.
    wall, contact : int
        Runs with at least one wall collision, resp. person contact step.
    near : int
        Runs whose final person distance is at most :data:`NEAR_END`.
    switches, crossings : int
        Target switches and crossings, summed over the runs.
    """

    runs: int
    wall: int
    contact: int
    near: int
    switches: int
    crossings: int

    @property
    def near_fraction(self) -> float:
        """``near / runs`` (NaN for no runs)."""
        return self.near / self.runs if self.runs else float("nan")

    @property
    def switches_per_100(self) -> float:
        """Target switches per 100 crossings (NaN without crossings)."""
        return 100.0 * self.switches / self.crossings if self.crossings else float("nan")

    def meets_issue_10(self) -> bool:
        """0 wall collisions, 0 person contacts, >= 95 % ending near, <= 1 switch per 100
        crossings (no crossings: no switch allowed)."""
        return (self.wall == 0 and self.contact == 0 and self.near >= 0.95 * self.runs
                and 100 * self.switches <= self.crossings)


def follow_summary(runs: Sequence[Any]) -> FollowSummary:
    """:class:`FollowSummary` of runs' :class:`~rldwa.eval.metrics.RunMetrics` (or anything with
    ``wall_collisions``, ``person_contacts``, ``final_person_distance_m``, ``target_switches``
    and ``crossings``). One definition for the benchmark, the tests and the README."""
    rows = list(runs)
    return FollowSummary(
        runs=len(rows),
        wall=sum(m.wall_collisions > 0 for m in rows),
        contact=sum(m.person_contacts > 0 for m in rows),
        near=sum(bool(m.final_person_distance_m <= NEAR_END) for m in rows),
        switches=sum(int(m.target_switches) for m in rows),
        crossings=sum(int(m.crossings) for m in rows),
    )


__all__ = ["NEAR_END", "FollowDiagnostics", "FollowSummary", "FollowTrace", "crossings",
           "diagnostics", "follow_summary"]
