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
   10). A person walking into a standing robot is a collision too. The clearance is looked up
   per cell, so "contact" is resolved to about half a cell (0.025 m at 0.05 m/cell); after a
   collision the robot restarts from rest and may creep that much closer;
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
finished its route and the robot has been nearly still (``|(vx, vy)| < 0.05`` m/s) for 2 s.

Random draws, in order per step: ``beams`` standard normals (LiDAR), then, only while visible,
``ideal``: 2 normals; ``keypoints``: 34 normals (pixel noise) and 17 uniforms (drop-outs), then
one normal per depth pixel the pipeline reads (the window around C, at most 25 per person it
locates). All come from the Generator passed in, so the same seed gives bitwise identical logs.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from rldwa.config import Config
from rldwa.geometry import Pose2D
from rldwa.perception.pipeline import PersonLocalizer
from rldwa.sim.camera import Camera
from rldwa.sim.kinematics import make_kinematics
from rldwa.sim.lidar import Lidar, grid_arrays
from rldwa.sim.pedestrians import make_walker
from rldwa.sim.people import People
from rldwa.sim.person import PersonState, WalkingPerson
from rldwa.types import Command, LaserScan, Odometry, PersonMeasurement
from rldwa.world.scenario import Scenario

#: Below this planar speed (m/s) the robot counts as still for the end-of-run test.
STILL_SPEED = 0.05
#: How long (s) the robot must be still after the person finished for the run to end.
SETTLE_TIME = 2.0


class Observation(NamedTuple):
    """What the world reports after a reset or a step.

    Attributes
    ----------
    time : float
        Simulation time, s.
    odom : Odometry
        True robot pose (m, rad) and body velocity (m/s, rad/s).
    scan : LaserScan
        The LiDAR scan.
    person_visible : bool
        Whether the person is in the camera's view (FOV, range, line of sight).
    person : PersonMeasurement or None
        The perception's measurement (see the module docstring), else ``None``.
    collided : bool
        Whether this step collided (see the module docstring).
    others : tuple of PersonMeasurement
        The other people the ``keypoints`` perception located this step (empty without
        others in the scenario).
    """

    time: float
    odom: Odometry
    scan: LaserScan
    person_visible: bool
    person: PersonMeasurement | None
    collided: bool
    others: tuple[PersonMeasurement, ...] = ()


_LOG_COLUMNS = 15  # t, robot x y th, vel vx vy w, person x y heading, cmd vx vy w, visible, coll


class SimLog:
    """Ground truth, one record per step (the reset state is the first record).

    Records are appended as tuples (cheap); :meth:`to_arrays` builds the arrays.
    """

    def __init__(self) -> None:
        self._rows: list[tuple[float, ...]] = []
        #: Positions (K, 2) of the other walkers per record (empty without others).
        self.others: list[np.ndarray] = []

    def __len__(self) -> int:
        return len(self._rows)

    def append(
        self,
        t: float,
        pose: Pose2D,
        vel: Command,
        person: PersonState,
        cmd: Command,
        visible: bool,
        collided: bool | int,
    ) -> None:
        """Add one record (times s, poses m/rad, velocities m/s and rad/s).

        ``collided``: a bool, or the contact code (1 map, 2 person, 3 both).
        """
        self._rows.append(
            (t, pose[0], pose[1], pose[2], vel[0], vel[1], vel[2], person[0], person[1],
             person[2], cmd[0], cmd[1], cmd[2], float(visible), float(collided))
        )

    def clear(self) -> None:
        """Drop every record."""
        self._rows.clear()
        self.others.clear()

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The log as arrays (N records).

        Returns
        -------
        dict
            ``t`` (N,) s; ``robot`` (N, 3) x, y, theta; ``robot_vel`` (N, 3) body vx, vy, omega;
            ``person`` (N, 2) x, y; ``person_heading`` (N,) rad; ``command`` (N, 3) the command
            received at that step (zeros for the reset record); ``visible`` (N,) bool;
            ``collision`` (N,) bool; ``wall_collision``, ``person_contact`` (N,) bool: which
            body the robot disc overlapped (a person: the target or another walker); with other
            walkers ``others`` (N, K, 2) their positions, m.
        """
        a = np.array(self._rows, dtype=float).reshape(-1, _LOG_COLUMNS)
        extra = {"others": np.array(self.others, dtype=float)} if self.others else {}
        return {**extra,
            "t": a[:, 0].copy(),
            "robot": a[:, 1:4].copy(),
            "robot_vel": a[:, 4:7].copy(),
            "person": a[:, 7:9].copy(),
            "person_heading": a[:, 9].copy(),
            "command": a[:, 10:13].copy(),
            "visible": a[:, 13] > 0.5,
            "collision": a[:, 14] > 0.5,
            "wall_collision": (a[:, 14].astype(int) & 1) > 0,
            "person_contact": (a[:, 14].astype(int) & 6) > 0,
        }

    def save_npz(self, path: str | Path) -> Path:
        """Write :meth:`to_arrays` to an uncompressed ``.npz`` file; return its path."""
        path = Path(path)
        np.savez(path, **self.to_arrays())
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")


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
        self.localizer: PersonLocalizer | None = None
        if self.config.sim.perception == "keypoints":
            self.localizer = PersonLocalizer(self.config.camera)
        self.person = WalkingPerson(scenario.person, self.config.person.radius)
        self.grid = scenario.grid
        pc = self.config.person
        self.people = People(
            make_walker(scenario.person, pc.radius, pc.behaviour, scenario.grid),
            [make_walker(o, pc.radius, pc.behaviour, scenario.grid) for o in scenario.others],
            self.config.robot.radius,
        )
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
        """Duration reached, or the person finished and the robot has settled for 2 s."""
        return (
            self._time >= self.scenario.duration - 1e-9
            or self._still_time >= SETTLE_TIME - 1e-9
        )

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
        blocked, edt = grid_arrays(g)
        res = g.resolution
        col = math.floor((x - g.origin[0]) / res)
        row = math.floor((y - g.origin[1]) / res)
        h, w = blocked.shape
        if not (0 <= row < h and 0 <= col < w):
            return 0.0 if g.unknown_is_obstacle else math.inf
        if blocked[row, col]:
            return 0.0
        return max(float(edt[row, col]) * res - 0.5 * res, 0.0)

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
        self._person = self.people.reset(self._rng)
        self.log.clear()
        if self.localizer is not None:
            self.localizer.reset()
        self._obs = self._sense(Command(0.0, 0.0, 0.0), False)
        return self._obs

    def step(self, cmd: Command) -> Observation:
        """Advance ``config.sim.dt`` seconds under ``cmd`` (body twist, m/s and rad/s)."""
        dt = self._dt
        pose, vel = self.kinematics.step(self._pose, cmd, self._vel, dt)
        self._k += 1
        self._time = self._k * dt
        self._person = person = self.people.advance(self._time, dt, self._pose)
        code = self.contact_code(pose, person) | self.people.contact_code(pose)
        collided = code > 0
        if collided:
            self._collisions += 1
            vel = Command(0.0, 0.0, 0.0)
        else:
            self._pose = pose
        self._vel = vel
        if person[5] and math.hypot(vel[0], vel[1]) < STILL_SPEED:
            self._still_time += dt
        else:
            self._still_time = 0.0
        self._obs = self._sense(cmd, code)
        return self._obs

    def _sense(self, cmd: Command, collided: bool | int) -> Observation:
        t = self._time
        pose = self._pose
        vel = self._vel
        person = self._person
        scan = self.lidar.scan(self.grid, pose, self._rng, self.people.discs(), t)
        visible = self.camera.sees(self.grid, pose, (person[0], person[1]))
        if visible and self.people.others:
            visible = not self.people.occluded(pose, 0)
        meas = None
        if self.localizer is not None and self.people.others:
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
        odom = Odometry(pose[0], pose[1], pose[2], vel[0], vel[1], vel[2], t)
        others = tuple(self.localizer.others) if self.localizer is not None and \
            self.people.others else ()
        return Observation(t, odom, scan, visible, meas, bool(collided), others)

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
