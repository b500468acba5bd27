"""Issue 10's acceptance figures on seeded random apartments (and the home scenarios).

Runs, for every seed ``S`` in ``--seeds A B`` and every controller, what ``rldwa evaluate
--scenario random --seed S --runs 1 --controller C --profile P`` runs (a new apartment per
seed, with turn-backs and 0-2 wandering others; the scripted person), prints one line per run
(contacts, final distance, switches per crossings, final mode and reason) and then one table row
per controller: runs with a wall collision, runs with person contact, runs ending within 1.5 m of
the person, target switches per crossing. ``--homes`` adds h1-h4 (seed 0) as separate rows.
The slow test ``tests/eval/test_home_scenarios.py::test_500_random_apartments`` asserts the same
figures on 500 apartments::

    python benchmarks/apartments.py --seeds 0 32 --controllers omni-rl omni-p diff --homes
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from tqdm import tqdm

from rldwa.config import load_config
from rldwa.eval.runner import run_episode
from rldwa.world.registry import load_scenario

HOME = ("h1-corridor-turn-back", "h2-walk-past", "h3-crossing", "h4-door-and-back")
#: Ending within this distance of the person counts as "ended near", m (issue 10).
NEAR = 1.5


def summary(rows: list[Any]) -> dict[str, Any]:
    """Counts over runs' :class:`~rldwa.eval.metrics.RunMetrics`."""
    return {
        "runs": len(rows),
        "wall": sum(m.wall_collisions > 0 for m in rows),
        "contact": sum(m.person_contacts > 0 for m in rows),
        "near": sum(m.final_person_distance_m <= NEAR for m in rows),
        "switches": sum(m.target_switches for m in rows),
        "crossings": sum(m.crossings for m in rows),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", nargs=2, type=int, default=[0, 32], metavar=("FIRST", "END"))
    ap.add_argument("--controllers", nargs="+", default=["omni-rl"])
    ap.add_argument("--profile", choices=("ideal", "real"), default="real")
    ap.add_argument("--homes", action="store_true", help="also h1-h4, seed 0")
    ap.add_argument("--json", help="write the per-run metrics and the rows here")
    args = ap.parse_args(argv)
    cfg = load_config({}, profile=args.profile)
    jobs = [("random", s) for s in range(*args.seeds)]
    if args.homes:
        jobs += [(h, 0) for h in HOME]
    runs: list[Any] = []
    for name, seed in tqdm(jobs, desc="apartments", file=sys.stderr):
        scenario = load_scenario(name, seed=seed)
        for c in args.controllers:
            m = run_episode(scenario, c, seed, cfg).metrics
            runs.append(m)
            tqdm.write(f"{name}-{seed:<3d} {c:8s} contact={m.person_contacts:<3d} "
                       f"wall={m.wall_collisions} end={m.final_person_distance_m:5.2f} m "
                       f"switch={m.target_switches}/{m.crossings} [{m.final_mode}] "
                       f"{m.final_reason[:60]}", file=sys.stdout)
    rows = []
    print("\n| controller | set | runs | wall | contact | ended within 1.5 m "
          "| switches / crossings |")
    print("|---|---|---|---|---|---|---|")
    for c in args.controllers:
        for label, keep in (("random", lambda m: m.scenario.startswith("random")),
                            ("h1-h4", lambda m: not m.scenario.startswith("random"))):
            sel = [m for m in runs if m.controller == c and keep(m)]
            if not sel:
                continue
            s = summary(sel)
            rows.append({"controller": c, "set": label, **s})
            print(f"| {c} | {label} | {s['runs']} | {s['wall']} | {s['contact']} | {s['near']} "
                  f"({100 * s['near'] / s['runs']:.1f} %) | {s['switches']} / {s['crossings']} |")
    if args.json:
        from dataclasses import asdict

        from rldwa.atomic import atomic_write_text

        atomic_write_text(args.json, json.dumps(
            {"rows": rows, "runs": [asdict(m) for m in runs]}, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
