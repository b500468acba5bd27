"""Closed-loop check of a heading controller: the yaw task on given scenarios, ground truth.

The loop is the training task's (:class:`rldwa.rl.env.YawTask`): omnidirectional drive, the
Navigator plans ``(vx, vy)`` toward the person's **true** position, the heading controller gives
omega from ``[d, dtheta, omega_prev]`` (and the scan). It runs each scenario from its own start
until the simulator's end of run. This is the quality gate of the trained policy, not the full
evaluation framework (:mod:`rldwa.eval`).

Figures per run: ``dtheta_mae_deg`` (mean |dtheta| over the steps, deg; the name of
metrics.py, where ``dtheta_mean_deg`` is the signed mean), ``domega_abs_mean``
(mean |omega_k - omega_{k-1}|, rad/s per step), ``in_view_fraction``, ``reward_mean`` (the
training reward per step), ``collisions``, ``steps``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from rldwa.config import Config
from rldwa.control.heading import HeadingController, HeadingInput
from rldwa.rl.yaw_task import NavigatorFactory, YawTask, yaw_reward
from rldwa.world.registry import load_scenario
from rldwa.world.scenario import Scenario

PAPER_SCENARIOS = ("s1-u-path", "s2-narrow", "s3-clutter", "s4-wall")


def run_heading(
    controller: HeadingController,
    scenario: Scenario,
    config: Config | None = None,
    seed: int = 0,
    navigator_factory: NavigatorFactory | None = None,
    max_steps: int | None = None,
    perceive: bool = False,
) -> dict[str, float]:
    """One closed-loop run of ``controller`` on ``scenario``; returns the run's figures.

    ``perceive``: the controller sees the person estimate (:class:`~rldwa.rl.env.YawTask`),
    the figures stay on ground truth.
    """
    cfg = config or Config()
    task = YawTask(scenario, cfg, np.random.default_rng(seed), navigator_factory, perceive)
    s = task.reset(rng=np.random.default_rng(seed))
    controller.reset()
    dth, dom, view, rew = [], [], [], []
    collisions = 0
    prev = 0.0
    steps = 0
    limit = max_steps if max_steps is not None else 10**9
    while not task.done and steps < limit:
        if perceive:
            inp = HeadingInput(s.seen_d, s.seen_dtheta, prev, s.scan, s.los_rate, s.seen_age,
                               s.omega_odom, s.placement_yaw, s.ff_rate)
        else:
            inp = HeadingInput(s.d, s.dtheta, prev, s.scan, s.los_rate, 0.0, s.omega_odom,
                               0.0, s.ff_rate)
        omega = float(controller(inp))
        s = task.step(omega)
        dth.append(abs(s.dtheta))
        dom.append(abs(omega - prev))
        view.append(s.in_view)
        rew.append(yaw_reward(s.dtheta, prev, omega))
        collisions += int(s.collided)
        prev = omega
        steps += 1
    return {
        "dtheta_mae_deg": math.degrees(float(np.mean(dth))) if dth else float("nan"),
        "domega_abs_mean": float(np.mean(dom)) if dom else float("nan"),
        "in_view_fraction": float(np.mean(view)) if view else float("nan"),
        "reward_mean": float(np.mean(rew)) if rew else float("nan"),
        "collisions": float(collisions),
        "steps": float(steps),
    }


def evaluate_heading(
    controllers: Mapping[str, HeadingController],
    scenarios: Iterable[str | Scenario] = PAPER_SCENARIOS,
    config: Config | None = None,
    seeds: Iterable[int] = (0,),
    navigator_factory: NavigatorFactory | None = None,
    perceive: bool = False,
) -> dict[str, Any]:
    """Run every controller on every scenario and seed (``perceive``: see :func:`run_heading`).

    Returns
    -------
    dict
        ``runs``: one dict per (controller, scenario, seed) with :func:`run_heading`'s figures;
        ``summary``: per controller, the mean of each figure over all runs (and per scenario
        under ``per_scenario``).
    """
    loaded = [load_scenario(s) if isinstance(s, str) else s for s in scenarios]
    seeds = list(seeds)
    runs = []
    for name, ctrl in controllers.items():
        for sc in loaded:
            for seed in seeds:
                r = run_heading(ctrl, sc, config, seed, navigator_factory,
                                perceive=perceive)
                runs.append({"controller": name, "scenario": sc.name, "seed": seed, **r})
    summary: dict[str, Any] = {}
    keys = ("dtheta_mae_deg", "domega_abs_mean", "in_view_fraction", "reward_mean", "collisions",
            "steps")
    for name in controllers:
        mine = [r for r in runs if r["controller"] == name]
        summary[name] = {k: float(np.mean([r[k] for r in mine])) for k in keys}
        summary[name]["per_scenario"] = {
            sc.name: {k: float(np.mean([r[k] for r in mine if r["scenario"] == sc.name]))
                      for k in keys}
            for sc in loaded
        }
    return {"runs": runs, "summary": summary}


def format_summary(result: Mapping[str, Any]) -> str:
    """A small text table of :func:`evaluate_heading`'s summary."""
    lines = [f"{'controller':<12s} {'|dtheta| deg':>12s} {'|domega|':>9s} {'in view':>8s} "
             f"{'reward':>7s} {'coll.':>6s}"]
    for name, s in result["summary"].items():
        lines.append(f"{name:<12s} {s['dtheta_mae_deg']:12.2f} {s['domega_abs_mean']:9.4f} "
                     f"{s['in_view_fraction']:8.3f} {s['reward_mean']:7.3f} {s['collisions']:6.1f}")
    return "\n".join(lines)
