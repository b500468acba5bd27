"""The closed loop of the yaw task without Gymnasium: simulator + navigator + an external omega.

:class:`YawTask` steps the simulator with the navigator's ``(vx, vy)`` and the omega it is given
and reports :class:`TaskState` (ground truth and what the robot perceives);
:func:`yaw_reward` is the paper's reward. :class:`rldwa.rl.env.PersonFollowYawEnv` wraps it as a
Gymnasium environment; :func:`rldwa.rl.evaluate_heading.run_heading` runs it with a controller.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from rldwa.config import Config
from rldwa.geometry import Pose2D, bearing_error
from rldwa.types import Command, Drive, LaserScan, Odometry
from rldwa.world.grid import OccupancyGrid
from rldwa.world.scenario import Scenario

NavigatorFactory = Callable[[OccupancyGrid, Config, str], Any]


def yaw_reward(dtheta: float, omega_prev: float, omega: float) -> float:
    """The paper's reward ``(1 - 2 sqrt(|dtheta / pi|)) - |omega_prev - omega|``.

    Parameters
    ----------
    dtheta : float
        Bearing error of the person after the step, rad in [-pi, pi].
    omega_prev, omega : float
        Previous and current yaw-rate commands, rad/s.
    """
    return (1.0 - 2.0 * math.sqrt(min(abs(dtheta) / math.pi, 1.0))) - abs(omega_prev - omega)


def default_navigator(grid: OccupancyGrid, config: Config, drive: str) -> Any:
    """The stack's :class:`~rldwa.planning.navigator.Navigator` (imported lazily)."""
    from rldwa.planning.navigator import Navigator

    return Navigator(grid, config, drive)


class TaskState(NamedTuple):
    """Ground truth (and what the robot perceives) after a reset or a step of :class:`YawTask`.

    Attributes
    ----------
    d : float
        Robot -> person distance, m.
    dtheta : float
        Bearing error of the person, rad.
    omega_prev : float
        Yaw rate commanded at the last step, rad/s (0 after a reset).
    scan : LaserScan
        The LiDAR scan.
    collided : bool
        Whether the last step collided.
    in_view : bool
        Whether the person is in the camera's view.
    time : float
        Simulation time, s.
    seen_d, seen_dtheta : float
        Distance (m) and bearing error (rad) of the person **estimate** relative to the
        odometry pose: what the follower would feed its heading controller (ground truth when
        the task does not perceive).
    los_rate : float
        Line-of-sight rate of the estimate, rad/s (:func:`rldwa.control.target.los_rate`; the
        true one, from the true person and robot motion, when the task does not perceive).
    seen_age : float
        Age of the newest measurement, s (0 when the task does not perceive).
    omega_odom : float
        Yaw rate measured by the odometry, rad/s.
    placement_yaw : float
        :attr:`~rldwa.control.target.PersonTracker.placement_yaw`, rad (0 without perceive).
    ff_rate : float
        Line-of-sight rate to feed forward, rad/s (:func:`rldwa.control.target.
        feedforward_rate` of the estimate, as the follower computes it; the true rate, as
        ``los_rate``, when the task does not perceive).
    """

    d: float
    dtheta: float
    omega_prev: float
    scan: LaserScan
    collided: bool
    in_view: bool
    time: float
    seen_d: float = 0.0
    seen_dtheta: float = 0.0
    los_rate: float = 0.0
    seen_age: float = 0.0
    omega_odom: float = 0.0
    placement_yaw: float = 0.0
    ff_rate: float = 0.0


class YawTask:
    """The closed loop of the yaw task without Gymnasium: simulator + navigator + external omega.

    Each :meth:`step` plans ``(vx, vy)`` toward the person's **true** position with the navigator
    (passing the omega to be executed, which its rollouts use) and steps the simulator with
    ``Command(vx, vy, omega)``. Used by :class:`PersonFollowYawEnv` and by
    :func:`rldwa.rl.evaluate_heading.evaluate_heading`.

    Parameters
    ----------
    scenario : Scenario
        World, route and default start.
    config : Config
        Parameters of the stack.
    rng : numpy.random.Generator
        Sensor noise of the simulator.
    navigator_factory : callable, optional
        ``(grid, config, drive) -> navigator`` (default :func:`default_navigator`).
    perceive : bool
        ``False``: the navigator's goal and the observation are the person's true position.
        ``True``: they are what the robot sees: the simulator's person measurements (``ideal``
        perception with the configuration's timing: rate, latency, misses, false detections)
        go through the follower's :class:`~rldwa.control.target.PersonTracker` (placement at
        the capture stamp or the latest pose, ``perception.sync``; prediction to now), relative
        to the odometry pose. Until the first measurement arrives the truth stands in.
    """

    def __init__(
        self,
        scenario: Scenario,
        config: Config,
        rng: np.random.Generator,
        navigator_factory: NavigatorFactory | None = None,
        perceive: bool = False,
    ) -> None:
        self.scenario = scenario
        self.config = config
        self.perceive = bool(perceive)
        self._factory = navigator_factory or default_navigator
        self._build_sim(config, rng)
        self.navigator = self._factory(scenario.grid, config, Drive.OMNI)
        self._omega = 0.0
        self.state: TaskState | None = None

    def _build_sim(self, config: Config, rng: np.random.Generator | None) -> None:
        from rldwa.control.target import PersonTracker
        from rldwa.sim.episode import EpisodeRunner
        from rldwa.sim.simulator import Simulator

        # Ground truth or the ``ideal`` measurement suffice: no keypoint pipeline is needed.
        ideal = dataclasses.replace(config, sim=dataclasses.replace(config.sim, perception="ideal"))
        self.sim_config = config
        self.sim = Simulator(self.scenario, ideal, drive=Drive.OMNI.base, rng=rng)
        self.runner = EpisodeRunner(self.sim, self._control, on_reset=self._reset_navigator)
        self.tracker = PersonTracker(config.perception.sync, config.follow.predict_horizon)

    def _state(self, obs: Any, omega_prev: float) -> TaskState:
        pose = self.sim.robot_pose
        person = self.sim.person_state
        d = math.hypot(person[0] - pose[0], person[1] - pose[1])
        dth = bearing_error((pose[0], pose[1], pose[2]), (person[0], person[1]))
        seen_d, seen_dth, rate, age, yaw = d, dth, 0.0, 0.0, 0.0
        self._goal = (person[0], person[1])
        from rldwa.control.target import feedforward_rate, los_rate

        if not self.perceive:  # the true line-of-sight rate: true person and robot motion
            v = self.sim.robot_velocity
            rate = los_rate(person, Odometry(pose[0], pose[1], pose[2], v.vx, v.vy, v.omega))
            ff = rate
        else:
            ff = 0.0
            o = obs.odom
            self.tracker.observe(o, obs.person, local=obs.local_odom)
            est = self.tracker.estimate(obs.time)
            if est is not None:
                seen_d = math.hypot(est.x - o.x, est.y - o.y)
                seen_dth = bearing_error((o.x, o.y, o.theta), (est.x, est.y))
                rate = los_rate(est, o)
                ff = feedforward_rate(est, o, self.tracker.time_correct)
                age = est.age
                yaw = self.tracker.placement_yaw
                self._goal = (est.x, est.y)
        return TaskState(d, dth, omega_prev, obs.scan, bool(obs.collided),
                         bool(obs.person_visible), float(obs.time), seen_d, seen_dth, rate, age,
                         float(obs.odom.omega), yaw, ff)

    def _reset_navigator(self) -> None:
        if hasattr(self.navigator, "reset"):
            self.navigator.reset()
        else:  # a stateless-looking navigator: rebuild it so no plan leaks between episodes
            self.navigator = self._factory(self.scenario.grid, self.config, Drive.OMNI)

    def _control(self, obs: Any) -> Command:
        """The navigator's ``(vx, vy)`` toward the person (the true one, or the estimate with
        ``perceive``) with the external ``omega``."""
        nav = self.navigator.compute(obs.time, obs.odom, obs.scan, self._goal,
                                     omega=self._omega)
        return Command(float(nav.command[0]), float(nav.command[1]), self._omega)

    def reset(self, rng: np.random.Generator | None = None,
              robot_start: Pose2D | None = None, config: Config | None = None) -> TaskState:
        """Restart the run (see :meth:`rldwa.sim.simulator.Simulator.reset`).

        ``config`` (optional) replaces the simulator's sensing and actuation parameters for
        this run (domain randomisation); the navigator keeps the task's configuration.
        """
        if config is not None and config != self.sim_config:
            self._build_sim(config, rng)
        self.tracker.reset()
        obs = self.runner.reset(rng=rng, robot_start=robot_start)
        self.state = self._state(obs, 0.0)
        return self.state

    def step(self, omega: float) -> TaskState:
        """Execute yaw rate ``omega`` (rad/s) with the navigator's ``(vx, vy)`` for one period."""
        self._omega = float(omega)
        self.state = self._state(self.runner.step(), self._omega)
        return self.state

    @property
    def done(self) -> bool:
        """The simulator's end of run (duration reached, or the person finished and settled)."""
        return bool(self.sim.done)
