"""The paper's SAC: parameter counts and epsilon-greedy exploration."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from _yaw_dummy import DummyYawEnv

from rldwa.rl.sac import EpsilonGreedySAC, count_parameters, make_sac

torch.set_num_threads(1)


@pytest.mark.parametrize(
    ("kind", "actor", "critic"),
    [("lidar36", 218_114, 218_369), ("paper", 199_682, 199_937)],
)
def test_parameter_counts_are_the_papers(kind: str, actor: int, critic: int) -> None:
    model = make_sac(DummyYawEnv(kind), seed=0, buffer_size=10)
    counts = count_parameters(model)
    assert counts["actor"] == actor
    assert counts["critic"] == critic
    assert counts["critic_total"] == 2 * critic
    assert model.learning_rate == 2e-4
    assert isinstance(model.actor.optimizer, torch.optim.Adam)
    assert model.actor.optimizer.param_groups[0]["lr"] == pytest.approx(2e-4)


def test_epsilon_decays_per_episode_to_the_floor() -> None:
    env = DummyYawEnv()
    model = make_sac(env, net_arch=(8,), seed=1, eps_decay=0.5, eps_min=0.1, learning_starts=0,
                     batch_size=8, buffer_size=500)
    assert model.epsilon == 1.0
    model.learn(total_timesteps=40)  # 2 episodes of 20 steps
    assert model.epsilon == pytest.approx(0.25)
    model.learn(total_timesteps=60, reset_num_timesteps=False)
    assert model.epsilon == pytest.approx(0.1)


def test_epsilon_replaces_actions_with_uniform_ones() -> None:
    env = DummyYawEnv()
    model = make_sac(env, net_arch=(8,), seed=2, learning_starts=0, buffer_size=100)
    model._setup_learn(100)
    model.num_timesteps = 10
    # eps = 0: the policy's own (squashed Gaussian around a near-zero mean) actions
    model.epsilon = 0.0
    own = np.array([model._sample_action(0)[0][0, 0] for _ in range(200)])
    model.epsilon = 1.0
    uni = np.array([model._sample_action(0)[0][0, 0] for _ in range(200)])
    a, buf = model._sample_action(0)
    np.testing.assert_allclose(a, buf, atol=1e-6)  # Box(-1, 1): executed == stored
    assert np.all(np.abs(uni) <= 1.0)
    assert uni.std() > 0.45  # uniform on [-1, 1]: std 0.577
    assert own.std() < uni.std()
    assert isinstance(model, EpsilonGreedySAC)


def test_bad_schedule_is_rejected() -> None:
    with pytest.raises(ValueError, match="eps"):
        make_sac(DummyYawEnv(), eps0=0.01, eps_min=0.05)
