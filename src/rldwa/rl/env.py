"""Gymnasium environment of the yaw task: ``rldwa/PersonFollowYaw-v0``.

The robot follows a walking person in a procedural apartment. Its linear velocity ``(vx, vy)``
comes from the :class:`~rldwa.planning.navigator.Navigator` (global path to the person's true
position, truncated before them, holonomic DWA whose rollouts use the agent's omega); the agent
chooses only the yaw rate ``omega`` (the paper's RL-DWA split).

Spaces
------
action
    ``Box(-1, 1, (1,))``; the executed yaw rate is ``omega = max_omega a`` rad/s
    (:class:`~rldwa.limits.KinematicLimits`, 1.5 rad/s by default). With a ``feedforward``
    gain ``k`` the action is a residual: ``omega = clip(k ff_rate + max_omega a, +-max_omega)``
    with ``ff_rate`` the state's line-of-sight rate (:func:`rldwa.control.target.
    feedforward_rate` at the step the observation was made, as
    :class:`~rldwa.control.heading.SacHeading` applies it at run time).
observation
    ``paper``: ``[d, dtheta, omega_prev]``, ``lidar36``: 36 LiDAR sectors + those 3, or
    ``delay``: those 3 + five earlier commands + the line-of-sight rate + the measurement age,
    or ``latency``: those 3 + the odometry yaw rate + the placement yaw + the measurement age
    (:mod:`rldwa.control.observation`), ``float32``; ``d`` and ``dtheta`` measured after the
    step, from ground truth or (``perceive=True``) from the person estimate as the follower
    makes it (measurements with the configuration's rate, latency, misses, placed at their
    capture stamp or with the latest pose, predicted to now); ``omega_prev`` is the yaw rate
    just commanded (0 at reset). ``randomize`` draws the sensing and actuation parameters per
    episode (:data:`DR_RANGES`).

Reward (the paper's, exactly)::

    r = (1 - 2 sqrt(|dtheta / pi|)) - |omega_prev - omega|

with ``dtheta`` the bearing error after the step (rad), ``omega`` the yaw rate commanded at this
step (the whole command, feedforward included) and ``omega_prev`` the one of the previous
step, both in **rad/s** as in the paper (not the normalised action): the heading term lies
in [-1, 1] (1 when the person is dead ahead, -1 when behind), the smoothness term in [0, 3].

Episodes
--------
``episode_steps = 300`` steps of 0.05 s (truncation); a collision of the robot with the map or the
person ends the episode (``terminated``). Every ``start_every = 20`` episodes (the paper's
schedule for the start pose) the env draws, from its ``np_random``, a new world: a procedural
apartment with a person route (``scenario="random"``; a fixed scenario name keeps its map and
route) and a robot start pose: the scenario's start position (1-2 m behind the person, in sight)
with the heading "facing the person" perturbed by ``U(-start_heading_noise, +start_heading_noise)``
so that large bearing errors are seen from the first step. The episodes of one block share that
world and start; the person walks the route from its beginning each episode, the sensor noise
differs. ``reset(seed=s)`` reseeds ``np_random`` and restarts the schedule (same seed, same
episode sequence).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from rldwa.config import Config
from rldwa.control.heading import with_feedforward
from rldwa.control.observation import ObservationBuilder, obs_spec
from rldwa.geometry import Pose2D
from rldwa.limits import KinematicLimits
from rldwa.rl.yaw_task import (
    NavigatorFactory,
    TaskState,
    YawTask,
    yaw_reward,
)
from rldwa.world.scenario import Scenario

ENV_ID = "rldwa/PersonFollowYaw-v0"

#: Domain randomisation over the ``real`` ranges (issue "Real conditions"): perception latency
#: 0-0.25 s, frame rate 10-30 Hz, miss fraction 0-0.2, actuator lag 0-0.2 s, both placements.
DR_RANGES: dict[str, Any] = {
    "perception.latency_s": (0.0, 0.25),
    "perception.rate_hz": (10.0, 30.0),
    "perception.miss_prob": (0.0, 0.2),
    "robot.actuator_tau_s": (0.0, 0.2),
    "perception.sync": ["capture", "latest"],
}
EPISODE_STEPS = 300
START_EVERY = 20



class PersonFollowYawEnv(gym.Env):
    """The paper's yaw-rate task as a Gymnasium environment (see the module docstring).

    Parameters
    ----------
    obs : {"paper", "lidar36", "delay", "latency", "latency_rate", "latency_ff"}
        Observation layout.
    scenario : str or Scenario
        ``random`` (procedural apartments, the training default), a scenario name/file, or a
        :class:`~rldwa.world.scenario.Scenario`.
    config : Config, optional
        Parameters of the stack.
    episode_steps : int
        Truncation length T (300).
    start_every : int
        A new world and start pose every this many episodes (20).
    start_heading_noise : float
        Half-width of the uniform perturbation of the start heading, rad.
    render_mode : {None, "rgb_array"}
        ``rgb_array`` draws a top view (uint8, H x W x 3).
    navigator_factory : callable, optional
        ``(grid, config, drive) -> navigator``; default the stack's Navigator.
    perceive : bool
        Observe the person estimate as the robot sees it (:class:`YawTask`), not ground truth.
        The reward keeps the true bearing error.
    randomize : mapping, optional
        Domain randomisation: ``{"group.key": (low, high)}`` drawn uniformly, or
        ``{"group.key": [choice, ...]}`` drawn from the list, for every episode from
        ``np_random`` over ``config`` (e.g. :data:`DR_RANGES`).
    feedforward : float
        Gain of the line-of-sight rate added to the action's yaw rate (see "action" in the
        module docstring; 0: the action is the whole command).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        obs: str = "paper",
        scenario: str | Scenario = "random",
        config: Config | None = None,
        episode_steps: int = EPISODE_STEPS,
        start_every: int = START_EVERY,
        start_heading_noise: float = math.pi / 2,
        render_mode: str | None = None,
        navigator_factory: NavigatorFactory | None = None,
        perceive: bool = False,
        randomize: dict[str, Any] | None = None,
        feedforward: float = 0.0,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if episode_steps < 1 or start_every < 1:
            raise ValueError("episode_steps and start_every must be positive")
        self.config = config if config is not None else Config()
        self.obs_kind = obs
        self.perceive = bool(perceive)
        self.randomize = dict(randomize or {})
        self.feedforward = float(feedforward)
        if not math.isfinite(self.feedforward):
            raise ValueError(f"feedforward must be finite, got {feedforward!r}")
        self.limits = KinematicLimits.from_robot(self.config.robot)
        self.builder = ObservationBuilder(obs, self.config.lidar.range_max, self.limits.max_omega)
        self.spec_obs = obs_spec(obs, self.config.lidar.range_max, self.limits.max_omega)
        self.observation_space = gym.spaces.Box(self.spec_obs.low, self.spec_obs.high,
                                                dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self.render_mode = render_mode
        self.scenario_source = scenario
        self.episode_steps = int(episode_steps)
        self.start_every = int(start_every)
        self.start_heading_noise = float(start_heading_noise)
        self._factory = navigator_factory
        self._task: YawTask | None = None
        self._fixed: Scenario | None = scenario if isinstance(scenario, Scenario) else None
        self._episode = 0
        self._start: Pose2D | None = None
        self._t = 0
        self._world_rng: dict[str, Any] | None = None
        self._reset_rng: dict[str, Any] | None = None

    # ------------------------------------------------------------------ world schedule
    def _draw_world(self) -> None:
        rng = self.np_random
        self._world_rng = _rng_state(rng)
        if self.scenario_source == "random":
            from rldwa.world.apartment import random_apartment

            scenario = random_apartment(rng)
        else:
            if self._fixed is None:
                from rldwa.world.registry import load_scenario

                self._fixed = load_scenario(self.scenario_source)
            scenario = self._fixed
        if self._task is None or self._task.scenario is not scenario:
            child = np.random.default_rng(rng.integers(0, 2**63))
            self._task = YawTask(scenario, self.config, child, self._factory, self.perceive)
        s = scenario.robot_start
        p0 = scenario.person.waypoints[0]
        facing = math.atan2(p0[1] - s[1], p0[0] - s[0])
        noise = float(rng.uniform(-self.start_heading_noise, self.start_heading_noise))
        self._start = Pose2D(float(s[0]), float(s[1]), math.remainder(facing + noise, 2 * math.pi))

    @property
    def task(self) -> YawTask:
        """The underlying closed loop (after the first reset)."""
        if self._task is None:
            raise RuntimeError("call reset() first")
        return self._task

    # ------------------------------------------------------------------ gym API
    def _observe(self, s: TaskState) -> np.ndarray:
        if self.perceive:
            return self.builder(s.seen_d, s.seen_dtheta, s.omega_prev, s.scan, s.los_rate,
                                s.seen_age, s.omega_odom, s.placement_yaw, s.ff_rate)
        return self.builder(s.d, s.dtheta, s.omega_prev, s.scan, s.los_rate, 0.0, s.omega_odom,
                            0.0, s.ff_rate)

    def _episode_config(self) -> Config | None:
        """This episode's configuration under domain randomisation (``None`` without)."""
        if not self.randomize:
            return None
        from rldwa.eval.sweep import set_key

        cfg = self.config
        rng = self.np_random
        for key in sorted(self.randomize):
            spec = self.randomize[key]
            if isinstance(spec, list):
                value = spec[int(rng.integers(len(spec)))]
            else:
                value = float(rng.uniform(spec[0], spec[1]))
            cfg = set_key(cfg, key, value)
        return cfg

    def _info(self, s: TaskState) -> dict[str, Any]:
        return {"d": s.d, "dtheta": s.dtheta, "omega": s.omega_prev, "collided": s.collided,
                "in_view": s.in_view, "episode_index": self._episode, "time": s.time,
                "seen_dtheta": s.seen_dtheta}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode; a new world every ``start_every`` episodes (and after a seed)."""
        super().reset(seed=seed)
        if seed is not None:
            self._episode = 0
        self._reset_rng = _rng_state(self.np_random)
        if self._task is None or self._episode % self.start_every == 0:
            self._draw_world()
        cfg = self._episode_config()
        sim_rng = np.random.default_rng(self.np_random.integers(0, 2**63))
        s = self.task.reset(rng=sim_rng, robot_start=self._start, config=cfg)
        self.builder.reset()
        self._episode += 1
        self._t = 0
        return self._observe(s), self._info(s)

    def step(self, action: np.ndarray):
        """Execute ``omega = max_omega action`` (1.5 rad/s; plus the feedforward, clipped) for
        one control period."""
        a = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], -1.0, 1.0))
        omega = self.limits.max_omega * a
        task = self.task
        prev = task.state.omega_prev if task.state is not None else 0.0
        if self.feedforward and task.state is not None:
            omega = with_feedforward(omega, self.feedforward, task.state.ff_rate,
                                   self.limits.max_omega)
        s = task.step(omega)
        self._t += 1
        reward = yaw_reward(s.dtheta, prev, omega)
        terminated = s.collided
        truncated = (not terminated) and (self._t >= self.episode_steps or task.done)
        return self._observe(s), float(reward), bool(terminated), bool(truncated), self._info(s)

    # ------------------------------------------------------------------ checkpoints
    def schedule_state(self, at_episode_start: bool) -> dict[str, Any]:
        """The episode schedule as plain JSON data, for a checkpoint.

        Parameters
        ----------
        at_episode_start : bool
            True when the current episode was just reset and has taken no step (the state then
            replays that reset exactly); False to continue with the next episode.

        Returns
        -------
        dict
            ``episodes`` (episodes begun), ``rng`` (``np_random`` state to go on from) and
            ``world_rng`` (its state when the current world was drawn), all ints and strings.
        """
        if self._reset_rng is None or self._world_rng is None:
            raise RuntimeError("call reset() first")
        if at_episode_start:
            return {"episodes": self._episode - 1, "rng": self._reset_rng,
                    "world_rng": self._world_rng}
        return {"episodes": self._episode, "rng": _rng_state(self.np_random),
                "world_rng": self._world_rng}

    def restore_schedule(self, state: dict[str, Any]) -> None:
        """Continue the schedule saved by :meth:`schedule_state`: the next :meth:`reset` (without
        a seed) begins the same episode, in the same world, as it would have in the saved run."""
        self.np_random = np.random.Generator(np.random.PCG64())
        self.np_random.bit_generator.state = state["world_rng"]
        self._task = None
        self._draw_world()
        self.np_random.bit_generator.state = state["rng"]
        self._episode = int(state["episodes"])

    def render(self) -> np.ndarray | None:
        """Top view (``rgb_array``): map, person route, robot with heading and camera FOV."""
        if self.render_mode != "rgb_array" or self._task is None:
            return None
        from rldwa.rl.render import top_view

        sim = self._task.sim
        return top_view(sim.grid, sim.robot_pose, sim.person_state, self._task.scenario,
                        self.config)

    def close(self) -> None:
        self._task = None


def _rng_state(rng: np.random.Generator) -> dict[str, Any]:
    """The generator's bit-generator state (a dict of ints and strings, JSON-ready)."""
    state = rng.bit_generator.state
    if state.get("bit_generator") != "PCG64":  # pragma: no cover - gymnasium uses PCG64
        raise RuntimeError(f"unsupported bit generator {state.get('bit_generator')!r}")
    return state
