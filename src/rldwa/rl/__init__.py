"""Reinforcement learning of the yaw policy: Gymnasium env, SAC, training, NumPy policy."""
