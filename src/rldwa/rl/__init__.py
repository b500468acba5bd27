"""Reinforcement learning of the yaw policy: Gymnasium env, SAC, training, NumPy policy.

Importing this package registers the environment ``rldwa/PersonFollowYaw-v0`` with Gymnasium
(lazily, by entry-point string: the simulator is imported only when the env is made)::

    import gymnasium as gym
    import rldwa.rl  # noqa: F401
    env = gym.make("rldwa/PersonFollowYaw-v0", obs="lidar36")
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

ENV_ID = "rldwa/PersonFollowYaw-v0"

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="rldwa.rl.env:PersonFollowYawEnv")

__all__ = ["ENV_ID"]
