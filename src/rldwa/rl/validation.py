"""Validation of the policy during training and the quality check written into its card.

:class:`ValidationCallback` (an SB3 callback) runs the deterministic policy every ``every`` steps
on procedural apartments fixed by the seed (:func:`validation_worlds`, not the paper scenarios;
optionally only followable ones) under the preset's perception conditions
(:func:`validation_configs`) and scores the mean training reward per step
(:func:`validation_score`); the training keeps the best-scoring weights (SAC's greedy policy
fluctuates between updates).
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


def validation_worlds(seed: int, n: int, min_view: float = 0.0, steps: int = 600,
                      navigator_factory: Any = None) -> list[Any]:
    """``n`` procedural apartments fixed by ``seed`` (drawn apart from the training stream).

    ``min_view`` > 0 keeps only followable apartments: candidate ``i`` is kept when a
    ground-truth reference (the heuristic ``omega = clip(4 dtheta)`` on the exact bearing,
    ``ideal`` defaults, seed ``i``, ``steps`` steps) sees the person for at least that fraction
    of the run. In the others the person disappears behind walls whatever the yaw does, and
    whether the follower finds them again decides the run (measured: the same policy's mean
    reward on one such apartment 0.15 with the capture placement, 0.56 at 0.25 s latency),
    noise that drowned the differences between checkpoints. Candidates are tried in order, at
    most ``20 n``.

    Raises
    ------
    RldwaError
        Fewer than ``n`` of the candidates pass ``min_view``.
    """
    import numpy as np

    from rldwa.world.apartment import random_apartment

    if min_view <= 0.0:
        return [random_apartment(np.random.default_rng([seed, 0xA11DA7E, i])) for i in range(n)]
    from rldwa.control.heading import ProportionalHeading
    from rldwa.errors import RldwaError
    from rldwa.rl.evaluate_heading import run_heading

    kept: list[Any] = []
    for i in range(20 * n):
        w = random_apartment(np.random.default_rng([seed, 0xA11DA7E, i]))
        ref = run_heading(ProportionalHeading(gain=REFERENCE_GAIN), w, seed=i, max_steps=steps,
                          navigator_factory=navigator_factory)
        if ref["in_view_fraction"] >= min_view:
            kept.append(w)
            if len(kept) == n:
                return kept
    raise RldwaError(f"validation: only {len(kept)} of {20 * n} apartments keep the person in "
                     f"view {min_view:.0%} of the time; lower val_min_view or val_worlds")


#: Gain of the ground-truth reference that picks followable validation apartments, 1/s.
REFERENCE_GAIN = 4.0


def validation_configs(env: Any, randomize: bool,
                       conditions: tuple[str, ...] = ("profile", "latest@0.25s"),
                       ) -> list[tuple[Any, bool]] | None:
    """``(config, perceive)`` per validation condition (``None``: ground truth, defaults).

    Without randomisation: the env's own configuration and observation. With it: each of
    ``conditions`` over the env's configuration (:func:`rldwa.rl.presets.parse_val_condition`;
    by default the profile as is, then the latest-pose placement at 0.25 s latency, the
    hardest trained case).
    """
    if not randomize and not env.perceive:
        return None
    from rldwa.eval.sweep import set_key
    from rldwa.rl.presets import parse_val_condition

    cfg = env.config
    if not randomize:
        return [(cfg, True)]
    out = []
    for name in conditions:
        c = cfg
        for key, value in parse_val_condition(name).items():
            c = set_key(c, key, value)
        out.append((c, True))
    return out


def validation_score(policy: Any, worlds: list[Any], steps: int,
                     navigator_factory: Any = None,
                     configs: list[tuple[Any, bool]] | None = None,
                     paired: bool = False) -> dict[str, Any]:
    """The deterministic ``policy`` on ``worlds``: its score and the figures per condition.

    ``configs``: ``(config, perceive)`` per condition (:func:`validation_configs`; None:
    defaults and ground truth). ``paired``: every world under every condition (run seed = the
    world's index); otherwise world ``i`` under condition ``i mod len(configs)``.

    Returns
    -------
    dict
        ``score`` (mean training reward per step over the runs), ``dtheta_mae_deg`` (mean
        |dtheta| over the runs, deg, ground truth) and ``conditions``: per
        condition index, the means over its runs of ``reward``, ``dtheta_mae_deg`` (deg,
        ground truth), ``domega_abs_mean`` (rad/s per step) and ``in_view``.
    """
    from rldwa.control.heading import SacHeading
    from rldwa.rl.evaluate_heading import run_heading

    conds = configs or [(None, False)]
    runs: list[tuple[int, dict[str, float]]] = []
    for i, w in enumerate(worlds):
        which = range(len(conds)) if paired else (i % len(conds),)
        for k in which:
            cfg, perceive = conds[k]
            runs.append((k, run_heading(SacHeading(policy), w, config=cfg, seed=i,
                                        navigator_factory=navigator_factory, max_steps=steps,
                                        perceive=perceive)))
    per: dict[str, Any] = {}
    keys = (("reward", "reward_mean"), ("dtheta_mae_deg", "dtheta_mae_deg"),
            ("domega_abs_mean", "domega_abs_mean"), ("in_view", "in_view_fraction"))
    for k in range(len(conds)):
        mine = [r for j, r in runs if j == k]
        if mine:
            per[str(k)] = {a: round(sum(r[b] for r in mine) / len(mine), 5) for a, b in keys}
    return {"score": float(sum(r["reward_mean"] for _, r in runs) / len(runs)),
            "dtheta_mae_deg": float(sum(r["dtheta_mae_deg"] for _, r in runs) / len(runs)),
            "conditions": per}


def validation_reward(policy: Any, worlds: list[Any], steps: int,
                      navigator_factory: Any = None,
                      configs: list[tuple[Any, bool]] | None = None,
                      paired: bool = False) -> float:
    """Mean training reward per step of the deterministic ``policy`` on ``worlds``.

    The ``score`` of :func:`validation_score` (same arguments).
    """
    return validation_score(policy, worlds, steps, navigator_factory, configs, paired)["score"]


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
