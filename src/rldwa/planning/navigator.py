"""The navigation stack wired together: costmap, global planner, truncation, DWA.

:class:`Navigator` is what the follower, the Gymnasium env and the evaluation call every control
period (DESIGN.md section 1, stages 3-5)::

    goal (person) --replan at replan_rate Hz, or when the goal moved / the robot left the path-->
        GlobalPlanner.plan --truncate_path(truncate_distance)--> prune_path --> DWA

The robot has *arrived* when it is within ``truncate_distance + goal_tolerance`` of the goal with
a clear line of sight: the linear velocity is then zero. An omnidirectional base (``omni``) always
carries the yaw rate passed in (the heading controller's; None or non-finite -> 0), and its DWA
rolls out the yaw rate the base will execute for it (:meth:`KinematicLimits.executed_omega`).
The command is not clamped here: (vx, vy) and the DWA's omega lie in the dynamic window, the
rotation toward the goal saturates at ``max_omega``, and the follower's output clamp
(:meth:`KinematicLimits.clamp`) bounds the heading controller's omega. A differential base
(``diff``), whose DWA chooses ``(vx, omega)``, and an omnidirectional base whose DWA chooses
``(vx, vy, omega)`` (``omni-dwa``, plain DWB, no heading controller) turn in place toward the goal
once arrived (Nav2's ``RotateToGoal`` toward the truncated path's last pose, which faces the
person).

Personal space (``follow.min_distance``): the DWA scores the person's predicted motion
(:class:`~rldwa.planning.dwa.proximity.PersonProximityCritic`), and when a standing robot would
have the person (or another person) closer than ``min_distance`` within the DWA horizon
(they turn back, or pass it), a *retreat* DWA runs instead of stopping: no path, critics obstacle
(admissibility: never into a wall), person proximity and speed (the least motion that keeps the
distance); status ``retreat``. The retreat's candidates span the velocities reachable within the
DWA horizon, each rolled out with the acceleration ramp from the current velocity
(:mod:`rldwa.planning.dwa.ramp`), so "brake, then back away" is one of them. A differential
base may reverse in a retreat (its kinematics allow it; Nav2's ``min_vel_x: 0`` holds for
forward driving only): the follower clamps a retreat command to
:attr:`Navigator.retreat_limits`.

Giving way: when only bystanders (rows from ``target_rows`` on, or everyone while the followed
person is lost) threaten the personal space, a holonomic base steps aside at once if that keeps
them clear of contact over the look-ahead, instead of backing away along their path (measured,
``real`` random-10: the robot backed 14 s ahead of a walker, who led it away while the
followed person, unseen, was 2-3 m off; the run ended 11.8 m from them). The followed person
is still backed away from first: the robot follows them, and stepping aside in a corridor
passes them at ~0.5 m.

Bystanders (``target_rows``): the personal space is kept from everyone, so a bystander who
stands beside a doorway the path goes through would hold the robot forever: passing them costs
intrusion, waiting costs nothing (measured, ``real`` random-146: the robot stood 14 s in a
1.2 m doorway 0.8 m from a standing walker, its commands 0.01-0.05 m/s, and lost the person it
followed). Once the robot has stayed within :data:`HELD_RADIUS` for ``follow.squeeze_after`` s
with a bystander within :data:`SQUEEZE_NEAR`, or has been losing ground to its goal that long
(:meth:`Navigator._patience`; not arrived; a retreat that stays in place still counts), the
bystanders' personal space shrinks to ``follow.squeeze_distance`` until no
bystander is that near (the followed person's stays ``min_distance``): the robot squeezes past
as a person would, at the least intrusion the geometry leaves, and the obstacle critic still
keeps it off their body.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from rldwa.config import Config
from rldwa.geometry import bearing_error
from rldwa.planning.costmap import Costmap, scan_points
from rldwa.planning.dwa.critics import ObstacleCritic
from rldwa.planning.dwa.generator import Trajectories
from rldwa.planning.dwa.planner import DifferentialDWA, DwaResult, HolonomicDWA, OmniDWA
from rldwa.planning.dwa.proximity import (
    ContinuityCritic,
    PersonProximityCritic,
    SpeedCritic,
    held_rollouts,
    predicted_distances,
    projected_distances,
    threatened,
)
from rldwa.planning.global_planner import GlobalPlanner, PlanResult
from rldwa.planning.path import project_onto_path, prune_path, truncate_path
from rldwa.types import Command, Drive, LaserScan, Odometry, scan_problem
from rldwa.world.grid import OccupancyGrid

#: The drives and their DWA planners.
DRIVES = {Drive.OMNI: HolonomicDWA, Drive.OMNI_DWA: OmniDWA, Drive.DIFF: DifferentialDWA}
#: Weight of the retreat planner's speed critic, per m/s (it only breaks ties in favour of rest).
RETREAT_SPEED_SCALE = 1.0
#: Retreat samples per linear axis over the whole reachable window (odd: 0 is one of them; 0.086
#: m/s apart at 0.6 m/s); its yaw samples: the DWA's for ``diff``, 5 for ``omni-dwa``.
RETREAT_SAMPLES = 15
#: Look-ahead of the retreat's contact check, s: a person walking at 0.5 m/s needs 3.6 s from
#: ``truncate_distance`` (1 m) ahead of the robot to clear a personal space of 0.8 m behind it.
RETREAT_LOOKAHEAD = 3.6
#: A retreat whose chosen motion, driven on until a wall, would bring a person this close to
#: contact (centre distance below ``robot.radius + person.radius`` plus this, m) within
#: :data:`RETREAT_LOOKAHEAD` hands over to the step-aside planner.
RETREAT_CONTACT_MARGIN = 0.1
#: How far past :data:`RETREAT_LOOKAHEAD` the retreat's contact check carries a gap that is
#: still closing, s (:meth:`Navigator.look_ahead_gaps` ``project``): a person walking 0.1 m/s
#: faster than the base reverses gains 0.36 m on it over the look-ahead, and the retreat that
#: "kept them clear" ran on into a doorway they walked through (``real`` random-144: backed
#: away at 0.6 m/s from 0.93 m for 1.4 s, stepped aside at 0.65 m, 11 steps of contact). One
#: more look-ahead: a retreat that loses ground to the person hands over to the step-aside
#: while there is still room to make it.
RETREAT_PROJECT = RETREAT_LOOKAHEAD
#: Rollout horizon of the step-aside planner (holonomic bases), s: long enough to step aside
#: across half a corridor (0.5 m at 0.6 m/s after the 0.4 s ramp), short enough that doing so at
#: that speed is a constant-velocity sample that does not run into the wall beyond (over the
#: DWA's 1.7 s only lateral speeds <= 0.3 m/s stay admissible in a 1.56 m corridor); its
#: person-proximity critic scores the robot standing at the rollout's end for the rest of the
#: look-ahead (:mod:`rldwa.planning.dwa.proximity`).
ASIDE_TIME = 1.0
#: Brake times of the step-aside planner's rollouts, s (:mod:`rldwa.planning.dwa.ramp`, "go,
#: then brake"): each sample is also rolled out braking to rest from each of these, so the robot
#: can step aside at full speed to a place by the wall instead of closing on it exponentially
#: (``real`` h1-corridor-turn-back seeds 14 and 19); 0.1 s apart up to 0.6 s (0.06 m of travel
#: at 0.6 m/s between two), then 0.8 s.
ASIDE_BRAKE_TIMES = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8)
#: Weight of the step-aside planner's continuity critic, per m/s (a tie-breaker that keeps the
#: side once chosen).
ASIDE_CONTINUITY_SCALE = 1.0
#: A bystander slower than this stands, m/s (:meth:`Navigator._standing_keep_out`; a walking
#: person's estimate is 0.3 m/s or more, a standing one's noise below 0.1-0.2).
STANDING_SPEED = 0.25
#: When the robot is already within ``min_distance`` of a standing bystander, the plan's
#: keep-out disc around them ends this far short of the robot, m (the start must lie outside).
KEEP_OUT_GAP = 0.1
#: A robot that stays within this of where it began to wait is held, m.
HELD_RADIUS = 0.2
#: A bystander this close to the robot (centres, m) can be what holds it; squeezing past ends
#: once none is (two personal spaces of 0.8 m).
SQUEEZE_NEAR = 1.6


class NavOutput(NamedTuple):
    """One control period of the navigation stack.

    Attributes
    ----------
    command : Command
        Body twist to send, m/s and rad/s (``omni``: the yaw rate passed in, not yet clamped).
    path : ndarray, shape (K, 3)
        The truncated, pruned path followed now (empty when there is none).
    status : str
        ``ok``, ``arrived``, ``no_admissible`` (DWA found nothing safe), a planner failure
        (``no_path``, ``start_blocked``, ``invalid_input``), ``invalid_odometry``,
        ``invalid_goal``, ``no_scan`` (no usable beam: no return and no clear ``+inf`` beam)
        or ``retreat`` (backing away or stepping aside from the person).
    dwa : DwaResult or None
        The DWA's debug record when it ran.
    plan : PlanResult or None
        The last global plan.
    """

    command: Command
    path: np.ndarray
    status: str
    dwa: DwaResult | None
    plan: PlanResult | None


class Navigator:
    """Costmap + global planner + DWA for one map.

    Parameters
    ----------
    grid : OccupancyGrid
        The static map.
    config : Config, optional
        Parameters (robot, costmap, follow, navigation, dwa, sim.dt).
    drive : {"omni", "omni-dwa", "diff"}
        ``omni``: :class:`HolonomicDWA` over (vx, vy), the yaw rate from outside; ``omni-dwa``:
        :class:`OmniDWA` over (vx, vy, omega); ``diff``: :class:`DifferentialDWA` over
        (vx, omega).
    """

    def __init__(self, grid: OccupancyGrid, config: Config | None = None,
                 drive: Drive | str = Drive.OMNI) -> None:
        if drive not in DRIVES:
            raise ValueError(f"drive must be one of {', '.join(DRIVES)}, got {drive!r}")
        self.config = config or Config()
        self.drive = Drive(drive)
        c = self.config
        self.costmap = Costmap.from_grid(grid, c.robot, c.costmap)
        self.planner = GlobalPlanner(self.costmap)
        m = c.follow.min_distance
        self.dwa = DRIVES[drive](c.robot, c.dwa, c.costmap, dt=c.sim.dt, min_person_distance=m)
        self.limits = self.dwa.limits
        retreat_samples = replace(
            c.dwa, vx_samples=RETREAT_SAMPLES, vy_samples=RETREAT_SAMPLES,
            vtheta_samples=c.dwa.vtheta_samples if self.drive == Drive.DIFF else 5)
        obstacle = ObstacleCritic(c.dwa.obstacle_scale, c.robot.radius,
                                  c.costmap.inflation_radius, c.costmap.cost_scaling_factor)
        person_scale = max(c.dwa.person_scale, 1.0)
        self.retreat_dwa = DRIVES[drive](
            c.robot, retreat_samples, c.costmap, dt=c.sim.dt, min_vx=-c.robot.max_vx, ramp=True,
            critics=(obstacle,
                     PersonProximityCritic(person_scale, m,
                                           hold_time=RETREAT_LOOKAHEAD - c.dwa.sim_time,
                                           drive_on=c.robot.radius, project=RETREAT_PROJECT),
                     SpeedCritic(RETREAT_SPEED_SCALE)),
        )
        #: The step-aside planner (holonomic bases; None for ``diff``, which can only back off).
        self.aside_dwa = None
        if self.drive.holonomic:
            self.aside_dwa = DRIVES[drive](
                c.robot, replace(retreat_samples, sim_time=ASIDE_TIME), c.costmap, dt=c.sim.dt,
                min_vx=-c.robot.max_vx, ramp=True, brake_times=ASIDE_BRAKE_TIMES,
                critics=(obstacle,
                         PersonProximityCritic(person_scale, m,
                                               hold_time=RETREAT_LOOKAHEAD - ASIDE_TIME),
                         SpeedCritic(RETREAT_SPEED_SCALE),
                         ContinuityCritic(ASIDE_CONTINUITY_SCALE)))
            self._continuity = self.aside_dwa.critics[-1]
        #: The limits of a ``retreat`` command: as :attr:`limits`, but any base may reverse.
        self.retreat_limits = self.retreat_dwa.limits
        self.reset()

    def reset(self) -> None:
        """Forget the current plan."""
        self._plan: PlanResult | None = None
        self._plan_time = -math.inf
        self._plan_goal = np.full(2, np.nan)
        self._path = np.empty((0, 3))
        self._stand_since = math.inf
        self._stand_xy = (math.nan, math.nan)
        self._ground_since, self._ground_least = math.inf, math.inf
        self._squeeze = self._bystander_near = False
        self._keep_out: np.ndarray | None = None
        self._end_aside()

    # ------------------------------------------------------------------ helpers
    def _stop(self, status: str, omega: float = 0.0) -> NavOutput:
        return NavOutput(Command(0.0, 0.0, omega), self._path, status, None, self._plan)

    def _needs_replan(self, time: float, xy: np.ndarray, goal: np.ndarray) -> bool:
        if self._plan is None or not self._plan.ok or len(self._path) < 2:
            return True
        period = 1.0 / self.config.follow.replan_rate
        if not math.isfinite(time) or time - self._plan_time >= period:
            return True
        if time < self._plan_time:  # clock went backwards (a new episode)
            return True
        n = self.config.navigation
        if np.hypot(*(goal - self._plan_goal)) > n.replan_goal_shift:
            return True
        return project_onto_path(self._path, xy)[3] > n.replan_path_deviation

    def arrived(self, xy: np.ndarray, goal: np.ndarray) -> bool:
        """Within ``truncate_distance + goal_tolerance`` of the goal with a clear line of sight."""
        d = float(np.hypot(*(goal - xy)))
        f = self.config.follow
        if d > f.truncate_distance + f.goal_tolerance:
            return False
        return bool(self.costmap.grid.line_of_sight(xy, goal))

    def look_ahead_gaps(self, res: DwaResult, times: np.ndarray, person: np.ndarray,
                        project: float = 0.0) -> np.ndarray:
        """Per candidate of ``res`` (N,): the closest centre distance (m) to any person row over
        :data:`RETREAT_LOOKAHEAD` if the robot takes that rollout (sampled at ``times``) and then
        drives on at its last velocity until a wall stops it
        (:func:`~rldwa.planning.dwa.proximity.held_rollouts`); ``-inf`` for the candidates the
        DWA rejected.

        ``project`` (s, > 0): the gap is also no more than the end of the look-ahead's gap
        ``d_end`` carried on at its rate there, ``d_end + project * min(d'_end, 0)`` (a person
        who still gains on the robot when the look-ahead ends reaches it later: backing away
        from someone who walks faster than the base only postpones the contact).
        """
        traj = Trajectories(res.twists, res.trajectories, times, res.trajectories[0, 0])
        rest = RETREAT_LOOKAHEAD - float(times[-1])
        if rest > 0:
            traj = held_rollouts(traj, rest, self.costmap, self.config.robot.radius)
        d = predicted_distances(traj, person)
        if project > 0:
            d = projected_distances(d, traj.times, project)
        return np.where(np.isfinite(res.scores), d.min(axis=1), -np.inf)

    def _retreat(self, pose: np.ndarray, vel: np.ndarray, pts: np.ndarray,
                 w_exec: float | None, person: np.ndarray,
                 space: np.ndarray | None = None, give_way: bool = False) -> DwaResult:
        """The retreat: back off (:attr:`retreat_dwa`); but when no back-off motion, driven on
        until a wall, keeps the person :data:`RETREAT_CONTACT_MARGIN` clear of contact over the
        look-ahead (the person walks faster than the base reverses, or the robot would back
        into a dead end) and the base can, step aside (:attr:`aside_dwa`) if that keeps them
        farther. Once stepping aside, keep doing so until the retreat ends: re-deciding every
        period between the two alternates between them and leaves the robot in the way.
        ``give_way`` (only bystanders threaten): step aside first whenever that keeps them
        :data:`RETREAT_CONTACT_MARGIN` clear of contact (module docstring); a step-aside begun
        so ends once the followed person threatens (``real`` random-20: the give-way held for
        one period, and the step-aside it began carried the robot into the person)."""
        if self._aside_on and self._aside_give_way and not give_way:
            self._end_aside()  # the followed person threatens now: back off first again
        if self.aside_dwa is not None and self._aside_on:
            aside = self.aside_dwa.plan(pose, vel, None, pts, self.costmap, omega=w_exec,
                                        person=person, person_space=space)
            if aside.status == "ok":
                self._continuity.commit(aside.twists[aside.best_index], float(pose[2]))
                return aside
            self._end_aside()
        c = self.config
        contact = c.robot.radius + c.person.radius + RETREAT_CONTACT_MARGIN
        if give_way and self.aside_dwa is not None:
            aside = self.aside_dwa.plan(pose, vel, None, pts, self.costmap, omega=w_exec,
                                        person=person, person_space=space)
            if aside.status == "ok" and self.look_ahead_gaps(
                    aside, self.aside_dwa.generator.times, person)[aside.best_index] >= contact:
                self._aside_on = self._aside_give_way = True
                self._continuity.commit(aside.twists[aside.best_index], float(pose[2]))
                return aside
        res = self.retreat_dwa.plan(pose, vel, None, pts, self.costmap, omega=w_exec,
                                    person=person, person_space=space)
        if self.aside_dwa is None:
            return res
        best = (float(self.look_ahead_gaps(res, self.retreat_dwa.generator.times, person,
                                           RETREAT_PROJECT).max())
                if res.status == "ok" else -math.inf)
        if best >= contact:
            return res
        aside = self.aside_dwa.plan(pose, vel, None, pts, self.costmap, omega=w_exec,
                                    person=person, person_space=space)
        if aside.status != "ok":
            return res
        gaps = self.look_ahead_gaps(aside, self.aside_dwa.generator.times, person,
                                    RETREAT_PROJECT)
        if gaps[aside.best_index] <= best:
            return res
        self._aside_on, self._aside_give_way = True, False
        self._continuity.commit(aside.twists[aside.best_index], float(pose[2]))
        return aside

    def _end_aside(self) -> None:
        """The step-aside manoeuvre is over (or never began)."""
        self._aside_on = self._aside_give_way = False
        if self.aside_dwa is not None:
            self._continuity.reset()

    def _person_space(self, xy: np.ndarray, person: np.ndarray | None,
                      target_rows: int | None) -> np.ndarray | None:
        """Per-row personal-space radii (K,; m) while squeezing past bystanders (rows from
        ``target_rows`` on), else None (``min_distance`` for all); ends the squeeze, and the
        wait before it, once no bystander is within :data:`SQUEEZE_NEAR`."""
        by = None if person is None or target_rows is None else person[target_rows:]
        self._keep_out = None
        near = (np.zeros(0, dtype=bool) if by is None
                else np.hypot(by[:, 0] - xy[0], by[:, 1] - xy[1]) <= SQUEEZE_NEAR)
        self._bystander_near = bool(near.any())
        if not self._bystander_near:
            self._stand_since, self._squeeze = math.inf, False
            self._ground_since = math.inf
            return None
        if not self._squeeze:
            self._keep_out = self._standing_keep_out(xy, by[near])  # type: ignore[index]
            return None
        f = self.config.follow
        r = min(f.squeeze_distance, f.min_distance)
        space = np.full(len(person), f.min_distance)  # type: ignore[arg-type]
        space[target_rows:] = r
        self._keep_out = np.column_stack((by[near, :2], np.full(int(near.sum()), r)))  # type: ignore[index]
        return space

    def _standing_keep_out(self, xy: np.ndarray, by: np.ndarray) -> np.ndarray | None:
        """Keep-out discs ``[x, y, r]`` (K, 3; m) for the global plan around the bystanders
        ``by`` (K, 4) near the robot who stand (slower than :data:`STANDING_SPEED`): the plan
        goes round them at ``follow.min_distance`` (less the robot's distance to them minus
        :data:`KEEP_OUT_GAP` when it is already nearer), and when the discs close the way
        :meth:`~rldwa.planning.global_planner.GlobalPlanner.plan` ignores them. Without it
        the path ran past someone standing beside it and the DWA, held near the path by its
        path critics, crawled toward them until the squeeze rule let it pass at
        ``squeeze_distance`` (``tests/control/test_standing_people.py``: 5 s in a 4 m wide
        room). Walking people are not planned around: where they will be is the DWA's
        business (their predicted motion)."""
        if not len(by):
            return None
        st = by[np.hypot(by[:, 2], by[:, 3]) < STANDING_SPEED]
        if not len(st):
            return None
        d = np.hypot(st[:, 0] - xy[0], st[:, 1] - xy[1])
        r = np.minimum(self.config.follow.min_distance, d - KEEP_OUT_GAP)
        keep = r > 0.0
        if not keep.any():
            return None
        return np.column_stack((st[keep, :2], r[keep]))

    def _patience(self, time: float, xy: np.ndarray, goal_distance: float = math.nan) -> None:
        """Whether the robot is held with a bystander near (:meth:`_person_space` of this
        period): it has stayed within :data:`HELD_RADIUS` of where it began to wait, or it has
        been losing ground, its distance to the goal (m) :data:`HELD_RADIUS` above its least
        value of the wait and that least value ``follow.squeeze_after`` s old; squeeze after
        ``follow.squeeze_after`` s. (A speed threshold does not tell: a held DWA dithers at
        0.01-0.07 m/s. Nor does the displacement alone: ``real`` random-146 crept beside a
        bystander at 0.05-0.07 m/s, more than 0.2 m in 3 s, while the person walked from 2 to
        5.5 m away.)"""
        if not (self._bystander_near and math.isfinite(time)):
            self._stand_since = self._ground_since = math.inf
            return
        squeeze_after = self.config.follow.squeeze_after
        held = False
        if not math.isfinite(self._stand_since) or time < self._stand_since \
                or math.hypot(xy[0] - self._stand_xy[0], xy[1] - self._stand_xy[1]) > HELD_RADIUS:
            self._stand_since, self._stand_xy = time, (float(xy[0]), float(xy[1]))
        else:
            held = time - self._stand_since >= squeeze_after
        if math.isfinite(goal_distance):
            if not math.isfinite(self._ground_since) or time < self._ground_since \
                    or goal_distance < self._ground_least:
                self._ground_since, self._ground_least = time, goal_distance
            elif time - self._ground_since >= squeeze_after \
                    and goal_distance - self._ground_least >= HELD_RADIUS:
                held = True
        if held and not self._squeeze:
            self._squeeze = True
            self._plan_time = -math.inf  # replan around them next period

    # ------------------------------------------------------------------ main
    def compute(
        self,
        time: float,
        odom: Odometry,
        scan: LaserScan,
        goal_xy: np.ndarray,
        omega: float | None = None,
        person: np.ndarray | None = None,
        target_rows: int | None = None,
    ) -> NavOutput:
        """The command for this control period.

        Parameters
        ----------
        time : float
            Current time, s (drives the replanning rate).
        odom : Odometry
            Robot pose in the map frame and body velocity.
        scan : LaserScan
            The current scan (sensor at the robot centre); invalid beams are dropped.
        goal_xy : array-like, shape (2,)
            The goal (the person's estimated position), m.
        omega : float, optional
            ``omni`` only: the heading controller's yaw rate, carried in the command (None: 0);
            ignored by the drives whose DWA chooses omega.
        person : ndarray, shape (4,) or (K, 4), optional
            The person's estimate ``[x, y, vx, vy]`` (m, m/s) for the personal space, and rows
            for other people nearby; None (or no finite row): no personal space is kept.
        target_rows : int, optional
            How many leading rows of ``person`` are the followed person (0 while they are lost);
            the rest are bystanders, whose personal space shrinks while the robot squeezes past
            them (module docstring). None: every row is the followed person's (never squeeze).

        Returns
        -------
        NavOutput
            Never raises on bad input: non-finite odometry or goal, or an unusable scan
            (:func:`rldwa.types.scan_problem`), give a zero command and the status. A scan of
            only ``+inf`` (nothing in range) is usable: the DWA then sees the map alone.
        """
        external = self.drive.external_heading
        w_keep = float(omega) if external and omega is not None and math.isfinite(omega) else 0.0
        pose = np.array([odom.x, odom.y, odom.theta], dtype=float)
        vel = np.array([odom.vx, odom.vy, odom.omega], dtype=float)
        if not (np.isfinite(pose).all() and np.isfinite(vel).all()):
            return self._stop("invalid_odometry")
        goal = np.asarray(goal_xy, dtype=float).reshape(-1)
        if goal.size != 2 or not np.isfinite(goal).all():
            return self._stop("invalid_goal")
        pts = scan_points(scan, (pose[0], pose[1], pose[2]))
        if len(pts) == 0 and scan_problem(scan):  # all +inf (nothing in range) is usable
            return self._stop("no_scan")
        xy = pose[:2]
        if person is not None:
            person = np.asarray(person, dtype=float)
            if person.size == 0 or person.size % 4:
                person = None
            else:
                person = person.reshape(-1, 4)
                keep = np.isfinite(person).all(axis=1)
                if target_rows is not None:
                    target_rows = int(np.count_nonzero(keep[:max(int(target_rows), 0)]))
                person = person[keep]
                person = person if len(person) else None
        space = self._person_space(xy, person, target_rows)
        goal_distance = float(np.hypot(*(goal - xy)))
        m = self.config.follow.min_distance
        w_exec = (self.limits.executed_omega(vel[2], w_keep, self.config.sim.dt)
                  if external else None)
        waited = False  # whether _patience ran this period
        if person is not None and threatened(xy, person, m, self.config.dwa.sim_time,
                                             space=space):
            # a retreat that stays in place is still being held
            self._patience(time, xy, goal_distance)
            waited = True
            k = target_rows if target_rows is not None else len(person)
            give_way = k < len(person) and (k == 0 or not threatened(
                xy, person[:k], m, self.config.dwa.sim_time,
                space=None if space is None else space[:k]))
            res = self._retreat(pose, vel, pts, w_exec, person, space, give_way)
            if res.status == "ok":
                cmd = res.command
                if external:
                    cmd = Command(cmd.vx, cmd.vy, w_keep)
                elif self.drive == Drive.OMNI_DWA:  # turn toward the person while backing off
                    err = bearing_error((pose[0], pose[1], pose[2]), (goal[0], goal[1]))
                    lim = self.limits.max_omega
                    w = min(max(self.config.navigation.rotate_gain * err, -lim), lim)
                    cmd = Command(cmd.vx, cmd.vy, w)
                return NavOutput(cmd, self._path, "retreat", res, self._plan)
        self._end_aside()
        if self.arrived(xy, goal):
            self._stand_since = self._ground_since = math.inf
            if not external:
                err = bearing_error((pose[0], pose[1], pose[2]), (goal[0], goal[1]))
                m = self.limits.max_omega  # a saturating P law, as Nav2's RotateToGoal
                w = min(max(self.config.navigation.rotate_gain * err, -m), m)
                return NavOutput(Command(0.0, 0.0, w), self._path, "arrived", None, self._plan)
            return self._stop("arrived", w_keep)
        if self._needs_replan(time, xy, goal):
            plan = self.planner.plan(xy, goal, keep_out=self._keep_out)
            self._plan = plan
            self._plan_time = time if math.isfinite(time) else -math.inf
            self._plan_goal = goal.copy()
            if not plan.ok:
                self._path = np.empty((0, 3))
                return self._stop(plan.status, w_keep)
            self._path = truncate_path(plan.path, self.config.follow.truncate_distance, goal)
        self._path = prune_path(self._path, xy)
        res = self.dwa.plan(pose, vel, self._path, pts, self.costmap, omega=w_exec,
                            person=person, person_space=space)
        if not waited:
            self._patience(time, xy, goal_distance)
        if res.status != "ok":
            return NavOutput(Command(0.0, 0.0, w_keep), self._path, res.status, res, self._plan)
        cmd = res.command
        if external:
            cmd = Command(cmd.vx, cmd.vy, w_keep)
        return NavOutput(cmd, self._path, "ok", res, self._plan)
