"""The ``rldwa`` command.

Every subcommand lives in a ``_cmd_*`` function; its heavy imports happen inside it so that
``rldwa --help`` is instant. User errors (:class:`rldwa.errors.RldwaError`, bad arguments) end in
one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from rldwa.errors import RldwaError


class _Parser(argparse.ArgumentParser):
    """argparse that reports errors as one line and exits 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"rldwa: error: {message}\n")
        raise SystemExit(2)


def _cmd_show(args: argparse.Namespace) -> int:
    _check_output_file(args.out, "--out", (".png", ".pdf", ".svg"))
    from rldwa.eval.report import plot_scenario
    from rldwa.world.registry import load_scenario

    scenario = load_scenario(args.scenario, seed=args.seed)
    out = plot_scenario(scenario, args.out)
    print(f"wrote {out}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    _check_output_file(args.json, "--json")
    from rldwa.bench import run_benchmarks, write_json

    results = run_benchmarks(only=args.only, repeats=args.repeats)
    for key, value in results.items():
        print(f"{key:>28s}: {value:.4g}" if isinstance(value, float) else f"{key:>28s}: {value}")
    if args.json:
        write_json(results, args.json)
        print(f"wrote {args.json}")
    return 0


def _config(args: argparse.Namespace):
    """The run's Config: ``--profile`` and ``--params FILE``, then every ``--set KEY=VALUE``."""
    from rldwa.config import file_profile, load_config, read_params
    from rldwa.eval.sweep import parse_assignment, set_key

    data = read_params(args.params) if args.params else {}
    profile = args.profile or file_profile(data) or args.default_profile
    cfg = load_config(data, profile=profile)
    for item in getattr(args, "set", None) or []:
        key, value = parse_assignment(item)
        cfg = set_key(cfg, key, value)
    return cfg


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from rldwa.eval.metrics import summarise
    from rldwa.eval.report import format_table, write_report
    from rldwa.eval.runner import evaluate

    config = _config(args)
    _check_output_file(args.json, "--json")  # fail before the runs, not after
    _check_output_dir(args.plots, "--plots")
    _check_output_file(args.figure, "--figure")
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
    _check_output_dir(args.bag_out, "--bag-out")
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

    config = _config(args)
    _check_output_dir(args.out, "--out")  # fail before the runs, not after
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
    _check_output_dir(args.out, "--out")
    from rldwa.rl.train import train

    result = train(args.preset, obs=args.obs, out=args.out, seed=args.seed, resume=args.resume,
                   device=args.device, steps=args.steps, threads=args.threads,
                   evaluate=not args.no_eval, progress=not args.quiet, config=_config(args),
                   randomize=not args.no_randomize)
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


ALL_STOPPED = 3  # rldwa replay: every tick stopped (output still written)


def _pose_arg(value: str) -> tuple[float, float, float]:
    import math

    parts = value.replace(" ", "").split(",")
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        vals = ()
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"expected X,Y,THETA (m, m, rad), got {value!r}")
    return vals  # type: ignore[return-value]


def _cmd_replay(args: argparse.Namespace) -> int:
    import time

    from rldwa.control.controllers import check_controller
    from rldwa.geometry import Pose2D
    from rldwa.ros2.core import FrameNames
    from rldwa.ros2.node import extent_grid, load_map, make_follower
    from rldwa.ros2.replay import (
        MAP_MARGIN,
        OPEN_LOOP,
        check_frames,
        parse_remap,
        read_bag,
        records_to_csv,
        replay_messages,
        stamp_hint,
        summarise,
        write_records,
    )

    _check_output_file(args.out, "--out", (".csv", ".json"))
    check_controller(args.controller)
    remap = parse_remap(args.remap)
    grid = load_map(args.map)
    messages = read_bag(args.bag, restamp=args.restamp, remap=remap)
    notes: list[str] = []
    if grid is None and messages.grid is not None:
        grid = messages.grid
        notes.append("planning on the bag's /map (frame map)")
    world = args.world_frame or ("map" if grid is not None else "odom")
    frames = FrameNames(world, args.odom_frame or "", args.base_frame or "")
    pose = Pose2D(*args.initial_pose) if args.initial_pose else None
    check_frames(messages, frames, pose)
    if grid is None:
        grid = extent_grid(messages.positions(), margin=MAP_MARGIN)
    follower = make_follower(grid, args.controller, args.policy, args.params)
    if messages.counts["person"] == 0:
        notes.append("the bag has no person topic (/person): the person is never seen")
    if messages.counts["odom"] == 0:
        notes.append("the bag has no odometry (/odom): the robot stands still at the odom origin")
    t0 = time.perf_counter()
    records = replay_messages(messages, follower, frames=frames, initial_pose=pose, notices=notes)
    wall = time.perf_counter() - t0
    hint = stamp_hint(messages, args.restamp)
    if args.out is None:
        sys.stdout.write(records_to_csv(records))
    else:
        meta = {"bag": [str(b) for b in args.bag], "controller": args.controller, "rate_hz": 20.0,
                "map": str(args.map) if args.map else None, "restamp": bool(args.restamp),
                "remap": remap, "messages": messages.counts}
        write_records(records, args.out, meta)
    log = sys.stdout if args.out is not None else sys.stderr
    modes = {m: sum(r.mode == m for r in records) for m in ("follow", "search", "stop")}
    print(f"replayed {len(records)} ticks ({messages.end - messages.start:.1f} s of bag, "
          f"{messages.counts}) in {wall:.2f} s ({len(records) / max(wall, 1e-9):.0f} ticks/s): "
          + ", ".join(f"{m} {n}" for m, n in modes.items()), file=log)
    for mode, why, n in summarise(records)[:8]:
        print(f"  {mode}: {why or '(ok)'} ({n} ticks)", file=log)
    for note in [*notes, hint, OPEN_LOOP]:
        if note:
            print(f"  note: {note}", file=log)
    if args.out is not None:
        print(f"wrote {args.out}", file=log)
    if records and modes["stop"] == len(records):
        top = summarise(records)[0][1]
        sys.stderr.write(f"rldwa: warning: every one of the {len(records)} ticks stopped "
                         f"({top}){'; ' + hint if hint else ''} (exit code {ALL_STOPPED})\n")
        return ALL_STOPPED
    return 0


def _cmd_ros2(args: argparse.Namespace) -> int:
    from rldwa.ros2.node import import_rclpy, run_node

    if args.params is not None:  # check the file before needing ROS
        from rldwa.ros2.params import load_ros_params, node_settings

        node_settings(load_ros_params(args.params))
    import_rclpy()  # fail first, in one line, without ROS
    ros_args = ["--ros-args", *args.ros_args] if args.ros_args else []
    return run_node(args.map, args.controller, args.policy, args.config, ros_args,
                    params=args.params)


def _bounded_int(lo: int, hi: int) -> Callable[[str], int]:
    def parse(value: str) -> int:
        try:
            n = int(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid int value: {value[:40]!r}") from None
        if not lo <= n <= hi:
            raise argparse.ArgumentTypeError(f"must lie in [{lo}, {hi}], got {n}")
        return n

    parse.__name__ = "integer"
    return parse


#: Bounds of the count arguments (checked before any work; a task list is built up front).
MAX_RUNS = 10_000
MAX_JOBS = 256
_jobs = _bounded_int(1, MAX_JOBS)
_runs = _bounded_int(1, MAX_RUNS)
_seed = _bounded_int(0, 2**32 - 1)
_steps = _bounded_int(1, 10**9)
_repeats = _bounded_int(1, 1000)


def _check_output_file(path: Path | None, flag: str, suffixes: tuple[str, ...] = ()) -> None:
    """Fail before any work when ``path`` cannot become an output file."""
    if path is None:
        return
    from rldwa.atomic import check_can_create

    if suffixes and path.suffix.lower() not in suffixes:
        raise RldwaError(f"{flag} must end in {' or '.join(suffixes)}, got "
                         f"{path.suffix or 'no suffix'!r} ({path})")
    if path.is_dir():
        raise RldwaError(f"{flag} {path} is a folder, not a file")
    if path.exists() and not path.is_file():
        raise RldwaError(f"{flag} {path} is not a regular file")
    check_can_create(path, flag)


def _check_output_dir(path: Path | None, flag: str) -> None:
    if path is None:
        return
    from rldwa.atomic import check_can_create

    if path.exists() and not path.is_dir():
        raise RldwaError(f"{flag} {path} exists and is not a folder")
    check_can_create(path, flag)


def _gain(value: str) -> float:
    import math

    try:
        g = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {value!r}") from None
    if not (math.isfinite(g) and g > 0):
        raise argparse.ArgumentTypeError("must be a positive number")
    return g


def _profile_args(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument("--profile", choices=("ideal", "real"), default=None,
                   help=f"sensing and actuation profile (default: the --params file's "
                   f"sim.profile, else {default})")
    p.add_argument("--params", type=Path, help="rldwa parameter YAML (merged over the profile)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override one parameter, e.g. perception.sync=latest (repeatable)")
    p.set_defaults(default_profile=default)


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
    p.add_argument("--seed", type=_seed, default=0, help="seed for the 'random' scenario")
    p.set_defaults(func=_cmd_show)

    p = sub.add_parser("demo", help="the paper's evaluation: 4 scenarios x {omni-rl, diff}")
    p.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    p.add_argument("--runs", type=_runs, default=7, help="runs per scenario and controller")
    p.add_argument("--seed", type=_seed, default=0, help="seed of the first run")
    p.add_argument("--policy", type=Path, help="SAC policy .npz (default: the shipped one)")
    p.add_argument("--jobs", type=_jobs, default=2, help="worker processes")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _profile_args(p, "real")
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser("evaluate", help="run scenarios x controllers and report the metrics")
    p.add_argument("--scenario", nargs="+", required=True, help="scenario names or YAML files")
    p.add_argument("--controller", nargs="+", default=["omni-rl", "diff"],
                   help="omni-rl, omni-p, omni-dwa, diff")
    p.add_argument("--runs", type=_runs, default=7, help="runs per scenario and controller")
    p.add_argument("--seed", type=_seed, default=0, help="seed of the first run")
    p.add_argument("--policy", type=Path, help="SAC policy .npz (default: the shipped one)")
    p.add_argument("--json", type=Path, help="write metrics.json here")
    p.add_argument("--plots", type=Path, help="write one trajectory figure per run here")
    p.add_argument("--bag-out", type=Path, help="write each run here as a rosbag2 (mcap) for "
                   "Foxglove / RViz / rldwa replay")
    p.add_argument("--jobs", type=_jobs, default=1, help="worker processes")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--gain", type=_gain, help="omni-p's proportional gain, 1/s (default 1.3)")
    p.add_argument("--sweep", metavar="KEY=V1,V2,...",
                   help="repeat the evaluation for each value of one parameter "
                   "(e.g. perception.latency_s=0,0.05,0.1); prints MAE and mean |d omega| "
                   "per value")
    p.add_argument("--figure", type=Path,
                   help="with --sweep: write its figure here (.png/.pdf/.svg)")
    _profile_args(p, "real")
    p.set_defaults(func=_cmd_evaluate)

    p = sub.add_parser("train", help="train the SAC yaw policy (checkpoints, resume, export)")
    p.add_argument("--preset", choices=("paper", "quick"), default="quick",
                   help="paper: 3300 episodes x 300 steps; quick: minutes on a CPU")
    p.add_argument("--obs", choices=("paper", "lidar36", "delay", "latency"), default="paper",
                   help="observation: [d, dtheta, omega_prev], 36 LiDAR sectors + those 3, "
                   "those 3 + five earlier commands + the line-of-sight rate + age (delay), or "
                   "those 3 + odometry yaw rate + placement yaw + age (latency)")
    p.add_argument("--out", type=Path, default=Path("runs/yaw"), help="output folder")
    p.add_argument("--seed", type=_seed, default=0, help="seed of torch, env and exploration")
    p.add_argument("--resume", action="store_true", help="continue from OUT's latest checkpoint")
    p.add_argument("--device", default="cpu", help="cpu or cuda")
    p.add_argument("--steps", type=_steps, help="override the preset's total environment steps")
    p.add_argument("--threads", type=_jobs, help="override the preset's torch threads")
    p.add_argument("--no-eval", action="store_true", help="skip the closed-loop check at the end")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--no-randomize", action="store_true",
                   help="train on the profile's values only (no domain randomisation)")
    _profile_args(p, "real")
    p.set_defaults(func=_cmd_train)

    p = sub.add_parser("replay", help="replay a rosbag2 through the follower (commands out)",
                       description="Replay a recording through the follower (open loop). Exit "
                       "code 0; 2 on bad input; 3 when every tick stopped (the output is "
                       "still written).")
    p.add_argument("bag", type=Path, nargs="+", help="rosbag2 folder or file (sqlite3 or mcap) "
                   "or ROS 1 .bag with /scan and optionally /odom, /person, /tf, /tf_static; "
                   "several are merged (a recording plus a person track)")
    p.add_argument("--map", type=Path, help="map_server YAML (default: the bag's /map if any, "
                   "else free space around the odometry; the DWA avoids the scan's obstacles)")
    p.add_argument("--controller", default="omni-rl", help="omni-rl, omni-p, omni-dwa, diff")
    p.add_argument("--policy", type=Path, help="SAC policy .npz (default: the shipped one)")
    p.add_argument("--params", type=Path, help="rldwa parameter YAML (config overrides)")
    p.add_argument("--out", type=Path, help="write the commands here (.csv or .json); "
                   "default: CSV on stdout")
    p.add_argument("--restamp", action="store_true",
                   help="use the recording times as stamps (headers on another clock)")
    p.add_argument("--remap", nargs="+", action="extend", default=[], metavar="OLD:=NEW",
                   help="read bag topic OLD as NEW, as ros2 bag play does (/right_scan:=/scan)")
    p.add_argument("--initial-pose", type=_pose_arg, metavar="X,Y,THETA",
                   help="with --map: the robot's pose in the map at the start (instead of "
                   "map -> odom from /tf)")
    p.add_argument("--world-frame", help="frame to plan in (default: map with --map, else odom)")
    p.add_argument("--odom-frame", help="odometry frame (default: from /odom)")
    p.add_argument("--base-frame", help="robot base frame (default: /odom's child frame)")
    p.set_defaults(func=_cmd_replay)

    p = sub.add_parser("ros2", help="run the follower as a ROS 2 node (needs rclpy)")
    p.add_argument("--map", type=Path, help="map_server YAML (default: free space)")
    p.add_argument("--controller", default="omni-rl", help="omni-rl, omni-p, omni-dwa, diff")
    p.add_argument("--policy", type=Path, help="SAC policy .npz (default: the shipped one)")
    p.add_argument("--params", type=Path, help="ros__parameters YAML (Nav2 style: node "
                   "parameters and config groups; ros/rldwa_ros/config/follower.yaml)")
    p.add_argument("--config", type=Path, help="rldwa parameter YAML (config overrides)")
    p.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER, default=[],
                   help="everything after it goes to rclpy (-p name:=value, -r from:=to)")
    p.set_defaults(func=_cmd_ros2)

    from rldwa.track.cli import add_track_parser

    add_track_parser(sub)
    from rldwa.scale.cli import add_sweep_parser

    add_sweep_parser(sub, _jobs, _steps, _runs, _seed)

    p = sub.add_parser("bench", help="measure the speed of the hot paths (medians)")
    p.add_argument("--json", type=Path, help="write the results to this JSON file")
    p.add_argument("--only", nargs="+", help="run only these benchmarks")
    p.add_argument("--repeats", type=_repeats, default=5, help="repeated runs per figure (median)")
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
