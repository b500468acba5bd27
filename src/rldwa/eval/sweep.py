"""Parameter sweeps of the closed-loop evaluation (``rldwa evaluate --sweep KEY=V1,V2,...``).

For every value of one configuration key (e.g. ``perception.latency_s``) the same scenarios x
controllers x seeds are run, and each controller's figures are averaged over its runs and
scenarios: exact and UWB MAE (deg), mean |d omega| between steps (rad/s, the smoothness the
paper's reward asks for; a limit cycle shows as a jump), in-view fraction, wall collisions and
person contacts.
Same seeds for every value: a latency sweep changes nothing but the latency.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rldwa.config import Config, merge_config
from rldwa.errors import ConfigError, RldwaError

FIELDS = ("dtheta_mae_deg", "dtheta_uwb_mae_deg", "mean_abs_domega", "in_view_fraction",
          "wall_collisions", "person_contacts")


def parse_assignment(text: str) -> tuple[str, Any]:
    """``"group.key=value"`` -> ``("group.key", value)`` (the value read as YAML)."""
    key, sep, value = text.partition("=")
    if not sep or "." not in key:
        raise RldwaError(f"expected GROUP.KEY=VALUE, got {text!r}")
    try:
        return key.strip(), yaml.safe_load(value)
    except yaml.YAMLError:
        raise RldwaError(f"cannot read the value in {text!r}") from None


def set_key(config: Config, key: str, value: Any) -> Config:
    """``config`` with the dotted ``key`` set to ``value`` (validated as in a parameter file)."""
    node: Any = value
    for part in reversed(key.split(".")):
        node = {part: node}
    try:
        return merge_config(config, node)
    except ConfigError as exc:
        raise RldwaError(str(exc)) from None


def parse_sweep(text: str, config: Config) -> tuple[str, list[Any]]:
    """``"group.key=v1,v2,..."`` -> the key and its values, each checked against ``config``."""
    key, sep, values = text.partition("=")
    if not sep or not values.strip():
        raise RldwaError(f"--sweep expects GROUP.KEY=V1,V2,..., got {text!r}")
    vals = [parse_assignment(f"{key}={v}")[1] for v in values.split(",")]
    for v in vals:
        set_key(config, key, v)
    return key.strip(), vals


def run_sweep(
    scenarios: Sequence[str],
    controllers: Sequence[str],
    runs: int,
    seed: int,
    config: Config,
    key: str,
    values: Sequence[Any],
    policy: str | Path | None = None,
    jobs: int = 1,
    progress: bool = True,
    gain: float | None = None,
) -> list[dict[str, Any]]:
    """One row per (value, controller): figures averaged over scenarios and runs.

    Each row also holds ``per_scenario`` (the same figures per scenario) and ``profile``.
    """
    from rldwa.eval.runner import evaluate

    rows: list[dict[str, Any]] = []
    for v in values:
        cfg = set_key(config, key, v)
        res = evaluate(scenarios, controllers, runs, seed, config=cfg, policy=policy, jobs=jobs,
                       progress=progress, gain=gain)
        for c in controllers:
            ms = [r.metrics for r in res if r.metrics.controller == c]
            row: dict[str, Any] = {"value": v, "controller": c, "profile": cfg.sim.profile,
                                   "runs": len(ms)}
            for f in FIELDS:
                row[f] = float(np.mean([getattr(m, f) for m in ms]))
            row["per_scenario"] = {
                s: {f: float(np.mean([getattr(m, f) for m in ms if m.scenario == s]))
                    for f in FIELDS}
                for s in dict.fromkeys(m.scenario for m in ms)
            }
            rows.append(row)
    return rows


def format_sweep(rows: Sequence[dict[str, Any]], key: str) -> str:
    """A Markdown table: one line per value and controller."""
    head = [key, "Controller", "MAE deg", "UWB MAE deg", "mean abs d omega rad/s", "In view",
            "Wall", "Contact"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append(
            f"| {r['value']} | {r['controller']} | {r['dtheta_mae_deg']:.2f} | "
            f"{r['dtheta_uwb_mae_deg']:.2f} | {r['mean_abs_domega']:.4f} | "
            f"{100 * r['in_view_fraction']:.1f} % | {r['wall_collisions']:.1f} | "
            f"{r['person_contacts']:.1f} |")
    return "\n".join(lines) + "\n"


def plot_sweep(rows: Sequence[dict[str, Any]], key: str, out: str | Path) -> Path:
    """MAE and mean |d omega| against the swept value, one line per controller."""
    from rldwa.eval.report import new_figure, save_figure

    fig = new_figure(8.0, 3.2, max_inches=8.0)
    ax1, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    for c in dict.fromkeys(r["controller"] for r in rows):
        rs = [r for r in rows if r["controller"] == c]
        x = [float(r["value"]) for r in rs]
        ax1.plot(x, [r["dtheta_mae_deg"] for r in rs], "o-", label=c)
        ax2.plot(x, [r["mean_abs_domega"] for r in rs], "o-", label=c)
    ax1.set_xlabel(key)
    ax1.set_ylabel("MAE dtheta [deg]")
    ax2.set_xlabel(key)
    ax2.set_ylabel("mean |d omega| [rad/s]")
    ax1.grid(alpha=0.3)
    ax2.grid(alpha=0.3)
    ax1.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, out)


def write_sweep(rows: Sequence[dict[str, Any]], key: str, json_path: Path | None = None,
                figure: Path | None = None) -> None:
    """Write the sweep's rows as JSON (``{"key", "rows"}``) and its figure, atomically."""
    from rldwa.atomic import atomic_write_text

    if json_path is not None:
        clean = json.loads(json.dumps({"key": key, "rows": list(rows)},
                                      default=_jsonable), parse_constant=lambda c: None)
        atomic_write_text(json_path, json.dumps(clean, indent=1) + "\n")
    if figure is not None:
        plot_sweep(rows, key, figure)


def _jsonable(x: Any) -> Any:
    if dataclasses.is_dataclass(x):
        return dataclasses.asdict(x)  # type: ignore[arg-type]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return str(x)


__all__ = ["format_sweep", "parse_assignment", "parse_sweep", "plot_sweep", "run_sweep",
           "set_key", "write_sweep"]
