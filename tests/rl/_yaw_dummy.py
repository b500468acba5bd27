"""A tiny stand-in environment with the yaw task's spaces (no simulator needed)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from rldwa.control.observation import obs_spec


class DummyYawEnv(gym.Env):
    """Observation of ``kind``'s spec; reward = -|a - dtheta/pi|; episodes of 20 steps."""

    def __init__(self, kind: str = "paper") -> None:
        spec = obs_spec(kind)
        self.observation_space = gym.spaces.Box(spec.low, spec.high, dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self._t = 0

    def _obs(self) -> np.ndarray:
        box = self.observation_space
        return self.np_random.uniform(box.low, box.high).astype(np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        self._o = self._obs()
        return self._o, {}

    def step(self, action):
        r = -abs(float(action[0]) - float(self._o[-2]) / np.pi)
        self._t += 1
        self._o = self._obs()
        return self._o, r, False, self._t >= 20, {}
