"""Soft Actor-Critic (Stable-Baselines3) with the paper's epsilon-greedy exploration on top.

The paper trains SAC with actor and critics of 512/256/256 ReLU units, Adam at 2e-4, and adds
epsilon-greedy exploration: with probability ``eps`` the executed action is drawn uniformly from
the action space instead of from the policy; ``eps`` starts at 1.0 and is multiplied by 0.992 at
the end of every episode, down to 0.05. The executed action is what enters the replay buffer
(SAC is off-policy, so that is sound).

:class:`EpsilonGreedySAC` overrides SB3's ``_sample_action`` (the single place where the executed
action is chosen) and decays ``eps`` in ``_store_transition`` where SB3 hands over the ``dones``.
Its random draws come from its own ``numpy.random.Generator`` (seeded from ``seed``), stored in the
checkpoints (:mod:`rldwa.rl.checkpoint`) so that a resumed run continues the same exploration
stream.

Parameter counts (``count_parameters``) follow the paper's convention: the actor is
``latent_pi + mu + log_std``; one critic is one Q-network (``qf0``) of the twin critic.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3 import SAC

NET_ARCH = (512, 256, 256)
LEARNING_RATE = 2e-4


class EpsilonGreedySAC(SAC):
    """SB3 SAC whose executed action is uniform over the action space with probability ``eps``.

    Parameters
    ----------
    *args, **kwargs
        As :class:`stable_baselines3.SAC`.
    eps0 : float
        Initial exploration probability.
    eps_decay : float
        Factor applied to ``eps`` at the end of each episode.
    eps_min : float
        Floor of ``eps``.
    """

    def __init__(
        self,
        *args: Any,
        eps0: float = 1.0,
        eps_decay: float = 0.992,
        eps_min: float = 0.05,
        **kwargs: Any,
    ) -> None:
        if not (0.0 <= eps_min <= eps0 <= 1.0 and 0.0 < eps_decay <= 1.0):
            raise ValueError("need 0 <= eps_min <= eps0 <= 1 and 0 < eps_decay <= 1")
        self.eps0 = float(eps0)
        self.eps_decay = float(eps_decay)
        self.eps_min = float(eps_min)
        self.epsilon = float(eps0)
        self.episodes = 0  # episodes ended (our own count; checkpoints restore it)
        seed = kwargs.get("seed")
        self.eps_rng = np.random.default_rng(None if seed is None else [int(seed), 0x5EED])
        super().__init__(*args, **kwargs)

    def _sample_action(
        self, learning_starts: int, action_noise: Any = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """SB3's action choice; each env's action replaced by a uniform one with prob. ``eps``."""
        action, buffer_action = super()._sample_action(learning_starts, action_noise, n_envs)
        box = self.action_space
        if not isinstance(box, spaces.Box):  # pragma: no cover - the yaw task is continuous
            return action, buffer_action
        explore = self.eps_rng.random(n_envs) < self.epsilon
        if explore.any():
            k = int(explore.sum())
            uniform = self.eps_rng.uniform(box.low, box.high, size=(k, *box.shape))
            uniform = uniform.astype(box.dtype)
            action = action.copy()
            action[explore] = uniform
            buffer_action = buffer_action.copy()
            buffer_action[explore] = self.policy.scale_action(uniform)
        return action, buffer_action

    def _store_transition(
        self,
        replay_buffer: Any,
        buffer_action: np.ndarray,
        new_obs: Any,
        reward: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)
        for done in np.atleast_1d(dones):
            if done:
                self.episodes += 1
                self.epsilon = max(self.eps_min, self.epsilon * self.eps_decay)


def make_sac(
    env: Any,
    net_arch: tuple[int, ...] = NET_ARCH,
    learning_rate: float = LEARNING_RATE,
    eps0: float = 1.0,
    eps_decay: float = 0.992,
    eps_min: float = 0.05,
    seed: int | None = None,
    device: str = "cpu",
    mirror_augment: str | None = None,
    **sac_kwargs: Any,
) -> EpsilonGreedySAC:
    """Build the paper's agent: SAC, actor and both critics ``net_arch`` (ReLU), Adam.

    Parameters
    ----------
    env : gymnasium.Env or VecEnv
        The yaw environment.
    net_arch : tuple of int
        Hidden widths of the actor and of each critic.
    learning_rate : float
        Adam learning rate of actor, critics and entropy coefficient.
    eps0, eps_decay, eps_min : float
        Epsilon-greedy schedule (see :class:`EpsilonGreedySAC`).
    seed : int, optional
        Seeds torch, the action space and the epsilon stream.
    device : str
        ``cpu`` or ``cuda``.
    mirror_augment : str, optional
        An observation kind: store every transition with its mirror image
        (:class:`rldwa.rl.replay.MirrorReplayBuffer`). None: SB3's plain buffer.
    **sac_kwargs
        Other :class:`stable_baselines3.SAC` arguments (batch_size, train_freq, gradient_steps,
        learning_starts, buffer_size, tensorboard_log, ...).
    """
    arch = [int(n) for n in net_arch]
    policy_kwargs = dict(net_arch=dict(pi=arch, qf=arch))
    policy_kwargs.update(sac_kwargs.pop("policy_kwargs", {}) or {})
    if mirror_augment is not None:
        from rldwa.rl.replay import MirrorReplayBuffer

        sac_kwargs.update(replay_buffer_class=MirrorReplayBuffer,
                          replay_buffer_kwargs={"obs_kind": mirror_augment})
    model = EpsilonGreedySAC(
        "MlpPolicy",
        env,
        learning_rate=learning_rate,
        policy_kwargs=policy_kwargs,
        eps0=eps0,
        eps_decay=eps_decay,
        eps_min=eps_min,
        seed=seed,
        device=device,
        **sac_kwargs,
    )
    return quiet_logger_unless_logging(model)


def quiet_logger_unless_logging(model: SAC) -> SAC:
    """Give ``model`` a logger that writes nothing when it has no TensorBoard folder.

    Without one, SB3's ``learn()`` configures a default logger that creates an empty
    ``SB3-<date>`` folder in the system temporary directory on every call.
    """
    if getattr(model, "tensorboard_log", None) is None and getattr(model, "verbose", 0) == 0:
        from stable_baselines3.common.logger import Logger

        model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def count_parameters(model: SAC) -> dict[str, int]:
    """Trainable parameter counts as the paper reports them.

    Returns
    -------
    dict
        ``actor`` = ``latent_pi + mu + log_std``; ``critic`` = one Q-network (``qf0``);
        ``critic_total`` = both Q-networks.
    """
    actor = model.actor

    def n(module: Any) -> int:
        return sum(p.numel() for p in module.parameters())

    return {
        "actor": n(actor.latent_pi) + n(actor.mu) + n(actor.log_std),
        "critic": n(model.critic.q_networks[0]),
        "critic_total": sum(n(q) for q in model.critic.q_networks),
    }
