"""Reinforcement learning of the yaw policy: Gymnasium env, SAC, training, NumPy policy.

Importing this package registers the environment ``rldwa/PersonFollowYaw-v0`` with Gymnasium
(lazily, by entry-point string: the simulator is imported only when the env is made)::

    import gymnasium as gym
    import rldwa.rl  # noqa: F401
    env = gym.make("rldwa/PersonFollowYaw-v0", obs="lidar36")

Without the import, Gymnasium's module prefix does it:
``gym.make("rldwa.rl:rldwa/PersonFollowYaw-v0")`` (Gymnasium has no plugin auto-discovery, so a
bare ``gym.make`` needs one of the two).
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

ENV_ID = "rldwa/PersonFollowYaw-v0"

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="rldwa.rl.env:PersonFollowYawEnv")

__all__ = ["ENV_ID"]
