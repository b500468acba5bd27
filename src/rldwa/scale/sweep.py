"""Sweeps on Ray: training seeds, evaluation episodes, baseline gains (``rldwa sweep``).

* :func:`sweep_train` -- one training run per seed as a Ray task, each in its own folder
  ``OUT/seed_<k>``. A task that starts where a checkpoint exists resumes from it (``rldwa train
  --resume`` semantics), so a worker lost mid-run is retried by Ray and continues, not restarts
  (the folder must be on storage every node sees; on one machine it is). The policies' quality
  (the card's closed-loop check) goes into one table across seeds -- mean, standard deviation and
  the 95 % confidence interval of the mean (Student t) -- and the best policy is exported with
  its card to ``OUT/best``.
* :func:`sweep_evaluate` -- :func:`rldwa.eval.runner.evaluate` with its runs spread over the
  cluster: the same task function with the same seeds, so the metrics equal a local run's.
* :func:`sweep_gains` -- a grid over config keys (DWA critic weights, ...) for a baseline
  controller, every (grid point, scenario, run) one plain Ray task. A grid of deterministic,
  equally long evaluations has nothing for Ray Tune's schedulers or searchers to prune, and
  ``ray[tune]`` would add pandas and pyarrow to the extra, so plain tasks it is.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import socket
import statistics
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rldwa.atomic import atomic_write_text
from rldwa.errors import RldwaError
from rldwa.scale.cluster import connect, ray_map

#: The per-seed quality columns of the training table (key in the row, label).
QUALITY = (("dtheta_mae_deg", "mean abs dtheta deg, ground truth"),
           ("dtheta_mae_profile_deg", "mean abs dtheta deg, profile"),
           ("dtheta_mae_latest_deg", "mean abs dtheta deg, latest@0.2s"),
           ("domega_abs_mean", "mean abs d omega rad/s"), ("val_reward", "validation reward"))


def card_quality(card: Mapping[str, Any]) -> dict[str, float | None]:
    """The quality columns of one policy card's closed-loop check.

    ``dtheta_mae_deg`` and ``domega_abs_mean``: the check on the ground-truth bearing; with a
    policy trained on the perceived estimate, ``dtheta_mae_profile_deg`` (the training profile's
    own placement) and ``dtheta_mae_latest_deg`` (the latest pose at 0.2 s latency) from the
    card's ``evaluation.perceived.checks`` (None where the card has no such check).
    """
    ev = card.get("evaluation", {}) or {}
    sac = ev.get("summary", {}).get("sac", {})
    checks = (ev.get("perceived") or {}).get("checks", {}) or {}

    def mae(name: str) -> float | None:
        return checks.get(name, {}).get("summary", {}).get("sac", {}).get("dtheta_mae_deg")

    return {"dtheta_mae_deg": sac.get("dtheta_mae_deg"),
            "dtheta_mae_profile_deg": mae("profile"), "dtheta_mae_latest_deg": mae("latest@0.2s"),
            "domega_abs_mean": sac.get("domega_abs_mean"),
            "val_reward": card.get("selection", {}).get("reward")}


def parse_seeds(text: str) -> list[int]:
    """``"0-7"``, ``"0,3,5"`` or ``"0-3,8"`` -> sorted unique seeds."""
    seeds: set[int] = set()
    try:
        for part in str(text).split(","):
            part = part.strip()
            a, dash, b = part.partition("-")
            lo, hi = int(a), int(b) if dash else int(a)
            if lo < 0 or hi < lo:
                raise ValueError
            seeds.update(range(lo, hi + 1))
    except ValueError:
        raise RldwaError(f"--seeds: cannot read {text!r}; use e.g. 0-7 or 0,2,5") from None
    return sorted(seeds)


# ---------------------------------------------------------------------------- statistics
def mean_std_ci(values: Sequence[float], level: float = 0.95) -> dict[str, float]:
    """Mean, sample standard deviation and the half-width of the ``level`` CI of the mean."""
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    if not v:
        return {"n": 0, "mean": math.nan, "std": math.nan, "ci95": math.nan}
    m = statistics.fmean(v)
    if len(v) < 2:
        return {"n": 1, "mean": m, "std": math.nan, "ci95": math.nan}
    from scipy import stats

    s = statistics.stdev(v)
    half = float(stats.t.ppf(0.5 + level / 2, len(v) - 1)) * s / math.sqrt(len(v))
    return {"n": len(v), "mean": m, "std": s, "ci95": half}


def seed_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """Markdown: one row per seed, then mean, std and 95 % CI of every quality column."""
    head = "| seed | steps | resumed from | wall s | " + " | ".join(q[1] for q in QUALITY) + " |"
    lines = [head, "|" + "---|" * (4 + len(QUALITY))]
    for r in rows:
        vals = " | ".join(_fmt(r.get(k)) for k, _ in QUALITY)
        lines.append(f"| {r['seed']} | {r['steps']} | {r['resumed_from']} | "
                     f"{r['wall_time_s']:.0f} | {vals} |")
    stats_ = {k: mean_std_ci([r.get(k) for r in rows]) for k, _ in QUALITY}
    for label, key in (("mean", "mean"), ("std", "std"), ("95 % CI +-", "ci95")):
        lines.append(f"| **{label}** | | | | "
                     + " | ".join(_fmt(stats_[k][key]) for k, _ in QUALITY) + " |")
    return "\n".join(lines) + "\n"


def _fmt(x: Any) -> str:
    return "" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.3f}"


# ---------------------------------------------------------------------------- training
def train_seed(spec: Mapping[str, Any]) -> dict[str, Any]:
    """One seed's training (a Ray task): resume from its folder's checkpoint if there is one.

    ``spec``: ``preset``, ``obs``, ``out``, ``seed``, ``steps`` (or None), ``evaluate``,
    ``overrides`` (preset fields), ``config``, ``randomize``, ``mirror`` (``train``'s).
    Writes ``OUT/worker.json`` (pid, host) first, so a supervisor (or a test) can find the
    process.
    """
    from rldwa.rl.train import read_state, train

    out = Path(spec["out"])
    out.mkdir(parents=True, exist_ok=True)
    state = read_state(out)
    resumed_from = int(state["steps"]) if state else 0
    atomic_write_text(out / "worker.json", json.dumps(
        {"pid": os.getpid(), "host": socket.gethostname(), "resumed_from": resumed_from}) + "\n")
    res = train(spec["preset"], obs=spec.get("obs", "latency"), out=out, seed=int(spec["seed"]),
                resume=state is not None, steps=spec.get("steps"), threads=1,
                evaluate=bool(spec.get("evaluate", True)), progress=False, tensorboard=False,
                config=spec.get("config"), randomize=bool(spec.get("randomize", False)),
                mirror=spec.get("mirror"), augment=spec.get("augment"),
                **dict(spec.get("overrides") or {}))
    if res.policy is None:
        raise RldwaError(f"seed {spec['seed']}: training was interrupted")
    card = json.loads(Path(res.policy).with_suffix(".json").read_text())
    return {"seed": int(spec["seed"]), "steps": int(res.steps),
            "wall_time_s": float(res.wall_time_s), "resumed_from": resumed_from,
            "policy": str(res.policy), **card_quality(card)}


def best_row(rows: Sequence[Mapping[str, Any]]) -> Mapping[str, Any]:
    """Least mean |dtheta| of the closed-loop check, else the highest validation reward.

    The check is the training profile's (the perceived estimate) where every row has it, else
    the ground-truth one.
    """
    for key in ("dtheta_mae_profile_deg", "dtheta_mae_deg"):
        if all(r.get(key) is not None for r in rows):
            return min(rows, key=lambda r: (r[key], r["seed"]))
    return max(rows, key=lambda r: (r.get("val_reward") or -math.inf, -r["seed"]))


def sweep_train(seeds: Sequence[int], out: str | Path, preset: str = "quick",
                obs: str = "latency", steps: int | None = None, evaluate: bool = True,
                address: str | None = None, num_cpus: int | None = None,
                max_retries: int = 3, config: Any = None, randomize: bool = False,
                mirror: bool | None = None, augment: bool | None = None,
                **overrides: Any) -> dict[str, Any]:
    """Train one policy per seed on Ray; write ``OUT/sweep.json``, ``OUT/table.md``, ``OUT/best``.

    ``obs``, ``config`` (the profile), ``randomize``, ``mirror`` and ``augment`` are
    :func:`rldwa.rl.train.train`'s; the
    CLI passes ``rldwa train``'s defaults (``latency``, ``real``, domain randomisation), so a
    sweep's seeds are the shipped policy's recipe.

    Returns the sweep record (``rows`` per seed, ``stats`` per quality column, ``best``).
    """
    from rldwa.rl.policy import NumpyPolicy
    from rldwa.rl.train import get_preset

    get_preset(preset)  # fail early on a bad name
    if not seeds:
        raise RldwaError("--seeds: no seed given")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    connect(address, num_cpus)
    specs = [{"preset": preset, "obs": obs, "out": str(out / f"seed_{s}"), "seed": s,
              "steps": steps, "evaluate": evaluate, "overrides": overrides, "config": config,
              "randomize": randomize, "mirror": mirror, "augment": augment} for s in seeds]
    rows = list(ray_map(train_seed, specs, max_retries=max_retries))
    best = best_row(rows)
    pol = NumpyPolicy.load(best["policy"])
    profile = getattr(getattr(config, "sim", None), "profile", "ideal")
    record = {"preset": preset, "obs": obs, "profile": profile, "randomize": randomize,
              "seeds": list(seeds), "rows": rows,
              "stats": {k: mean_std_ci([r.get(k) for r in rows]) for k, _ in QUALITY},
              "best": {"seed": best["seed"], "policy": str(out / "best" / "omni_yaw_sac.npz")}}
    (out / "best").mkdir(exist_ok=True)
    pol.save(out / "best" / "omni_yaw_sac.npz", {**pol.card, "sweep": {
        "seeds": list(seeds), "chosen_seed": best["seed"], "rule": "least mean |dtheta| of the "
        "card's closed-loop check under the training profile (else on the ground truth, else "
        "the best validation reward)", "stats": record["stats"]}})
    atomic_write_text(out / "table.md", seed_table(rows))
    atomic_write_text(out / "sweep.json", json.dumps(record, indent=2, default=float) + "\n")
    return record


# ---------------------------------------------------------------------------- evaluation
def sweep_evaluate(scenarios: Sequence[str], controllers: Sequence[str], runs: int,
                   seed: int = 0, policy: str | Path | None = None, config: Any = None,
                   address: str | None = None, num_cpus: int | None = None,
                   progress: bool = False) -> list[Any]:
    """:func:`rldwa.eval.runner.evaluate` with every run a Ray task (same results)."""
    from rldwa.eval.runner import evaluate

    connect(address, num_cpus)
    return evaluate(scenarios, controllers, runs, seed, config=config, policy=policy,
                    progress=progress, mapper=lambda fn, tasks: ray_map(fn, tasks))


def parse_grid(items: Sequence[str]) -> dict[str, list[float]]:
    """``["dwa.path_dist_scale=16,32,64", ...]`` -> ``{"dwa.path_dist_scale": [16, 32, 64]}``."""
    grid: dict[str, list[float]] = {}
    for item in items:
        key, sep, vals = item.partition("=")
        try:
            if not sep or "." not in key:
                raise ValueError
            grid[key.strip()] = [float(v) for v in vals.split(",") if v.strip()]
        except ValueError:
            raise RldwaError(f"--grid: cannot read {item!r}; use GROUP.KEY=V1,V2,...") from None
        if not grid[key.strip()]:
            raise RldwaError(f"--grid: {key!r} has no values")
    return grid


def _nest(point: Mapping[str, float]) -> dict[str, Any]:
    nested: dict[str, Any] = {}
    for key, value in point.items():
        group, _, name = key.partition(".")
        nested.setdefault(group, {})[name] = value
    return nested


def sweep_gains(grid: Mapping[str, Sequence[float]], scenarios: Sequence[str],
                controller: str, runs: int = 1, seed: int = 0, address: str | None = None,
                num_cpus: int | None = None, config: Any = None) -> list[dict[str, Any]]:
    """Evaluate ``controller`` at every point of ``grid`` (config keys), ranked by mean MAE.

    Returns one record per point: the overrides, the mean over its runs and scenarios of
    ``dtheta_mae_deg``, ``in_view_fraction`` and ``collisions`` (steps of wall collision or
    person contact), best first.
    """
    from rldwa.config import Config, merge_config
    from rldwa.eval.runner import _job, check_controller
    from rldwa.world.registry import load_scenario

    check_controller(controller)
    for s in scenarios:
        load_scenario(s)
    keys = list(grid)
    points = [dict(zip(keys, vals, strict=True)) for vals in itertools.product(*grid.values())]
    base = config if config is not None else Config()
    configs = [merge_config(base, _nest(p)) for p in points]  # bad keys fail here, at once
    connect(address, num_cpus)
    tasks = [(s, controller, seed + k, cfg, None, None, None)
             for cfg in configs for s in scenarios for k in range(runs)]
    metrics = [r.metrics for r in ray_map(_job, tasks)]
    per = len(scenarios) * runs
    out = []
    for i, p in enumerate(points):
        ms = metrics[i * per:(i + 1) * per]
        out.append({"overrides": p, "runs": len(ms),
                    "dtheta_mae_deg": statistics.fmean(m.dtheta_mae_deg for m in ms),
                    "in_view_fraction": statistics.fmean(m.in_view_fraction for m in ms),
                    "collisions": statistics.fmean(m.wall_collisions + m.person_contacts
                                                   for m in ms)})
    return sorted(out, key=lambda r: (r["collisions"], r["dtheta_mae_deg"]))
