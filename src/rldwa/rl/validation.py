"""Validation of the policy during training and the quality check written into its card.

:class:`ValidationCallback` (an SB3 callback) runs the deterministic policy every ``every`` steps
on procedural apartments fixed by the seed (:func:`validation_worlds`, not the paper scenarios)
and scores the mean training reward per step (:func:`validation_reward`); the training keeps
the best-scoring weights (SAC's greedy policy fluctuates between updates).
:func:`evaluate_policy_card` compares the exported policy with the heuristic and omega = 0.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback


class ValidationCallback(BaseCallback):
    """Call ``validate()`` every ``every`` environment steps (on the step it is due)."""

    def __init__(self, every: int, validate: Callable[[], None]) -> None:
        super().__init__()
        self.every, self.validate = int(every), validate
        self._next = 0

    def _on_training_start(self) -> None:
        self._next = (self.model.num_timesteps // self.every + 1) * self.every

    def _on_step(self) -> bool:
        if self.model.num_timesteps >= self._next:
            self.validate()
            self._next += self.every
        return True


def validation_worlds(seed: int, n: int) -> list[Any]:
    """``n`` procedural apartments fixed by ``seed`` (drawn apart from the training stream)."""
    import numpy as np

    from rldwa.world.apartment import random_apartment

    return [random_apartment(np.random.default_rng([seed, 0xA11DA7E, i])) for i in range(n)]


def validation_configs(env: Any, randomize: bool) -> list[tuple[Any, bool]] | None:
    """``(config, perceive)`` per validation world, cycled (``None``: ground truth, defaults).

    Without randomisation: the env's own configuration and observation. With it: the profile
    as is, then the latest-pose placement at 0.25 s latency (the hardest trained case).
    """
    if not randomize and not env.perceive:
        return None
    from rldwa.eval.sweep import set_key

    cfg = env.config
    if not randomize:
        return [(cfg, True)]
    hard = set_key(set_key(cfg, "perception.sync", "latest"), "perception.latency_s", 0.25)
    return [(cfg, True), (hard, True)]


def validation_reward(policy: Any, worlds: list[Any], steps: int,
                      navigator_factory: Any = None,
                      configs: list[tuple[Any, bool]] | None = None) -> float:
    """Mean training reward per step of the deterministic ``policy`` on ``worlds``.

    ``configs``: ``(config, perceive)`` per world, cycled (:func:`validation_configs`; None:
    defaults and ground truth).
    """
    from rldwa.control.heading import SacHeading
    from rldwa.rl.evaluate_heading import run_heading

    runs = []
    for i, w in enumerate(worlds):
        cfg, perceive = configs[i % len(configs)] if configs else (None, False)
        runs.append(run_heading(SacHeading(policy), w, config=cfg, seed=i,
                                navigator_factory=navigator_factory, max_steps=steps,
                                perceive=perceive))
    return float(sum(r["reward_mean"] for r in runs) / len(runs))


def evaluate_policy_card(
    policy: Any, scenarios: tuple[str, ...] | None = None, navigator_factory: Any = None
) -> dict[str, Any]:
    """The quality check for the card: the policy vs the heuristic vs omega = 0.

    Returns the per-controller summary of :func:`rldwa.rl.evaluate_heading.evaluate_heading`
    (mean |dtheta| deg, mean |delta omega| rad/s per step, in-view fraction, collisions) and
    whether the policy beats both baselines on |dtheta| and the heuristic on smoothness.
    """
    from rldwa.control.heading import ProportionalHeading, SacHeading, ZeroHeading
    from rldwa.rl.evaluate_heading import PAPER_SCENARIOS, evaluate_heading

    scen = tuple(scenarios) if scenarios else PAPER_SCENARIOS
    res = evaluate_heading(
        {"sac": SacHeading(policy), "proportional": ProportionalHeading(), "zero": ZeroHeading()},
        scen, navigator_factory=navigator_factory,
    )
    s = res["summary"]
    sac, prop, zero = s["sac"], s["proportional"], s["zero"]
    return {
        "protocol": "omni drive, Navigator (vx, vy) to the true person position, ground-truth "
        "dtheta, one run per scenario (seed 0)",
        "scenarios": list(scen),
        "summary": _round(s),
        "beats_proportional": bool(sac["dtheta_mae_deg"] < prop["dtheta_mae_deg"]),
        "beats_zero": bool(sac["dtheta_mae_deg"] < zero["dtheta_mae_deg"]),
        "smoother_than_proportional": bool(sac["domega_abs_mean"] < prop["domega_abs_mean"]),
    }


#: The perceived checks of :func:`evaluate_policy_latency`: the configuration's own placement,
#: then the latest-pose placement at 0.2 s (where the old high-gain policy limit-cycled).
LATENCY_CHECKS: dict[str, dict[str, Any]] = {
    "profile": {},
    "latest@0.2s": {"perception.sync": "latest", "perception.latency_s": 0.2},
}


def evaluate_policy_latency(
    policy: Any, config: Any, scenarios: tuple[str, ...] | None = None,
    navigator_factory: Any = None,
) -> dict[str, Any]:
    """The perceived check for the card of a policy trained on what the robot sees.

    For each of :data:`LATENCY_CHECKS` over ``config``: the yaw task on the paper scenarios
    with the person estimate as the robot makes it (``perceive``), the policy against the
    heuristic (mean |dtheta| from ground truth, mean |d omega|, in view, collisions).
    """
    from rldwa.control.heading import ProportionalHeading, SacHeading
    from rldwa.eval.sweep import set_key
    from rldwa.rl.evaluate_heading import PAPER_SCENARIOS, evaluate_heading

    scen = tuple(scenarios) if scenarios else PAPER_SCENARIOS
    out: dict[str, Any] = {
        "protocol": "yaw task as in the ground-truth check, but the controllers see the person "
        "estimate (measurements with the profile's timing, PersonTracker placement, "
        "prediction to now); one run per scenario (seed 0)",
        "profile": config.sim.profile, "scenarios": list(scen), "checks": {},
    }
    for name, changes in LATENCY_CHECKS.items():
        cfg = config
        for key, value in changes.items():
            cfg = set_key(cfg, key, value)
        res = evaluate_heading({"sac": SacHeading(policy), "proportional": ProportionalHeading()},
                               scen, config=cfg, navigator_factory=navigator_factory,
                               perceive=True)
        s = res["summary"]
        out["checks"][name] = {
            "set": changes, "summary": _round(s),
            "beats_proportional": bool(s["sac"]["dtheta_mae_deg"]
                                       <= s["proportional"]["dtheta_mae_deg"]),
        }
    return out


def _round(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _round(v) for k, v in x.items()}
    if isinstance(x, float) and math.isfinite(x):
        return round(x, 4)
    return x
