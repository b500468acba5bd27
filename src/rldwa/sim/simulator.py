"""The world step: robot kinematics, the walking person, LiDAR, camera and collisions.

One :meth:`Simulator.step` advances the world by ``config.sim.dt`` (0.05 s, 20 Hz):

1. the command is limited (velocity, then acceleration) and integrated exactly
   (:mod:`rldwa.sim.kinematics`), giving a candidate pose;
2. the person moves to its position at the new time (:mod:`rldwa.sim.person`);
3. **collisions**: the candidate robot disc (``robot.radius``) collides with the map when the
   grid clearance at its centre (:meth:`~rldwa.world.grid.OccupancyGrid.clearance`, the distance
   to the nearest obstacle cell edge) is below the radius, and with the person when the centres
   are closer than ``robot.radius + person.radius``. On a collision the robot does **not** enter
   the obstacle: it keeps its previous pose, its velocity becomes zero, and the step is counted
   (``collisions`` is the number of colliding steps, so pushing into a wall for 10 steps counts
   10). A person walking into a standing robot is a collision too; a robot that overlaps only
   people may still move if the move brings it no closer to any of them (it backs out of a
   contact a person walked into instead of being held in it until they have passed). The
   clearance is looked up per cell, so "contact" is resolved to about half a cell (0.025 m at
   0.05 m/cell); after a collision the robot restarts from rest and may creep that much closer;
4. the sensors read the new state: the LiDAR scan (walls, furniture and the person as a disc),
   the camera's "in view" flag, and the person measurement, by ``config.sim.perception``:

   - ``ideal``: true person position plus ``N(0, ideal_noise^2)`` per axis while in view, else
     ``None``;
   - ``keypoints``: while in view, the person's synthetic keypoints and depth
     (:meth:`~rldwa.sim.camera.Camera.synthetic_keypoints`,
     :meth:`~rldwa.sim.camera.Camera.depth_lookup`) go through the real
     :class:`~rldwa.perception.pipeline.PersonLocalizer`; out of view it gets an empty frame
     (SORT ages its tracks). The measurement is its output (``None`` when it has none).

The run is :attr:`~Simulator.done` when ``time >= scenario.duration``, or when the person has
finished its route and the robot has been nearly still (``|(vx, vy)| < 0.05`` m/s) for 2 s
(``navigation.still_speed`` and ``navigation.settle_time``). With gait effects the duration is
counted in the person's own route time (:meth:`~rldwa.sim.gait.GaitPerson.warp`), at most
``GAIT_EXTRA`` s beyond it: a scenario's duration is its walk plus a margin, and unscripted
stops and slow stretches must not eat the margin (``real`` random-48 and -61: the person was
still walking 1-2 m short of the route's end when the run stopped, and "ended within 1.5 m"
measured the following lag).

Random draws, in order per step: ``beams`` standard normals (LiDAR), then, only while visible,
``ideal``: 2 normals; ``keypoints``: 34 normals (pixel noise) and 17 uniforms (drop-outs), then
one normal per depth pixel the pipeline reads (the window around C, at most 25 per person it
locates). All come from the Generator passed in, so the same seed gives bitwise identical logs.

**Sensing and actuation effects** (the ``real`` profile, :mod:`rldwa.profiles`; each is off at
its ``ideal`` value and then draws nothing, so ``ideal`` runs are bitwise those above):

- the base lags and slips (:mod:`rldwa.sim.kinematics`); the odometry drifts
  (:class:`~rldwa.sim.timing.DriftingOdometry`) and a map localiser corrects it in steps
  (:class:`~rldwa.sim.timing.MapLocalization`, its own stream spawned from the effects' seed:
  ``Observation.odom`` is the localised pose, ``Observation.local_odom`` the odometry's); the
  person sways, varies its speed and stops (:class:`~rldwa.sim.gait.GaitPerson`);
- the LiDAR scans at ``lidar.rate_hz`` (a scan at the first step at or after each scan time,
  held until the next) with extra range noise ``noise_frac * r``;
- **timed perception** (any of ``perception.rate_hz``, ``latency_s``, ``miss_prob``,
  ``false_prob`` or ``robot.odom_drift`` set): frames are captured at ``k / rate_hz``, between
  steps too (robot pose on the step's constant-twist arc, person at the capture time); a
  two-state Markov chain (:class:`~rldwa.sim.timing.MissChain`) blanks whole frames; the
  perception of the frame (``ideal`` or ``keypoints``, the pipeline fed the odometry pose at
  the capture) gives the person **in the robot frame at the capture stamp**
  (``PersonMeasurement.frame == "base"``); with probability ``false_prob`` that is replaced by
  a false detection at a random place in the camera's view; it reaches the follower
  ``latency_s`` after the capture (the newest one released by the step is the observation).
  The follower places it with its pose at the stamp (``perception.sync``).

The effects draw from a second generator seeded at each reset by one draw from the main one
(only when an effect is on), so seeded runs stay bitwise reproducible.
"""

from __future__ import annotations

import math

import numpy as np

from rldwa.config import Config
from rldwa.geometry import Pose2D
from rldwa.perception.pipeline import PersonLocalizer
from rldwa.sim.camera import Camera
from rldwa.sim.gait import GaitPerson, has_gait
from rldwa.sim.kinematics import integrate_twist_scalar, make_kinematics
from rldwa.sim.lidar import Lidar
from rldwa.sim.pedestrians import ScriptedWalker, make_walker
from rldwa.sim.people import People, localizer_options
from rldwa.sim.person import PersonState, WalkingPerson
from rldwa.sim.records import Observation, SimLog
from rldwa.sim.timing import DelayLine, DriftingOdometry, FrameClock, MapLocalization, MissChain
from rldwa.types import Command, LaserScan, Odometry, PersonMeasurement
from rldwa.world.scenario import Scenario

#: Under gait effects a run may last this much longer than ``scenario.duration``, s.
GAIT_EXTRA = 30.0


class Simulator:
    """A 2D person-following world stepped at the control rate.

    Parameters
    ----------
    scenario : Scenario
        Map, robot start, person route and duration.
    config : Config, optional
        All parameters (defaults: DESIGN.md section 3).
    drive : {"omni", "diff"}
        Kinematic model of the robot base.
    rng : numpy.random.Generator, optional
        Source of every random draw (default: a fresh unseeded generator).

    Examples
    --------
    >>> sim = Simulator(scenario, rng=np.random.default_rng(0))   # doctest: +SKIP
    >>> obs = sim.reset()                                         # doctest: +SKIP
    >>> while not sim.done:                                       # doctest: +SKIP
    ...     obs = sim.step(Command(0.3, 0.0, 0.0))
    """

    def __init__(
        self,
        scenario: Scenario,
        config: Config | None = None,
        drive: str = "omni",
        rng: np.random.Generator | None = None,
    ) -> None:
        self.scenario = scenario
        self.config = config if config is not None else Config()
        self.drive = drive
        self.kinematics = make_kinematics(drive, self.config.robot)  # type: ignore[arg-type]
        self.lidar = Lidar(self.config.lidar)
        self.camera = Camera(self.config.camera)
        cfg = self.config
        pc, rc, lc, cc = cfg.perception, cfg.robot, cfg.lidar, cfg.camera
        self._timed = (pc.rate_hz > 0 or pc.latency_s > 0 or pc.miss_prob > 0
                       or pc.false_prob > 0 or rc.odom_drift > 0 or rc.loc_update_dist > 0)
        self._depth_fx = cc.depth_frame_corr > 0 or cc.depth_hole_prob > 0
        self._effects = (self._timed or lc.rate_hz > 0 or lc.noise_frac > 0
                         or has_gait(cfg.person) or self._depth_fx)
        self.localizer: PersonLocalizer | None = None
        if cfg.sim.perception == "keypoints":
            self.localizer = PersonLocalizer(cc, tracking=cfg.tracking,
                                             output_frame="base" if self._timed else "map",
                                             report_others=bool(scenario.others),
                                             **localizer_options())
        self.person = WalkingPerson(scenario.person, cfg.person.radius)
        pe = cfg.person
        self.people = People(
            make_walker(scenario.person, pe.radius, pe.behaviour, scenario.grid),
            [make_walker(o, pe.radius, pe.others_behaviour, scenario.grid)
             for o in scenario.others],
            rc.radius,
        )
        #: The target's closed-form walk (scripted person; with the gait effects at reset), or
        #: None for a yielding person (a capture between steps then interpolates).
        self.walker: WalkingPerson | GaitPerson | None = (
            self.person if isinstance(self.people.walkers[0], ScriptedWalker) else None)
        frame_rate = pc.rate_hz if pc.rate_hz > 0 else 1.0 / cfg.sim.dt
        self.frames = FrameClock(pc.rate_hz)
        self.misses = MissChain(pc.miss_prob, pc.miss_burst_s * frame_rate)
        self.delay = DelayLine(pc.latency_s)
        self.odometry = DriftingOdometry(rc.odom_drift)
        self.localization = MapLocalization(rc.loc_update_dist, rc.loc_update_angle,
                                            rc.loc_sigma_xy, rc.loc_sigma_theta,
                                            rc.loc_corr_dist)
        self.lidar_clock = FrameClock(lc.rate_hz)
        self._fx: np.random.Generator | None = None
        self._scan: LaserScan | None = None
        self.grid = scenario.grid
        self._rng = rng if rng is not None else np.random.default_rng()
        self._dt = float(self.config.sim.dt)
        self._r_robot = float(self.config.robot.radius)
        self._r_contact = self._r_robot + float(self.config.person.radius)
        self.log = SimLog()
        self.reset()

    # ------------------------------------------------------------------ state
    @property
    def time(self) -> float:
        """Simulation time, s."""
        return self._time

    @property
    def robot_pose(self) -> Pose2D:
        """True robot pose, m and rad."""
        return self._pose

    @property
    def robot_velocity(self) -> Command:
        """Executed body twist, m/s and rad/s."""
        return self._vel

    @property
    def person_state(self) -> PersonState:
        """The person now."""
        return self._person

    @property
    def collisions(self) -> int:
        """Number of steps in collision since the reset."""
        return self._collisions

    @property
    def steps(self) -> int:
        """Number of steps since the reset."""
        return self._k

    @property
    def done(self) -> bool:
        """Duration reached (in the person's route time under gait effects, module docstring),
        or the person finished and the robot has settled for 2 s."""
        limit = self.scenario.duration - 1e-9
        if isinstance(self.walker, GaitPerson):
            over = self.walker.warp(self._time)[0] >= limit or \
                self._time >= limit + GAIT_EXTRA
        else:
            over = self._time >= limit
        return over or self._still_time >= self.config.navigation.settle_time - 1e-9

    @property
    def observation(self) -> Observation:
        """The last observation."""
        return self._obs

    # ------------------------------------------------------------------ geometry
    def clearance(self, x: float, y: float) -> float:
        """Scalar :meth:`~rldwa.world.grid.OccupancyGrid.clearance` at ``(x, y)``, m.

        The same definition (distance field at the point's cell minus half a cell; 0 in an
        obstacle; outside the map 0 or inf) without the array machinery (~1 us instead of ~25).
        """
        g = self.grid
        blocked = g.obstacle_mask
        edt = g.distance_field()  # m
        res = g.resolution
        col = math.floor((x - g.origin[0]) / res)
        row = math.floor((y - g.origin[1]) / res)
        h, w = blocked.shape
        if not (0 <= row < h and 0 <= col < w):
            return 0.0 if g.unknown_is_obstacle else math.inf
        if blocked[row, col]:
            return 0.0
        return max(float(edt[row, col]) - 0.5 * res, 0.0)

    def in_collision(self, pose: Pose2D, person: PersonState | None = None) -> bool:
        """Whether the robot disc at ``pose`` overlaps the map or the person disc."""
        return self.contact_code(pose, person) > 0

    def contact_code(self, pose: Pose2D, person: PersonState | None = None) -> int:
        """What the robot disc at ``pose`` overlaps: 0 nothing, +1 the map, +2 the person
        (+4 another walker: :meth:`People.contact_code <rldwa.sim.people.People.contact_code>`)."""
        code = 1 if self.clearance(pose[0], pose[1]) < self._r_robot else 0
        p = self._person if person is None else person
        if math.hypot(pose[0] - p[0], pose[1] - p[1]) < self._r_contact:
            code += 2
        return code

    def _separating(self, prev: Pose2D, pose: Pose2D) -> bool:
        """Whether moving the robot disc from ``prev`` to ``pose`` brings it no closer to any
        walker it overlaps at ``pose`` (the walkers at the new time): a robot a person walked
        into may still move away from them."""
        discs = self.people.discs()
        d_new = np.hypot(discs[:, 0] - pose[0], discs[:, 1] - pose[1])
        d_old = np.hypot(discs[:, 0] - prev[0], discs[:, 1] - prev[1])
        touching = d_new < discs[:, 2] + self._r_robot
        return bool(np.all(d_new[touching] >= d_old[touching]))

    # ------------------------------------------------------------------ stepping
    def reset(
        self, rng: np.random.Generator | None = None, robot_start: Pose2D | None = None
    ) -> Observation:
        """Restart the run at time 0.

        Parameters
        ----------
        rng : numpy.random.Generator, optional
            Replace the generator (e.g. a freshly seeded one); otherwise keep drawing from the
            current one.
        robot_start : Pose2D, optional
            Start pose (m, rad); default ``scenario.robot_start``.

        Returns
        -------
        Observation
            The reset state (``collided`` is False; it is also the first log record).
        """
        if rng is not None:
            self._rng = rng
        start = self.scenario.robot_start if robot_start is None else robot_start
        self._pose = Pose2D(float(start[0]), float(start[1]), float(start[2]))
        self._vel = Command(0.0, 0.0, 0.0)
        self._k = 0
        self._time = 0.0
        self._collisions = 0
        self._still_time = 0.0
        if self._effects:
            self._fx = np.random.default_rng(int(self._rng.integers(0, 2**63)))
            if has_gait(self.config.person) and self.walker is not None:
                # (beyond this horizon the warp goes on at f = 1: the draws stay those of before)
                self.walker = GaitPerson(self.person, self.config.person, self._fx,
                                         self.scenario.duration + 10.0)
                self.people.walkers[0] = ScriptedWalker.of(self.walker)
            self.misses.reset(self._fx)
            self.odometry.reset(self._pose, self._fx)
            # its own stream (spawned, not drawn from the effects' one: their draws stay as
            # without a localiser)
            seq = self._fx.bit_generator.seed_seq.spawn(1)[0]  # type: ignore[attr-defined]
            self.localization.reset(self.odometry.pose, self._pose, np.random.default_rng(seq))
        self.frames.reset()
        self.lidar_clock.reset()
        self.delay.reset()
        self._scan = None
        self._person = self._person_prev = self.people.reset(self._rng)
        self.log.clear()
        if self.localizer is not None:
            self.localizer.reset()
        self._obs = self._sense(Command(0.0, 0.0, 0.0), False, None)
        return self._obs

    def step(self, cmd: Command) -> Observation:
        """Advance ``config.sim.dt`` seconds under ``cmd`` (body twist, m/s and rad/s)."""
        dt = self._dt
        prev = self._pose
        pose, vel = self.kinematics.step(self._pose, cmd, self._vel, dt)
        self._k += 1
        self._time = self._k * dt
        self._person_prev = self._person
        self._person = person = self.people.advance(self._time, dt, self._pose)
        code = self.contact_code(pose, person) | self.people.contact_code(pose)
        collided = code > 0
        if collided:
            self._collisions += 1
        if collided and (code & 1 or not self._separating(prev, pose)):
            vel = Command(0.0, 0.0, 0.0)
        else:
            self._pose = pose
        self._vel = vel
        if person[5] and math.hypot(vel[0], vel[1]) < self.config.navigation.still_speed:
            self._still_time += dt
        else:
            self._still_time = 0.0
        self._obs = self._sense(cmd, code, prev)
        return self._obs

    def _sense(self, cmd: Command, collided: bool | int, prev: Pose2D | None) -> Observation:
        t = self._time
        t_prev = t - self._dt if prev is not None else -1.0
        pose = self._pose
        vel = self._vel
        person = self._person
        if self.lidar_clock.rate_hz <= 0 or self.lidar_clock.due(t_prev, t) or self._scan is None:
            scan = self.lidar.scan(self.grid, pose, self._rng, self.people.discs(), t)
            if self.config.lidar.noise_frac > 0 and self._fx is not None:
                scan = self._range_noise(scan)
            self._scan = scan
        scan = self._scan
        visible = self.camera.sees(self.grid, pose, (person[0], person[1]))
        if visible and self.people.others:
            visible = not self.people.occluded(pose, 0)
        meas = None
        if self._timed:
            meas = self._timed_measurement(prev, t_prev, visible)
        elif self.localizer is not None and self.people.others:
            meas = self.people.perceive(self.camera, self.localizer, self.grid, pose, t,
                                        self._rng, visible)
        elif self.localizer is not None:
            meas = self._keypoints_measurement(visible)
        elif visible:
            sigma = self.config.sim.ideal_noise
            n = self._rng.standard_normal(2)
            meas = PersonMeasurement(
                person[0] + sigma * float(n[0]), person[1] + sigma * float(n[1]), t, 0
            )
        self.log.append(t, pose, vel, person, cmd, visible, collided)
        if self.people.others:
            self.log.others.append(self.people.positions()[1:])
        o = pose
        if self.odometry.drift > 0:
            o = self.odometry.advance(prev, pose) if prev is not None else self.odometry.pose
        local = None
        if self.localization.active:
            local = Odometry(o[0], o[1], o[2], vel[0], vel[1], vel[2], t)
            o = self.localization.step(o, pose)
        odom = Odometry(o[0], o[1], o[2], vel[0], vel[1], vel[2], t)
        others = tuple(self.localizer.others) if self.localizer is not None and \
            self.people.others else ()
        return Observation(t, odom, scan, visible, meas, bool(collided), others, local)

    def _range_noise(self, scan: LaserScan) -> LaserScan:
        """Add ``N(0, (noise_frac r)^2)`` to every finite range (REP 117 limits re-applied)."""
        assert self._fx is not None
        cfg = self.config.lidar
        r = np.array(scan.ranges, dtype=float)
        fin = np.isfinite(r)
        r[fin] += cfg.noise_frac * r[fin] * self._fx.standard_normal(int(fin.sum()))
        r[fin & (r > cfg.range_max)] = math.inf
        r[fin & (r < cfg.range_min)] = -math.inf
        return scan._replace(ranges=r)

    def _timed_measurement(self, prev: Pose2D | None, t_prev: float, visible: bool
                           ) -> PersonMeasurement | None:
        """Capture the frames due since the last step; release what the latency lets through."""
        assert self._fx is not None
        fx = self._fx
        pc = self.config.perception
        t = self._time
        twist = self.kinematics.body_twist(self._vel)
        for tc in self.frames.due(t_prev, t):
            if prev is None or tc >= t - 1e-9 or self._pose == prev:
                pose_c, person_c, vis_c = self._pose, self._person, visible
            else:
                a = tc - t_prev
                pose_c = Pose2D(*integrate_twist_scalar(prev[0], prev[1], prev[2], twist[0],
                                                        twist[1], twist[2], a))
                person_c = self._person_at(tc, t_prev)
                vis_c = self.camera.sees(self.grid, pose_c, (person_c[0], person_c[1]))
                if vis_c and self.people.others:  # hidden behind another walker (as `visible`)
                    vis_c = not self.people.occluded(pose_c, 0, person_c)
            odom_c = pose_c
            if self.odometry.drift > 0 and prev is not None:
                odom_c = self.odometry.at(prev, pose_c)
            if self.localization.active:
                odom_c = self.localization.apply(odom_c)
            missed = self.misses.step(fx)
            seen = vis_c and not missed
            m = self._frame(pose_c, odom_c, person_c, seen, tc)
            if pc.false_prob > 0 and fx.random() < pc.false_prob:
                half = 0.5 * self.config.camera.hfov
                r, b = fx.uniform(0.5, 5.0), fx.uniform(-half, half)
                m = PersonMeasurement(r * math.cos(b), r * math.sin(b), tc, -1, "base")
            if m is not None:
                self.delay.push(tc, m)
        ready = self.delay.pop_ready(t)
        return ready[-1] if ready else None

    def _person_at(self, tc: float, t_prev: float) -> PersonState:
        """The target at a capture time ``tc`` in ``(t_prev, t]``: its closed-form walk, or
        (yielding person) the straight line between its states at ``t_prev`` and ``t``."""
        if self.walker is not None:
            return self.walker.state(tc)
        a, b = self._person_prev, self._person
        u = min(max((tc - t_prev) / self._dt, 0.0), 1.0)
        return b._replace(x=a.x + u * (b.x - a.x), y=a.y + u * (b.y - a.y))

    def _frame(self, pose: Pose2D, odom: Pose2D, person: PersonState, seen: bool, tc: float
               ) -> PersonMeasurement | None:
        """The perception of one frame captured at ``tc``: the person in the robot frame."""
        if self.localizer is not None and self.people.others:
            return self.people.perceive(self.camera, self.localizer, self.grid, pose, tc,
                                        self._rng, seen, target=person, odom=odom,
                                        effects_rng=self._fx if self._depth_fx else None)
        if self.localizer is not None:
            if not seen:
                return self.localizer.update([], None, odom, tc)
            kp = self.camera.synthetic_keypoints(self.grid, pose, person, self._rng)
            depth = self.camera.depth_lookup(self.grid, pose, np.array([person[:3]]), self._rng,
                                             self._fx if self._depth_fx else None)
            return self.localizer.update([kp], depth, odom, tc)
        if not seen:
            return None
        sigma = self.config.sim.ideal_noise
        n = self._rng.standard_normal(2)
        dx, dy = person[0] - pose[0], person[1] - pose[1]
        c, s = math.cos(pose[2]), math.sin(pose[2])
        return PersonMeasurement(c * dx + s * dy + sigma * float(n[0]),
                                 -s * dx + c * dy + sigma * float(n[1]), tc, 0, "base")

    def _keypoints_measurement(self, visible: bool) -> PersonMeasurement | None:
        """The ``keypoints`` perception: synthetic frame -> :class:`PersonLocalizer`."""
        assert self.localizer is not None
        pose, person, t = self._pose, self._person, self._time
        if not visible:
            return self.localizer.update([], None, pose, t)
        kp = self.camera.synthetic_keypoints(self.grid, pose, person, self._rng)
        depth = self.camera.depth_lookup(self.grid, pose, np.array([person[:3]]), self._rng)
        return self.localizer.update([kp], depth, pose, t)


__all__ = ["Observation", "SimLog", "Simulator"]
