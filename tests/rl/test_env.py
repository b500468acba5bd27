"""The Gymnasium yaw environment: API contracts, reward, seeding, schedule, termination."""

from __future__ import annotations

import itertools
import math
import warnings
from typing import NamedTuple

import gymnasium as gym
import numpy as np
import pytest

import rldwa.rl
from rldwa.rl.env import PersonFollowYawEnv, yaw_reward
from rldwa.types import Command


class _Out(NamedTuple):
    command: Command


class _Ram:
    """A navigator that drives straight ahead at full speed (to provoke a collision)."""

    def __init__(self, grid, config, drive) -> None:
        pass

    def compute(self, time, odom, scan, goal_xy, omega=None) -> _Out:
        return _Out(Command(0.6, 0.0, 0.0))


def test_reward_at_known_points() -> None:
    assert yaw_reward(0.0, 0.7, 0.7) == pytest.approx(1.0)
    assert yaw_reward(math.pi, 0.0, 0.0) == pytest.approx(-1.0)
    assert yaw_reward(-math.pi, 0.0, 0.0) == pytest.approx(-1.0)
    assert yaw_reward(math.pi / 4, 0.0, 0.0) == pytest.approx(0.0)  # 1 - 2 sqrt(1/4)
    # smoothness term in rad/s: a full swing from -1.5 to +1.5 costs 3
    assert yaw_reward(0.0, -1.5, 1.5) == pytest.approx(-2.0)
    assert yaw_reward(0.3, 0.2, -0.1) == pytest.approx(1 - 2 * math.sqrt(0.3 / math.pi) - 0.3)


def test_passes_gymnasium_and_sb3_checkers() -> None:
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(PersonFollowYawEnv(render_mode="rgb_array"), skip_render_check=False)
        sb3_check_env(PersonFollowYawEnv(obs="lidar36"), warn=False)


def test_registered_and_makeable() -> None:
    assert rldwa.rl.ENV_ID == "rldwa/PersonFollowYaw-v0"
    env = gym.make("rldwa/PersonFollowYaw-v0", obs="lidar36")
    o, info = env.reset(seed=3)
    assert o.shape == (39,) and o.dtype == np.float32
    assert env.observation_space.contains(o)
    assert {"d", "dtheta", "in_view", "collided"} <= set(info)
    env.close()
    prefixed = gym.make("rldwa.rl:rldwa/PersonFollowYaw-v0")
    assert prefixed.observation_space.shape == (3,)


def _rollout(seed: int, n: int, obs: str = "paper") -> tuple[np.ndarray, np.ndarray]:
    env = PersonFollowYawEnv(obs=obs)
    o, _ = env.reset(seed=seed)
    rng = np.random.default_rng(99)
    os, rs = [o], []
    for _ in range(n):
        o, r, term, trunc, _ = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
        os.append(o)
        rs.append(r)
        assert not term and not trunc
    return np.array(os), np.array(rs)


def test_same_seed_same_episode() -> None:
    o1, r1 = _rollout(5, 40)
    o2, r2 = _rollout(5, 40)
    o3, _ = _rollout(6, 40)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)
    assert not np.array_equal(o1, o3)


def test_observation_reward_and_truncation() -> None:
    env = PersonFollowYawEnv(episode_steps=25)
    o, info = env.reset(seed=1)
    assert o[2] == 0.0 and o[0] == pytest.approx(info["d"], rel=1e-6)
    prev = 0.0
    for k in range(25):
        a = 0.4 if k % 2 else -0.2
        o, r, term, trunc, info = env.step(np.array([a], np.float32))
        omega = 1.5 * a
        assert o[2] == pytest.approx(omega)
        assert o[1] == pytest.approx(info["dtheta"], abs=1e-6)
        assert r == pytest.approx(yaw_reward(info["dtheta"], prev, omega), abs=1e-6)
        prev = omega
        assert not term
        assert trunc == (k == 24)


def test_world_and_start_change_on_schedule() -> None:
    env = PersonFollowYawEnv(episode_steps=1, start_every=2)
    starts, grids = [], []
    env.reset(seed=0)
    for _ in range(5):
        starts.append(env.task.sim.robot_pose)
        grids.append(id(env.task.scenario))
        env.step(np.zeros(1, np.float32))
        env.reset()
    assert starts[0] == starts[1] and grids[0] == grids[1]
    assert starts[1] != starts[2] and grids[1] != grids[2]
    assert starts[2] == starts[3] and starts[3] != starts[4]


def test_collision_terminates() -> None:
    env = PersonFollowYawEnv(scenario="s1-u-path", navigator_factory=_Ram, start_every=1)
    env.reset(seed=0)
    for _ in range(400):
        _, _, term, trunc, info = env.step(np.zeros(1, np.float32))
        if term or trunc:
            break
    assert term and info["collided"]


def test_render_rgb_array() -> None:
    env = PersonFollowYawEnv(render_mode="rgb_array")
    assert env.render() is None  # nothing before the first reset
    env.reset(seed=2)
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert (img == [220, 40, 40]).all(axis=2).any()  # the person
    assert (img == [60, 110, 230]).all(axis=2).any()  # the robot
    with pytest.raises(ValueError, match="render_mode"):
        PersonFollowYawEnv(render_mode="human")


def test_perceiving_randomised_env_passes_check_env_and_draws_per_episode() -> None:
    from gymnasium.utils.env_checker import check_env

    from rldwa.config import load_config
    from rldwa.rl.env import DR_RANGES

    env = PersonFollowYawEnv(obs="delay", config=load_config(profile="real"), perceive=True,
                             randomize=DR_RANGES, episode_steps=30, start_every=2,
                             start_heading_noise=0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    assert obs.shape == (10,)
    lat, differ = set(), []
    for _ in range(3):
        env.reset()
        lat.add(env.task.sim.config.perception.latency_s)
        for _ in range(10):
            obs, _, _, _, info = env.step(np.array([0.3], np.float32))
            differ.append(info["seen_dtheta"] != info["dtheta"])
        assert obs[2] == pytest.approx(0.45, abs=1e-6) and obs[3] == pytest.approx(0.45, abs=1e-6)
    assert len(lat) == 3 and all(0.0 <= v <= 0.25 for v in lat)
    assert any(differ)  # the observation is the estimate's, not the truth's


def test_ground_truth_task_gives_the_true_line_of_sight_rate() -> None:
    """Without perception the ``los_rate`` is the true one: the line of sight's angle changes
    at that rate (finite difference over one step; the robot does not turn)."""
    from rldwa.config import Config
    from rldwa.rl.yaw_task import YawTask
    from rldwa.world.registry import load_scenario

    task = YawTask(load_scenario("s1-u-path"), Config(), np.random.default_rng(0))
    s = task.reset(rng=np.random.default_rng(0))
    dt = Config().sim.dt
    los = []
    for _ in range(80):
        s = task.step(0.0)
        los.append((s.dtheta + task.sim.robot_pose[2], s.los_rate))
    fd = [(b[0] - a[0] + math.pi) % (2 * math.pi) - math.pi for a, b in itertools.pairwise(los)]
    rates = np.array([r for _, r in los[1:]])
    assert np.abs(rates).max() > 0.02  # the person moves across the line of sight
    err = np.abs(np.array(fd) / dt - rates)
    assert np.median(err) < 0.002 and err.max() < 0.02  # (one step can see a turn of the walk)


@pytest.mark.parametrize("sync", ["capture", "latest"])
def test_feedforward_env_adds_the_state_rate_to_the_action(sync: str) -> None:
    """With ``feedforward=k`` the executed yaw rate is ``clip(k ff_rate + 1.5 a)`` with the
    rate of the state the agent observed (the task's, as the follower computes it), and the
    reward is the paper's on that whole command; the observation is unchanged."""
    from rldwa.config import load_config
    from rldwa.control.heading import with_feedforward
    from rldwa.eval.sweep import set_key

    cfg = set_key(load_config(profile="real"), "perception.sync", sync)
    kw = dict(obs="latency", scenario="s1-u-path", config=cfg, perceive=True, episode_steps=80,
              start_heading_noise=0.0)
    plain = PersonFollowYawEnv(**kw)
    ff = PersonFollowYawEnv(**kw, feedforward=0.7)
    o0, _ = plain.reset(seed=1)
    o1, _ = ff.reset(seed=1)
    np.testing.assert_array_equal(o0, o1)
    rates, los = [], []
    prev = 0.0
    for k in range(80):
        a = 0.4 * math.sin(0.1 * k)
        s = ff.task.state
        want = with_feedforward(1.5 * a, 0.7, s.ff_rate, 1.5)
        o1, r, term, trunc, info = ff.step(np.array([a], np.float32))
        assert info["omega"] == pytest.approx(want, abs=1e-6)
        assert r == pytest.approx(yaw_reward(info["dtheta"], prev, info["omega"]))
        assert o1[2] == pytest.approx(want, abs=1e-6)  # omega_prev: the whole command
        prev = info["omega"]
        rates.append(s.ff_rate)
        los.append(s.los_rate)
        if term or trunc:
            break
    assert np.abs(rates).max() > 0.05  # the rate was there to add
    if sync == "capture":
        assert rates == los  # the whole line-of-sight rate
    else:  # the robot's part only
        assert any(abs(a - b) > 1e-3 for a, b in zip(rates, los, strict=True))
    _, _, _, _, info = plain.step(np.array([0.2], np.float32))
    assert info["omega"] == pytest.approx(0.3, abs=1e-6)  # no feedforward: the action alone


def test_feedforward_must_be_finite() -> None:
    with pytest.raises(ValueError, match="feedforward"):
        PersonFollowYawEnv(feedforward=math.nan)


def test_latency_ff_observation_holds_the_rate_the_env_adds() -> None:
    from rldwa.config import load_config
    from rldwa.control.observation import LOS_RATE_MAX

    env = PersonFollowYawEnv(obs="latency_ff", scenario="s1-u-path",
                             config=load_config(profile="real"), perceive=True,
                             feedforward=1.0, episode_steps=40, start_heading_noise=0.0)
    obs, _ = env.reset(seed=2)
    assert env.observation_space.shape == (7,)
    for _ in range(40):
        assert obs[6] == pytest.approx(np.clip(env.task.state.ff_rate, -LOS_RATE_MAX,
                                               LOS_RATE_MAX), abs=1e-6)
        obs, *_ = env.step(np.array([0.1], np.float32))
