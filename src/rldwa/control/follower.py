"""The person follower: one control step from sensors to ``Command(vx, vy, omega)``.

Pipeline of DESIGN.md section 1 (the same object runs in the simulator and in the ROS 2 node)::

    person measurement -> PersonTracker: placed with the odometry pose at its capture stamp
        (``perception.sync``), TargetEstimator (predicted to now; ``predict_horizon`` s while
        unseen, then held)
    heading controller (SAC | proportional | none) on [d, dtheta, omega_prev]  -> omega
    Navigator: global path to the person, truncated before them, DWA rollouts with that omega
                                                                              -> (vx, vy)
    merge [vx, vy, omega], the one clamp to KinematicLimits; watchdog
    (:mod:`rldwa.control.watchdog`) on stale, future-stamped or unusable inputs

A differential drive cannot decouple heading from motion: its DWA chooses (vx, omega) and the
heading controller is not used. Drive ``omni-dwa`` is the naive omnidirectional baseline (plain
Nav2 DWB on a holonomic base): its DWA chooses (vx, vy, omega) and the heading controller is not
used either. Modes (``FollowerOutput.mode``):

- ``follow``: navigating toward the person estimate, keeping ``min_distance`` from their
  predicted motion (reason ``retreat`` while backing away or stepping aside);
- ``search``: the person has been unseen longer than ``detection_timeout``
  (:mod:`rldwa.control.search`): go to where they are predicted to be (their last velocity
  carried ``predict_horizon`` s past the last sighting), then on along their way through the
  nearest doorway or frontier, then stand and rotate toward the side where they were last seen
  for a full turn (rotating also when they were never seen, once the run is
  ``detection_timeout`` s old: it starts facing them);
  once all that failed the reason says the search gave up (and what was searched), and the
  robot goes on turning in place toward that side until the person is seen again;
- ``stop``: inputs missing, stale (older than ``stale_timeout``), stamped in the future (beyond
  ``clock_skew``) or otherwise unusable (:func:`rldwa.control.watchdog.input_problem`): exactly
  zero command, in the same cycle, with the reason.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Literal, NamedTuple

import numpy as np

from rldwa.config import Config
from rldwa.control.heading import HeadingController, HeadingInput, ProportionalHeading
from rldwa.control.lidar_people import LidarPeopleTracker
from rldwa.control.others import OthersTracker
from rldwa.control.search import Search
from rldwa.control.standing_people import standing_people
from rldwa.control.target import (
    EstimatorState,
    PersonTracker,
    TargetEstimate,
    TargetEstimator,
    feedforward_rate,
    los_rate,
)
from rldwa.control.watchdog import input_problem
from rldwa.geometry import bearing_error
from rldwa.planning.dwa.proximity import threatened
from rldwa.planning.navigator import Navigator, NavOutput
from rldwa.types import STOP, Command, Drive, LaserScan, Odometry, PersonMeasurement
from rldwa.world.grid import OccupancyGrid

Mode = Literal["follow", "search", "stop"]
#: The camera without a measurement of the target this long (s: beyond its latency, 0.12 s, and
#: a burst of misses, 0.2 s, of the ``real`` profile) hands the target over to its LiDAR track.
HANDOVER_AFTER = 0.4
#: A LiDAR track within this distance of the estimate when the camera measures the target is
#: the target's, m.
LINK_GATE = 0.5
#: Without a linked track, the only moving LiDAR track started since the camera last measured
#: the target ``s`` s ago, within ``LINK_GATE + max_speed * s`` of where it did, is adopted, up
#: to this many s after.
ADOPT_WITHIN = 1.5
#: An adopted track must also lie within ``LINK_GATE + (2 |v| + ADOPT_SLACK) s`` of where the
#: camera's last estimate (velocity ``v``) predicts the target ``s`` s later: anywhere the
#: target can be after turning at its speed, or speeding up by this much (m/s).
ADOPT_SLACK = 0.5
#: A LiDAR track within ``LINK_GATE`` of another person the camera saw this recently (s) is that
#: person, not the target.
OTHER_SEEN = 0.5
#: A camera measurement farther than this from the target's LiDAR track (seen within
#: ``TRACK_FRESH`` s) is not fused (m): a frame with the depth of someone behind the target
#: (random-2: 1.4 m off along the line of sight, a target switch); for at most ``VETO_FOR`` s,
#: then the camera wins and the link is dropped.
DISAGREE = 1.0
TRACK_FRESH = 0.3
#: The scan and the camera measure different points of the body (the mean of a segment of
#: returns moved back by ``pi w / 8``, the depth at the shoulders' centre C), so a linked
#: track lies up to ~0.2 m from the camera's estimate, and the hand-over would step the
#: estimate by that much (``real`` h4-door-and-back seed 6: 0.1 m across the line of sight and
#: up to 0.17 m along it, growing as the person walked away). While the camera measures the
#: target, the offset ``camera - scan`` is averaged over the linked track's new scans (a
#: running mean, then this gain per scan) and added to the scan positions fed after the
#: hand-over; bounded by ``LINK_GATE``.
OFFSET_GAIN = 0.3
VETO_FOR = 0.3
#: When the camera shows someone else on the target's LiDAR track (:meth:`_tag_others`), the
#: scan positions that track fed into the estimate in the last this many s are taken back (the
#: estimator goes back to its state before the first of them): a walker stepping out from behind
#: a door frame between the robot and the target took the target's track, hidden from the scan
#: by the walker, 0.46-0.58 m off its prediction, for two scans, which confirmed the jump; the
#: camera saw the walker's visible half 0.1-0.3 s later (``real`` random-34: the estimate stayed
#: on the walker, a target switch). One ``CONFIRM_WITHIN``.
ROLLBACK_FOR = 1.0
#: A jump of the estimate that only the target's LiDAR track shows is confirmed by scans
#: spanning this long, s (three scans at 5.5 Hz; ``TargetEstimator.update``'s ``jump_span``):
#: two scans of one track are not two pieces of evidence, and the camera, 0.12 s behind,
#: needs a few frames to show who is there (``real`` random-214: the walker who took the
#: target's track stepped into view 0.1 s after the second scan).
SCAN_JUMP_SPAN = 0.35
#: While searching, the camera turns toward the nearest moving LiDAR track within this distance
#: (m) that is not someone the camera sees (``OTHER_SEEN``): it may be the target.
LOOK_WITHIN = 4.0
#: Half the shoulder width of an adult, m (biacromial breadth ~0.41 m for men and ~0.37 m for
#: women: ANSUR II, Gordon et al. 2014): two people overlap in the camera's view when their
#: centres' offset across the line of sight is below the sum of their projected half widths.
BODY_HALF_WIDTH = 0.2
#: Navigator statuses after which a search goal counts as unreachable.
UNREACHABLE = ("no_path", "start_blocked", "invalid_input", "invalid_goal")


class FollowerInput(NamedTuple):
    """Sensor data of one control step.

    Attributes
    ----------
    time : float
        Current time, s (the clock the stamps refer to).
    odom : Odometry or None
        Robot pose and velocity.
    scan : LaserScan or None
        Latest LiDAR scan, robot frame.
    person : PersonMeasurement or None
        A new person measurement in the map frame, or ``None`` if not seen this step.
    others : tuple of PersonMeasurement
        Other people the perception located this step (map frame); the robot keeps its
        personal-space distance from them too (:mod:`rldwa.control.others`).
    local : Odometry or None
        The same robot pose in a continuous local frame (ROS ``odom``) when ``odom`` comes from
        a map localiser that corrects it in steps; the LiDAR people tracker works in it
        (:mod:`rldwa.control.lidar_people`). None: ``odom`` is continuous.
    """

    time: float
    odom: Odometry | None
    scan: LaserScan | None
    person: PersonMeasurement | None = None
    others: tuple[PersonMeasurement, ...] = ()
    local: Odometry | None = None


class FollowerOutput(NamedTuple):
    """Result of one control step.

    Attributes
    ----------
    command : Command
        The velocity command to execute (body frame).
    mode : {"follow", "search", "stop"}
        What the follower is doing.
    reason : str
        Why (empty in normal following).
    target : TargetEstimate or None
        The person estimate used as the goal.
    nav : NavOutput or None
        The navigator's output (path, DWA record) when it ran.
    """

    command: Command
    mode: Mode
    reason: str = ""
    target: TargetEstimate | None = None
    nav: NavOutput | None = None


class PersonFollower:
    """Follow a person with the RL-DWA split (or a differential baseline).

    Parameters
    ----------
    grid : OccupancyGrid
        The static map (map frame).
    config : Config
        All parameters; ``follow`` and ``robot`` are used here.
    drive : {"omni", "omni-dwa", "diff"}
        Omnidirectional (DWA gives vx, vy; the heading controller gives omega), omnidirectional
        with the DWA choosing omega too (``omni-dwa``: DWA gives vx, vy, omega) or differential
        (DWA gives vx, omega).
    heading : HeadingController or None
        Yaw-rate law for the ``omni`` drive (default: the authors' proportional heuristic).
    """

    def __init__(
        self,
        grid: OccupancyGrid,
        config: Config | None = None,
        drive: Drive | str = Drive.OMNI,
        heading: HeadingController | None = None,
    ) -> None:
        self.config = config or Config()
        self.drive = Drive(drive)
        self.navigator = Navigator(grid, self.config, drive)
        self.limits = self.navigator.limits
        self.heading = heading if heading is not None else ProportionalHeading(
            max_omega=self.limits.max_omega
        )
        t, f = self.config.target, self.config.follow
        self.target = TargetEstimator(t.alpha, t.beta, f.predict_horizon, t.max_speed, t.gate,
                                      t.gate_floor)
        self.tracker = PersonTracker(self.config.perception.sync, estimator=self.target)
        self.others = OthersTracker()
        self.lidar_people = LidarPeopleTracker()
        self.search = Search(grid, self.navigator.planner, self.config.robot.radius,
                             f.search_omega, f.predict_horizon)
        self.reset()

    def reset(self) -> None:
        """Start a new run: forget the person, the path and the previous command."""
        self.tracker.reset()
        self.heading.reset()
        self.navigator.reset()
        self.search.reset()
        self.others.reset()
        self.lidar_people.reset()
        self._nav_status = ""
        self._last = STOP
        self._last_side = 1.0
        self._start: float | None = None
        self._camera_t = -math.inf
        self._camera_xy = np.zeros(2)
        self._camera_v = np.zeros(2)
        self._veto_t = math.inf
        self.target_track: int | None = None
        self._not_target: set[int] = set()
        #: (time, track id, estimator state before) of each scan position fed in the last
        #: ``ROLLBACK_FOR`` s since the camera last measured the target
        self._fed: list[tuple[float, int, EstimatorState]] = []
        self._offset_track: int | None = None
        self._scan_offset = np.zeros(2)
        self._offset_n = 0
        self._offset_t = -math.inf
        self._scan_t = math.nan
        self._standing = np.empty((0, 2))

    # ------------------------------------------------------------------ safety
    def _check_inputs(self, inp: FollowerInput) -> str:
        f = self.config.follow
        try:
            return input_problem(inp, f.stale_timeout, f.clock_skew)
        except (TypeError, ValueError, AttributeError) as exc:  # not numbers at all
            return f"malformed input ({type(exc).__name__})"

    # ------------------------------------------------------------------ step
    def step(self, inp: FollowerInput) -> FollowerOutput:
        """One control step. Never raises on bad sensor data: it stops and says why."""
        problem = self._check_inputs(inp)
        if problem:
            self._last = STOP
            return FollowerOutput(STOP, "stop", problem)
        odom: Odometry = inp.odom  # type: ignore[assignment]
        scan: LaserScan = inp.scan  # type: ignore[assignment]
        if self._start is None or inp.time < self._start:
            self._start = float(inp.time)
        self.lidar_people.update(scan, odom, inp.local)
        self.tracker.observe(odom, inp.person, self._disagrees, inp.local)
        self.others.update(inp.time, inp.others or ())
        if scan.stamp != self._scan_t:  # a new scan, placed where the robot was when taken
            self._scan_t = scan.stamp
            at = self.tracker.pose_at(scan.stamp) or (odom.x, odom.y, odom.theta)
            self.others.clear_free(inp.time, scan, at)
            self._standing = standing_people(scan, at, self.navigator.costmap)
        self._hand_over(inp)
        people = np.vstack((self.others.states(inp.time), self.lidar_people.states(inp.time)))
        est = self.tracker.estimate(inp.time)
        people = self._with_standing(people, est)
        if est is None:  # the robot starts facing the person: turn away only once it is a search
            waiting = inp.time - self._start < self.config.follow.detection_timeout
            return self._rotate("person never seen", est, inp, people, turn=not waiting)
        dth = bearing_error((odom.x, odom.y, odom.theta), (est.x, est.y))
        if inp.person is not None and abs(dth) > 1e-3:
            self._last_side = math.copysign(1.0, dth)
        lost = est.age > self.config.follow.detection_timeout
        goal = np.array([est.x, est.y])
        search = None
        if not lost:
            self.search.reset()
        else:
            search = self.search.step(inp.time, np.array([odom.x, odom.y]), est,
                                      self._nav_status == "arrived",
                                      self._nav_status in UNREACHABLE)
            if search.goal is None:  # look around (also once given up: the reason says so)
                self._nav_status = ""
                return self._rotate(search.reason, est, inp, people)
            goal = search.goal
            dth = bearing_error((odom.x, odom.y, odom.theta), (goal[0], goal[1]))
            look = self._candidate(inp) if self.drive.external_heading else None
            if look is not None:  # the omni base goes on to the goal, looking at the candidate
                dth = bearing_error((odom.x, odom.y, odom.theta), (look[0], look[1]))

        omega = None
        if self.drive.external_heading:
            d = math.hypot(goal[0] - odom.x, goal[1] - odom.y)
            # searching, the bearing is to a goal or a candidate: no person rate to feed forward
            ff = 0.0 if lost else feedforward_rate(est, odom, self.tracker.time_correct)
            omega = float(self.heading(HeadingInput(
                d, dth, self._last.omega, scan, los_rate(est, odom), est.age, odom.omega,
                self.tracker.placement_yaw, ff)))
        if not lost:
            people = np.vstack((np.array([[est.x, est.y, est.vx, est.vy]]), people))
        person = people if len(people) else None
        # omni: the navigator carries this omega (non-finite -> 0) beside the DWA's (vx, vy)
        nav = self.navigator.compute(inp.time, odom, scan, goal, omega=omega, person=person,
                                     target_rows=0 if lost else 1)
        self._nav_status = nav.status
        if nav.status == "no_scan":  # REP 117: only NaN / out-of-range beams, nothing usable
            self._last = STOP
            return FollowerOutput(STOP, "stop", "scan has no usable beam (NaN or out of range)")
        if search is not None and search.phase == "last_seen" and (
                nav.status == "arrived" or nav.status in UNREACHABLE):
            return self._rotate(search.reason, est, inp, people, nav)  # at the place: look
        limits = self.navigator.retreat_limits if nav.status == "retreat" else self.limits
        cmd = limits.clamp(nav.command)
        self._last = cmd
        if search is not None:
            return FollowerOutput(cmd, "search", search.reason, est, nav)
        return FollowerOutput(cmd, "follow", "" if nav.status == "ok" else nav.status, est, nav)

    def _with_standing(self, people: np.ndarray, est: TargetEstimate | None) -> np.ndarray:
        """``people`` (K, 4) and the standing people of the newest scan
        (:mod:`rldwa.control.standing_people`, velocity 0) that are not within ``LINK_GATE`` of
        a row already there, nor of the target's estimate while it is fresh (the target's own
        body: it has its row)."""
        rows = self._standing
        if not len(rows):
            return people
        known = people[:, :2]
        if est is not None and est.age <= self.config.follow.detection_timeout:
            known = np.vstack((known, [[est.x, est.y]]))
        if len(known):
            d = np.hypot(rows[:, None, 0] - known[None, :, 0], rows[:, None, 1] - known[None, :, 1])
            rows = rows[d.min(axis=1) > LINK_GATE]
        if not len(rows):
            return people
        return np.vstack((people, np.column_stack((rows, np.zeros((len(rows), 2))))))

    def _disagrees(self, z: PersonMeasurement) -> bool:
        """Whether the camera measurement ``z`` (map frame) is farther than ``DISAGREE`` from the
        target's fresh LiDAR track (and has been for less than ``VETO_FOR`` s)."""
        row = None if self.target_track is None else self.lidar_people.last(self.target_track)
        if row is None or not (math.isfinite(z.x) and math.isfinite(z.y)) \
                or abs(z.stamp - row[2]) > TRACK_FRESH:
            self._veto_t = math.inf
            return False
        q = self.lidar_people.predicted(self.target_track, z.stamp)  # type: ignore[arg-type]
        if q is None or math.hypot(z.x - q[0], z.y - q[1]) <= DISAGREE:
            self._veto_t = math.inf
            return False
        self._veto_t = min(self._veto_t, z.stamp)
        if z.stamp - self._veto_t > VETO_FOR:  # the camera insists: it is the track that is off
            self.target_track, self._veto_t = None, math.inf
            return False
        return True

    def _hand_over(self, inp: FollowerInput) -> None:
        """Keep the target's LiDAR track: linked (the track nearest the estimate within
        ``LINK_GATE``) whenever a camera measurement updates the estimate; once the camera has
        not measured the target for ``HANDOVER_AFTER`` s (they stepped out of its field of view
        at close range, or the detector misses them), each new scan position of that track is a
        measurement of the target, so the estimate follows the scan instead of extrapolating
        (``real`` h2-walk-past seed 0: the person turned away 1.8 m from the robot, the camera
        gave no measurement for 1 s and the estimate ran off the wrong way at 1.4 m/s). A
        person walking straight away is not in the scan's moving tracks, so the link may end;
        then the only moving track started since that the person could have reached from where
        the camera last measured them (``ADOPT_WITHIN``) is adopted: none if two are in reach
        (a track already there while the camera saw the target is someone else: random-24, a
        walker 2 m away was adopted otherwise) and that also lies where the target can be after
        turning or speeding up (``ADOPT_SLACK``: random-468, the target walked straight away
        unseen and a walker's new track 3 m behind their predicted place, but within the
        reach of the last camera fix, was adopted otherwise). A track where
        the camera saw another person (``OTHER_SEEN``) is that person for as long as it lives
        (:meth:`_tag_others`): never adopted nor fed (h3-crossing: a walker crossing in front
        of the target was adopted otherwise); nor is any track while someone the camera saw
        hides the target (:meth:`_hidden_by_other`), nor, while the map hides the estimate's
        predicted place from the robot, a track outside the estimator's motion gate of it
        (:meth:`_behind_the_map`). The estimator's jump rule still applies to these
        measurements, over scans spanning ``SCAN_JUMP_SPAN``; what a track fed is taken back
        when the camera shows someone else on it (``ROLLBACK_FOR``)."""
        f = self.tracker
        others = self.others.states(inp.time, OTHER_SEEN)[:, :2]
        self._tag_others(others)
        if inp.person is not None and f.last_seen is not None \
                and abs(f.last_seen - float(inp.person.stamp)) < 1e-9:
            self._camera_t = f.last_seen
            at, now = f.estimate(f.last_seen), f.estimate(inp.time)
            if at is not None and now is not None:
                self._camera_xy = np.array([at.x, at.y])
                self._camera_v = np.array([at.vx, at.vy])
                self.target_track = self._link(np.array([now.x, now.y]), inp.time, others)
                self._learn_offset(at)
            self._fed.clear()
            return
        since = inp.time - self._camera_t
        if since <= HANDOVER_AFTER or f.last_seen is None:
            return
        if self.target_track is not None and self.lidar_people.last(self.target_track) is None:
            self.target_track = None  # the track ended (a person walking straight away)

        def on_their_way(track_id: int) -> bool:  # within reach of the prediction
            row = self.lidar_people.last(track_id)
            if row is None:
                return False
            s = max(row[2] - self._camera_t, 0.0)
            pred = self._camera_xy + self._camera_v * s
            reach = LINK_GATE + (2.0 * float(np.hypot(*self._camera_v)) + ADOPT_SLACK) * s
            return float(np.hypot(row[0] - pred[0], row[1] - pred[1])) <= reach

        if self.target_track is None and since <= ADOPT_WITHIN \
                and not self._hidden_by_other(inp, others):
            behind = self._behind_the_map(inp)
            near = [i for i in self.lidar_people.moving_within(
                self._camera_xy, LINK_GATE + self.config.target.max_speed * since,
                born_after=self._camera_t) if i not in self._not_target and on_their_way(i)
                and (behind is None or behind(i))]
            self.target_track = near[0] if len(near) == 1 else None
        if self.target_track in self._not_target:
            self._take_back(self.target_track, inp.time)
            self.target_track = None  # the camera sees someone else there: not the target
        row = None if self.target_track is None else self.lidar_people.last(self.target_track)
        if row is not None and row[2] > f.last_seen:
            off = self._scan_offset if self._offset_track == self.target_track else (0.0, 0.0)
            self._fed = [e for e in self._fed if inp.time - e[0] <= ROLLBACK_FOR]  # bounded
            self._fed.append((inp.time, self.target_track, self.target.snapshot()))
            f.update(PersonMeasurement(row[0] + off[0], row[1] + off[1], row[2]),
                     SCAN_JUMP_SPAN)

    def _take_back(self, track_id: int | None, time: float) -> None:
        """Undo what track ``track_id`` fed into the estimate in the last ``ROLLBACK_FOR`` s
        (the camera has just shown it is someone else's)."""
        fed = [e for e in self._fed if e[1] == track_id and time - e[0] <= ROLLBACK_FOR]
        if fed:
            self.target.restore(fed[0][2])
        self._fed.clear()

    def _behind_the_map(self, inp: FollowerInput) -> Callable[[int], bool] | None:
        """When the estimate's predicted place is hidden from the robot by the map (a wall):
        a test that a LiDAR track lies within the estimator's motion gate of it; else None.
        The target walking on behind a wall is where the prediction says, out of the scan's
        sight; a new track in the open far from it is someone else (``real`` random-371: the
        target unseen behind a wall for 1.4 s, a walker's new track 1.9 m from the prediction,
        in reach of a full turn-back, was adopted otherwise)."""
        est, odom = self.tracker.estimate(inp.time), inp.odom
        if est is None or odom is None:
            return None
        grid = self.navigator.costmap.grid
        if bool(grid.line_of_sight(np.array([odom.x, odom.y]), np.array([est.x, est.y]))):
            return None
        gate = self.target.motion_gate(est.age)

        def near(track_id: int) -> bool:
            row = self.lidar_people.last(track_id)
            return row is not None and math.hypot(row[0] - est.x, row[1] - est.y) <= gate
        return near

    def _hidden_by_other(self, inp: FollowerInput, others: np.ndarray) -> bool:
        """Whether someone the camera saw (``others`` (K, 2), m, seen within ``OTHER_SEEN`` s)
        stands between the robot and the target's estimate, across the line of sight within
        the sum of their projected half widths (``BODY_HALF_WIDTH`` each): then the camera's
        silence is explained, the target is behind them, and no LiDAR track elsewhere is
        adopted as the target (``real`` random-477, omni-rl: the target walked on behind a
        walker in the camera's view, and a track 1.4 m away outside the view, of another
        walker, was adopted otherwise)."""
        est = self.tracker.estimate(inp.time)
        odom = inp.odom
        if est is None or odom is None or not len(others):
            return False
        r = np.array([odom.x, odom.y])
        u = np.array([est.x, est.y]) - r
        rt = float(np.hypot(*u))
        if rt < 1e-6:
            return False
        u /= rt
        rel = others - r
        along = rel @ u
        across = np.abs(rel[:, 0] * u[1] - rel[:, 1] * u[0])
        reach = BODY_HALF_WIDTH * (1.0 + along / rt)
        return bool(((along > 0.0) & (along < rt) & (across < reach)).any())

    def _link(self, xy: np.ndarray, time: float, others: np.ndarray) -> int | None:
        """The LiDAR track of the target the camera has just measured at ``xy`` (m, its
        estimate now): the track nearest it within ``LINK_GATE``, unless someone the camera saw
        (``others`` (K, 2), m) is nearer that track than the target: it is theirs, seen in the
        same frame. Linked, the track is the target's, whatever it was tagged before."""
        track = self.lidar_people.nearest(xy, time, LINK_GATE)
        if track is None:
            return None
        row = self.lidar_people.last(track)
        if row is not None and len(others):
            d_other = float(np.hypot(others[:, 0] - row[0], others[:, 1] - row[1]).min())
            if d_other < math.hypot(xy[0] - row[0], xy[1] - row[1]):
                return None
        self._not_target.discard(track)
        return track

    def _tag_others(self, others: np.ndarray) -> None:
        """Remember the LiDAR tracks within ``LINK_GATE`` of a person the camera saw
        (``others`` (K, 2), m, map frame, seen within ``OTHER_SEEN`` s) as someone else for as
        long as the track lives (until the camera measures the target on it).

        The scan's track carries that identity on after the camera's view of them has gone
        stale: ``real`` random-80, omni-rl: a walker coming at the robot hid the target from
        the camera, which saw the walker until 0.5 s before the hand-over; the walker's track,
        no longer near anyone the camera saw recently, was adopted as the target (a switch).
        Every track is tagged, moved or not: tagging only the moved ones let a walker's track
        that had not yet moved be linked to the target (``real`` random-98: 0.5 m from the
        target, linked when the camera measured the target, it fed the estimate once the
        camera lost them: a switch)."""
        for xy in others:
            self._not_target.update(self.lidar_people.tracks_within(xy, LINK_GATE))
        if len(self._not_target) > 64:  # forget the dropped tracks' ids
            self._not_target &= self.lidar_people.track_ids()

    def _learn_offset(self, at: TargetEstimate) -> None:
        """Follow ``OFFSET_GAIN``'s camera - scan offset of the linked track with the estimate
        ``at`` the camera's latest measurement."""
        if self.target_track != self._offset_track:  # a new link: a new offset
            self._offset_track, self._offset_n, self._offset_t = self.target_track, 0, -math.inf
            self._scan_offset = np.zeros(2)
        row = None if self.target_track is None else self.lidar_people.last(self.target_track)
        if row is None or row[2] <= self._offset_t or abs(row[2] - self.tracker.last_seen) \
                > TRACK_FRESH:
            return
        dt = row[2] - float(self.tracker.last_seen)  # the estimate moved to the scan's stamp
        sample = np.array([at.x + at.vx * dt - row[0], at.y + at.vy * dt - row[1]])
        self._offset_n += 1
        self._offset_t = row[2]
        gain = max(OFFSET_GAIN, 1.0 / self._offset_n)
        off = self._scan_offset + gain * (sample - self._scan_offset)
        n = float(np.hypot(*off))
        self._scan_offset = off if n <= LINK_GATE else off * (LINK_GATE / n)

    def _candidate(self, inp: FollowerInput) -> np.ndarray | None:
        """While the person is lost: the nearest moving LiDAR track within ``LOOK_WITHIN`` m
        that is not where the camera sees someone else (``OTHER_SEEN``, ``LINK_GATE``), as
        ``[x, y]`` (m, map frame), or None. The camera turns to it, so that the person walking
        past a searching robot is seen again (``real`` random-2, omni-rl: the target came back
        past the robot, given way to in the scan, while the camera kept looking at where they
        had been; lost for good)."""
        rows = self.lidar_people.states(inp.time)
        if not len(rows):
            return None
        odom: Odometry = inp.odom  # type: ignore[assignment]
        d = np.hypot(rows[:, 0] - odom.x, rows[:, 1] - odom.y)
        keep = d <= LOOK_WITHIN
        others = self.others.states(inp.time, OTHER_SEEN)[:, :2]
        if len(others):
            gap = np.hypot(rows[:, None, 0] - others[None, :, 0],
                           rows[:, None, 1] - others[None, :, 1]).min(axis=1)
            keep &= gap > LINK_GATE
        if not keep.any():
            return None
        i = int(np.flatnonzero(keep)[np.argmin(d[keep])])
        return rows[i, :2].copy()

    def _rotate(self, why: str, est: TargetEstimate | None, inp: FollowerInput,
                people: np.ndarray, nav: NavOutput | None = None,
                turn: bool = True) -> FollowerOutput:
        """Stand and turn toward the side where the person was last seen, or toward a moving
        LiDAR track that may be the person (:meth:`_candidate`); if someone (seen by the camera
        or in the scan) would come closer than ``min_distance``, back away or step aside while
        turning (the navigator's retreat). ``turn=False``: stand without turning (the first
        ``detection_timeout`` s of a run before the person is seen: the robot starts facing
        them, and the first confirmed detection takes a while: 0.57 s in ``real`` random-68,
        SORT's confirmation, misses and latency; turning away at 0.8 rad/s from the start,
        that robot had the person at the edge of the image by then, locked onto a bystander
        3.4 m away and followed the wrong person for the whole run)."""
        w_max = self.config.follow.search_omega if turn else 0.0
        omega = self._last_side * w_max
        odom: Odometry = inp.odom  # type: ignore[assignment]
        look = self._candidate(inp) if est is not None else None
        if look is not None:
            err = bearing_error((odom.x, odom.y, odom.theta), (look[0], look[1]))
            omega = min(max(self.config.navigation.rotate_gain * err, -w_max), w_max)
        xy = np.array([odom.x, odom.y])
        if len(people) and threatened(xy, people, self.config.follow.min_distance,
                                      self.config.dwa.sim_time):
            nav = self.navigator.compute(inp.time, odom, inp.scan, xy, omega=omega,  # type: ignore[arg-type]
                                         person=people, target_rows=0)
            if nav.status == "retreat":
                cmd = self.navigator.retreat_limits.clamp(nav.command)
                self._last = cmd
                return FollowerOutput(cmd, "search", f"{why} (giving way)", est, nav)
        cmd = self.limits.clamp(Command(0.0, 0.0, omega))
        self._last = cmd
        return FollowerOutput(cmd, "search", why, est, nav)
