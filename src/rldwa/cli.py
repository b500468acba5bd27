"""The ``rldwa`` command.

Every subcommand lives in a ``_cmd_*`` function (``replay`` and ``ros2`` in
:mod:`rldwa.ros2.cli`, ``track`` in :mod:`rldwa.track.cli`, ``sweep`` in :mod:`rldwa.scale.cli`;
argument types in :mod:`rldwa.cli_args`); its heavy imports happen inside it so that
``rldwa --help`` is instant. User errors (:class:`rldwa.errors.RldwaError`, bad arguments) end in
one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from rldwa.cli_args import (
    MAX_RUNS,
    check_output_dir,
    check_output_file,
    config_from_args,
    feedforward_gain,
    gain,
    jobs,
    preset_setting,
    profile_args,
    recipe_args,
    repeats,
    runs,
    seed,
    steps,
)
from rldwa.errors import RldwaError

__all__ = ["MAX_RUNS", "build_parser", "main"]


class _Parser(argparse.ArgumentParser):
    """argparse that reports errors as one line and exits 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"rldwa: error: {message}\n")
        raise SystemExit(2)


def _cmd_show(args: argparse.Namespace) -> int:
    check_output_file(args.out, "--out", (".png", ".pdf", ".svg"))
    from rldwa.eval.report import plot_scenario
    from rldwa.world.registry import load_scenario

    scenario = load_scenario(args.scenario, seed=args.seed)
    out = plot_scenario(scenario, args.out)
    print(f"wrote {out}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    check_output_file(args.json, "--json")
    from rldwa.bench import run_benchmarks, write_json

    results = run_benchmarks(only=args.only, repeats=args.repeats)
    for key, value in results.items():
        print(f"{key:>28s}: {value:.4g}" if isinstance(value, float) else f"{key:>28s}: {value}")
    if args.json:
        write_json(results, args.json)
        print(f"wrote {args.json}")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from rldwa.eval.metrics import summarise
    from rldwa.eval.report import format_table, write_report
    from rldwa.eval.runner import evaluate

    config = config_from_args(args)
    check_output_file(args.json, "--json")  # fail before the runs, not after
    check_output_dir(args.plots, "--plots")
    check_output_file(args.figure, "--figure")
    if args.sweep:
        from rldwa.eval.sweep import format_sweep, parse_sweep, run_sweep, write_sweep

        if args.bag_out is not None:
            raise RldwaError("--bag-out cannot be combined with --sweep")
        key, values = parse_sweep(args.sweep, config)
        rows = run_sweep(args.scenario, args.controller, args.runs, args.seed, config, key,
                         values, policy=args.policy, jobs=args.jobs, progress=not args.quiet,
                         gain=args.gain)
        print(format_sweep(rows, key))
        write_sweep(rows, key, json_path=args.json, figure=args.figure)
        return 0
    check_output_dir(args.bag_out, "--bag-out")
    if args.bag_out is not None:
        from rldwa.ros2.export import check_bag_out

        check_bag_out(args.bag_out, args.scenario, args.controller, args.runs, args.seed)
    results = evaluate(args.scenario, args.controller, args.runs, args.seed, config=config,
                       policy=args.policy, jobs=args.jobs, progress=not args.quiet,
                       bag_out=args.bag_out, gain=args.gain)
    if args.bag_out is not None:
        print(f"wrote {len(results)} rosbag2 (mcap) runs in {args.bag_out}")
    print(f"profile {config.sim.profile}; dtheta in degrees (MAE exact and as measured by UWB)")
    print(format_table(summarise([r.metrics for r in results])))
    write_report(results, json_path=args.json, plots=args.plots)
    return 0


PAPER_SCENARIOS = ("s1-u-path", "s2-narrow", "s3-clutter", "s4-wall")


def _cmd_demo(args: argparse.Namespace) -> int:
    from rldwa.eval.metrics import summarise
    from rldwa.eval.report import format_table, write_report
    from rldwa.eval.runner import evaluate

    config = config_from_args(args)
    check_output_dir(args.out, "--out")  # fail before the runs, not after
    results = evaluate(PAPER_SCENARIOS, ("omni-rl", "diff"), args.runs, args.seed, config=config,
                       policy=args.policy, jobs=args.jobs, progress=not args.quiet)
    print(f"profile {config.sim.profile}; dtheta in degrees (MAE exact and as measured by UWB); "
          "'Paper' columns: Table 1 of the paper (real robot, UWB ground truth)")
    print(format_table(summarise([r.metrics for r in results])))
    write_report(results, out=args.out)
    print(f"wrote {args.out / 'metrics.json'}, {args.out / 'table.md'} and "
          f"{len(PAPER_SCENARIOS) * 2} trajectory figures in {args.out}")
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    check_output_dir(args.out, "--out")
    from rldwa.rl.train import train

    result = train(args.preset, obs=args.obs, out=args.out, seed=args.seed, resume=args.resume,
                   device=args.device, steps=args.steps, threads=args.threads,
                   evaluate=not args.no_eval, progress=not args.quiet,
                   config=config_from_args(args), randomize=not args.no_randomize,
                   mirror=args.mirror, augment=args.augment, feedforward=args.feedforward,
                   **dict(args.preset_set or ()))
    if result.interrupted:
        print(f"interrupted at step {result.steps}; checkpoint {result.checkpoint} "
              f"(continue with --resume)")
        return 130
    print(f"trained {result.steps} steps in {result.wall_time_s:.0f} s; policy {result.policy}")
    ev = result.evaluation.get("summary", {})
    for name, s in ev.items():
        print(f"  {name:<13s} mean |dtheta| {s['dtheta_mae_deg']:6.2f} deg, "
              f"mean |delta omega| {s['domega_abs_mean']:.4f} rad/s, "
              f"collisions {s['collisions']:.1f}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``rldwa`` command."""
    from rldwa import __version__

    parser = _Parser(prog="rldwa", description="Person following with an omnidirectional robot "
                     "(RL-DWA): evaluation, training, tools.")
    parser.add_argument("--version", action="version", version=f"rldwa {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("show", help="draw a scenario (map, person route, robot start) to a PNG")
    p.add_argument("scenario", help="paper scenario name (s1-u-path, ...), 'random' or a YAML file")
    p.add_argument("--out", type=Path, required=True, help="output image (.png, .pdf, .svg)")
    p.add_argument("--seed", type=seed, default=0, help="seed for the 'random' scenario")
    p.set_defaults(func=_cmd_show)

    p = sub.add_parser("demo", help="the paper's evaluation: 4 scenarios x {omni-rl, diff}")
    p.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    p.add_argument("--runs", type=runs, default=7, help="runs per scenario and controller")
    p.add_argument("--seed", type=seed, default=0, help="seed of the first run")
    p.add_argument("--policy", type=Path, help="SAC policy .npz (default: the shipped one)")
    p.add_argument("--jobs", type=jobs, default=2, help="worker processes")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    profile_args(p, "real")
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser("evaluate", help="run scenarios x controllers and report the metrics")
    p.add_argument("--scenario", nargs="+", required=True, help="scenario names or YAML files")
    p.add_argument("--controller", nargs="+", default=["omni-rl", "diff"],
                   help="omni-rl, omni-p, omni-dwa, diff")
    p.add_argument("--runs", type=runs, default=7, help="runs per scenario and controller")
    p.add_argument("--seed", type=seed, default=0, help="seed of the first run")
    p.add_argument("--policy", type=Path, help="SAC policy .npz (default: the shipped one)")
    p.add_argument("--json", type=Path, help="write metrics.json here")
    p.add_argument("--plots", type=Path, help="write one trajectory figure per run here")
    p.add_argument("--bag-out", type=Path, help="write each run here as a rosbag2 (mcap) for "
                   "Foxglove / RViz / rldwa replay")
    p.add_argument("--jobs", type=jobs, default=1, help="worker processes")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--gain", type=gain, help="omni-p's proportional gain, 1/s (default 1.3)")
    p.add_argument("--sweep", metavar="KEY=V1,V2,...",
                   help="repeat the evaluation for each value of one parameter "
                   "(e.g. perception.latency_s=0,0.05,0.1); prints MAE and mean |d omega| "
                   "per value")
    p.add_argument("--figure", type=Path,
                   help="with --sweep: write its figure here (.png/.pdf/.svg)")
    profile_args(p, "real")
    p.set_defaults(func=_cmd_evaluate)

    p = sub.add_parser("train", help="train the SAC yaw policy (checkpoints, resume, export)")
    p.add_argument("--preset", choices=("paper", "quick"), default="quick",
                   help="paper: 3300 episodes x 300 steps; quick: minutes on a CPU")
    recipe_args(p, None)
    p.add_argument("--out", type=Path, default=Path("runs/yaw"), help="output folder")
    p.add_argument("--seed", type=seed, default=0, help="seed of torch, env and exploration")
    p.add_argument("--resume", action="store_true", help="continue from OUT's latest checkpoint")
    p.add_argument("--device", default="cpu", help="cpu or cuda")
    p.add_argument("--steps", type=steps, help="override the preset's total environment steps")
    p.add_argument("--threads", type=jobs, help="override the preset's torch threads")
    p.add_argument("--no-eval", action="store_true", help="skip the closed-loop check at the end")
    p.add_argument("--feedforward", type=feedforward_gain, default=None, metavar="GAIN",
                   help="train a residual policy, omega = clip(GAIN ff_rate + pi(o)), with "
                   "ff_rate the line-of-sight rate (the robot's own part only when the "
                   "placement is not at the capture stamp); card inference.feedforward "
                   "(default 0: the actor is the whole command; with --resume: the "
                   "checkpoint's)")
    p.add_argument("--preset-set", action="append", type=preset_setting, metavar="FIELD=VALUE",
                   help="replace one preset field (repeatable), e.g. val_worlds=24, "
                   "val_score=reward, val_conditions=profile,latest@0.2s")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    profile_args(p, "real")
    p.set_defaults(func=_cmd_train)

    from rldwa.ros2.cli import add_ros2_parsers

    add_ros2_parsers(sub)
    from rldwa.track.cli import add_track_parser

    add_track_parser(sub)
    from rldwa.scale.cli import add_sweep_parser

    add_sweep_parser(sub, jobs, steps, runs, seed)

    p = sub.add_parser("bench", help="measure the speed of the hot paths (medians)")
    p.add_argument("--json", type=Path, help="write the results to this JSON file")
    p.add_argument("--only", nargs="+", help="run only these benchmarks")
    p.add_argument("--repeats", type=repeats, default=5, help="repeated runs per figure (median)")
    p.set_defaults(func=_cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse ``argv`` and run the subcommand; returns the exit code."""
    import logging
    import warnings

    if not sys.warnoptions:  # matplotlib reports an unwritable config folder through logging
        logging.getLogger("matplotlib").setLevel(logging.ERROR)
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():
            if not sys.warnoptions:  # one line per error; warnings with python -W or
                warnings.simplefilter("ignore")  # PYTHONWARNINGS only
            return int(args.func(args) or 0)
    except RldwaError as exc:
        sys.stderr.write(f"rldwa: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("rldwa: interrupted\n")
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
