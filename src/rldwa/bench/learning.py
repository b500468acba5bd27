"""SAC benchmarks: the NumPy policy forward pass and SAC updates."""

from __future__ import annotations

import itertools

import numpy as np

from rldwa.bench.common import median_time
from rldwa.errors import RldwaError


def bench_rl(repeats: int = 5, updates: int = 10) -> dict[str, float]:
    """``policy_us`` and ``sac_updates_per_s``: the yaw policy's inference and training cost.

    ``policy_us``: one single-observation :meth:`NumpyPolicy.act` of the shipped policy (random
    512/256/256 weights if none is installed). ``sac_updates_per_s``: SB3 SAC gradient updates
    of the paper's networks (512/256/256, batch 256) on a filled replay buffer, with one torch
    thread (on this shared 2-core machine two threads are slower as soon as another process
    runs); ``sac_updates_per_s_b64``: the same at batch 64 (the quick preset).
    """
    from rldwa.control.observation import obs_spec
    from rldwa.control.policy import NumpyPolicy, default_policy_path

    rng = np.random.default_rng(0)
    kind = "paper"
    try:
        policy = NumpyPolicy.load(default_policy_path())
        kind = policy.card["obs"]["kind"]  # the shipped policy's own observation
        spec = obs_spec(kind)
    except RldwaError:
        spec = obs_spec(kind)
        sizes = [spec.size, 512, 256, 256]
        layers = [(rng.normal(0, 0.05, (o, i)), rng.normal(0, 0.05, o))
                  for i, o in itertools.pairwise(sizes)]
        policy = NumpyPolicy(layers, (rng.normal(0, 0.05, (1, 256)), np.zeros(1)))
    obs = rng.uniform(spec.low, spec.high, (64, spec.size)).astype(np.float32)
    k = [0]

    def act() -> None:
        policy.act(obs[k[0] % 64])
        k[0] += 1

    out = {"policy_us": median_time(act, 2000, repeats) * 1e6}

    import torch

    from rldwa.rl.env import PersonFollowYawEnv
    from rldwa.rl.sac import make_sac

    # the SAC updates on the same observation (a buffer of another width cannot take it)
    model = make_sac(PersonFollowYawEnv(obs=kind), seed=0, buffer_size=5000, learning_starts=0)
    model._setup_learn(1)
    buf = model.replay_buffer
    n = 2000
    o = rng.uniform(spec.low, spec.high, (n, 1, spec.size)).astype(np.float32)
    a = rng.uniform(-1, 1, (n, 1, 1)).astype(np.float32)
    for i in range(n - 1):
        buf.add(o[i], o[i + 1], a[i], np.array([rng.uniform(-1, 1)]), np.array([False]), [{}])
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        for key, batch in (("sac_updates_per_s", 256), ("sac_updates_per_s_b64", 64)):
            t = median_time(lambda b=batch: model.train(gradient_steps=updates, batch_size=b),
                            1, repeats)
            out[key] = updates / t
    finally:
        torch.set_num_threads(threads)
    return out
