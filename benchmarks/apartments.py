"""Issue 10's acceptance figures on seeded random apartments (and the home scenarios).

Runs, for every seed ``S`` in ``--seeds A B`` and every controller, what ``rldwa evaluate
--scenario random --seed S --runs 1 --controller C --profile P`` runs (a new apartment per
seed, with turn-backs and 0-2 wandering others; the scripted person), prints one line per run
(contacts, final distance, switches per crossings, final mode and reason) and then one table row
per controller: runs with a wall collision, runs with person contact, runs ending within 1.5 m of
the person, target switches per crossing. ``--homes`` adds h1-h4 (seed 0) as separate rows.
The slow test ``tests/eval/test_home_scenarios.py::test_500_random_apartments`` asserts the same
figures on 500 apartments::

    python benchmarks/apartments.py --seeds 0 32 --controllers omni-rl omni-p diff --homes --jobs 2

``--policy P.npz`` runs ``omni-rl`` with that yaw policy instead of the shipped one (a candidate).

The counts are :func:`rldwa.eval.follow_metrics.follow_summary` (one definition with the tests).
"""

from __future__ import annotations

import argparse
import json
import sys
from multiprocessing import get_context
from typing import Any

from tqdm import tqdm

from rldwa.cli_args import check_policy_arg, config_from_args, profile_args
from rldwa.config import Config
from rldwa.errors import RldwaError
from rldwa.eval.follow_metrics import NEAR_END, follow_summary
from rldwa.eval.runner import run_episode
from rldwa.world.registry import load_scenario

HOME = ("h1-corridor-turn-back", "h2-walk-past", "h3-crossing", "h4-door-and-back")


def _run(job: tuple[str, int, str, Config, str | None]) -> Any:
    name, seed, controller, cfg, policy = job
    return run_episode(load_scenario(name, seed=seed), controller, seed, cfg,
                       policy=policy).metrics


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", nargs=2, type=int, default=[0, 32], metavar=("FIRST", "END"))
    ap.add_argument("--controllers", nargs="+", default=["omni-rl"])
    ap.add_argument("--homes", action="store_true", help="also h1-h4, seed 0")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument("--json", help="write the per-run metrics and the rows here")
    ap.add_argument("--policy", help="yaw policy .npz for omni-rl (default: the shipped one)")
    profile_args(ap, "real")  # --profile, --params FILE, --set KEY=VALUE (as rldwa evaluate)
    args = ap.parse_args(argv)
    try:
        cfg = config_from_args(args)
    except RldwaError as e:
        ap.error(str(e))
    if args.jobs < 1:
        ap.error("--jobs must be >= 1")
    check_policy_arg(ap, args.policy)  # a bad file fails here, before any run
    places = [("random", s) for s in range(*args.seeds)]
    if args.homes:
        places += [(h, 0) for h in HOME]
    jobs = [(n, s, c, cfg, args.policy) for n, s in places for c in args.controllers]
    runs: list[Any] = []
    pool = get_context("spawn").Pool(args.jobs) if args.jobs > 1 else None
    try:
        results = pool.imap(_run, jobs) if pool else map(_run, jobs)
        for (name, seed, c, *_), m in tqdm(zip(jobs, results, strict=True), total=len(jobs),
                                          desc="apartments", file=sys.stderr):
            runs.append(m)
            tqdm.write(f"{name}-{seed:<3d} {c:8s} contact={m.person_contacts:<3d} "
                       f"wall={m.wall_collisions} end={m.final_person_distance_m:5.2f} m "
                       f"switch={m.target_switches}/{m.crossings} [{m.final_mode}] "
                       f"{m.final_reason[:60]}", file=sys.stdout)
    finally:
        if pool:
            pool.close()
    rows = []
    print(f"\n| controller | set | runs | wall | contact | ended within {NEAR_END} m "
          "| switches / crossings |")
    print("|---|---|---|---|---|---|---|")
    for c in args.controllers:
        for label, keep in (("random", lambda m: m.scenario.startswith("random")),
                            ("h1-h4", lambda m: not m.scenario.startswith("random"))):
            sel = [m for m in runs if m.controller == c and keep(m)]
            if not sel:
                continue
            s = follow_summary(sel)
            rows.append({"controller": c, "set": label, **s._asdict()})
            print(f"| {c} | {label} | {s.runs} | {s.wall} | {s.contact} | {s.near} "
                  f"({100 * s.near_fraction:.1f} %) | {s.switches} / {s.crossings} |")
    if args.json:
        from dataclasses import asdict

        from rldwa.atomic import atomic_write_text

        atomic_write_text(args.json, json.dumps(
            {"rows": rows, "runs": [asdict(m) for m in runs]}, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
