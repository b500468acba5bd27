"""The ``rldwa sweep`` subcommand (Ray; the ``scale`` extra): its parser and its command."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

from rldwa.cli_args import profile_args, recipe_args


def cmd_sweep(args: argparse.Namespace) -> int:
    from rldwa.scale.cluster import import_ray

    import_ray()  # fail first, in one line, without Ray
    from rldwa.cli_args import config_from_args
    from rldwa.scale import sweep

    config = config_from_args(args)
    if args.what == "train":
        rec = sweep.sweep_train(sweep.parse_seeds(args.seeds), args.out, preset=args.preset,
                                obs=args.obs, steps=args.steps, evaluate=not args.no_eval,
                                address=args.address, num_cpus=args.num_cpus, config=config,
                                randomize=not args.no_randomize, mirror=args.mirror,
                                augment=args.augment)
        print((args.out / "table.md").read_text(), end="")
        print(f"best: seed {rec['best']['seed']} -> {rec['best']['policy']}")
        return 0
    if args.what == "evaluate":
        from rldwa.atomic import check_writable_dir
        from rldwa.eval.metrics import summarise
        from rldwa.eval.report import format_table, write_report

        for folder in (args.json.parent if args.json else None, args.plots):
            if folder is not None:
                check_writable_dir(folder)
        results = sweep.sweep_evaluate(args.scenario, args.controller, args.runs, args.seed,
                                       policy=args.policy, config=config, address=args.address,
                                       num_cpus=args.num_cpus, progress=not args.quiet)
        print(f"profile {config.sim.profile}; dtheta in degrees (MAE exact and as measured by UWB)")
        print(format_table(summarise([r.metrics for r in results])))
        write_report(results, json_path=args.json, plots=args.plots)
        return 0
    rows = sweep.sweep_gains(sweep.parse_grid(args.grid), args.scenario, args.controller,
                             args.runs, args.seed, address=args.address, num_cpus=args.num_cpus,
                             config=config)
    print(f"profile {config.sim.profile}")
    print("| overrides | runs | MAE deg | in view | collisions |\n|---|---|---|---|---|")
    for r in rows:
        ov = ", ".join(f"{k}={v:g}" for k, v in r["overrides"].items())
        print(f"| {ov} | {r['runs']} | {r['dtheta_mae_deg']:.2f} | "
              f"{100 * r['in_view_fraction']:.1f} % | {r['collisions']:.1f} |")
    if args.json:
        import json

        from rldwa.atomic import atomic_write_text

        atomic_write_text(args.json, json.dumps(rows, indent=2) + "\n")
    return 0


def add_sweep_parser(sub: argparse._SubParsersAction, _jobs: Callable[[str], int],
                     _steps: Callable[[str], int], _runs: Callable[[str], int],
                     _seed: Callable[[str], int]) -> None:
    """Add ``rldwa sweep train|evaluate|gains`` to the subcommands ``sub`` (the argument types
    are the main parser's, so errors read the same)."""
    p = sub.add_parser("sweep", help="sweeps on Ray: train seeds, evaluate, baseline gains "
                       "(the 'scale' extra)")
    sw = p.add_subparsers(dest="what", required=True, parser_class=type(p))
    for name, helptext in (("train", "one training run per seed, resumable; table across seeds"),
                           ("evaluate", "evaluate with the runs spread over the cluster"),
                           ("gains", "grid over config keys for a baseline controller")):
        q = sw.add_parser(name, help=helptext)
        q.add_argument("--address", help="Ray cluster: auto or ray://host:port "
                       "(default: a local Ray on this machine's cores)")
        q.add_argument("--num-cpus", type=_jobs, help="CPUs of the local Ray (default: all)")
        q.set_defaults(func=cmd_sweep)
        profile_args(q, "real")
        if name == "train":
            q.add_argument("--seeds", default="0-7", help="e.g. 0-7 or 0,3,5")
            q.add_argument("--preset", choices=("paper", "quick"), default="quick")
            recipe_args(q, "latency")
            q.add_argument("--out", type=Path, default=Path("runs/sweep"),
                           help="output folder (seed_<k>/, table.md, sweep.json, best/)")
            q.add_argument("--steps", type=_steps, help="override the preset's total steps")
            q.add_argument("--no-eval", action="store_true",
                           help="skip each policy's closed-loop check (rank by validation)")
            continue
        q.add_argument("--scenario", nargs="+", required=True, help="scenario names or files")
        q.add_argument("--runs", type=_runs, default=7 if name == "evaluate" else 1,
                       help="runs per scenario and controller")
        q.add_argument("--seed", type=_seed, default=0, help="seed of the first run")
        q.add_argument("--json", type=Path, help="write the results (metrics.json) here")
        if name == "evaluate":
            q.add_argument("--controller", nargs="+", default=["omni-rl", "diff"],
                           help="omni-rl, omni-p, omni-dwa, diff")
            q.add_argument("--policy", type=Path, help="SAC policy .npz (default: shipped)")
            q.add_argument("--plots", type=Path, help="write one trajectory figure per run here")
            q.add_argument("--quiet", action="store_true", help="no progress bar")
        else:
            q.add_argument("--controller", default="omni-dwa", help="the baseline to tune")
            q.add_argument("--grid", nargs="+", required=True,
                           help="GROUP.KEY=V1,V2,... e.g. dwa.heading_align_scale=16,32,64")
