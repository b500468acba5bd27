"""Mirror augmentation of the replay buffer: every transition is stored with its reflection.

The yaw task is symmetric under the left-right reflection of the world ``y -> -y``
(:func:`rldwa.control.observation.mirror_observation`): robot, person model, sensor noise and
reward are, so the reflection of an experienced transition ``(o, a, r, o', done)`` is a
transition the same world's mirror image would have produced, ``(M o, -a, r, M o', done)``
(the action is the yaw rate; its box is symmetric, ``[-1, 1]`` in SB3's scaled units, so its
negation is still a valid action; the reward depends on ``|dtheta|`` and ``|omega - omega_prev|``
only). :class:`MirrorReplayBuffer` adds both, so each environment step gives two transitions
for the critic and the actor: twice the data per step, and the learned functions are pushed
toward the task's symmetry instead of only being symmetrised at inference
(:class:`rldwa.control.heading.SacHeading` ``mirror``).

The buffer's position advances by two per step; its capacity is in transitions, so it holds
half as many environment steps.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.buffers import ReplayBuffer

from rldwa.control.observation import OBS_KINDS, mirror_observation


class MirrorReplayBuffer(ReplayBuffer):
    """SB3 :class:`~stable_baselines3.common.buffers.ReplayBuffer` that also stores the mirror
    image of every transition.

    Parameters
    ----------
    *args, **kwargs
        As :class:`~stable_baselines3.common.buffers.ReplayBuffer`.
    obs_kind : str
        The observation layout (:data:`rldwa.control.observation.OBS_KINDS`), which says which
        entries change sign under the reflection.
    """

    def __init__(self, *args: Any, obs_kind: str = "latency", **kwargs: Any) -> None:
        if obs_kind not in OBS_KINDS:
            raise ValueError(f"unknown observation kind {obs_kind!r}")
        super().__init__(*args, **kwargs)
        self.obs_kind = obs_kind

    def add(self, obs: np.ndarray, next_obs: np.ndarray, action: np.ndarray,
            reward: np.ndarray, done: np.ndarray, infos: list[dict[str, Any]]) -> None:
        """Store the transition, then its reflection (``obs``/``next_obs`` mirrored, the action
        negated, the same reward, done flag and time-limit flags).

        Parameters
        ----------
        obs, next_obs : ndarray, shape (n_envs, n)
            Observations before and after the step.
        action : ndarray, shape (n_envs, 1)
            Scaled action (SB3's ``[-1, 1]``).
        reward, done : ndarray, shape (n_envs,)
        infos : list of dict
        """
        super().add(obs, next_obs, action, reward, done, infos)
        super().add(mirror_observation(self.obs_kind, obs),
                    mirror_observation(self.obs_kind, next_obs),
                    -np.asarray(action), reward, done, infos)
