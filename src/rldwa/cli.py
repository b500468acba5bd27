"""The ``rldwa`` command.

Every subcommand lives in a ``_cmd_*`` function; its heavy imports happen inside it so that
``rldwa --help`` is instant. User errors (:class:`rldwa.errors.RldwaError`, bad arguments) end in
one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from rldwa.errors import RldwaError


class _Parser(argparse.ArgumentParser):
    """argparse that reports errors as one line and exits 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"rldwa: error: {message}\n")
        raise SystemExit(2)


def _cmd_show(args: argparse.Namespace) -> int:
    from rldwa.eval.report import plot_scenario
    from rldwa.world.scenario import load_scenario

    scenario = load_scenario(args.scenario, seed=args.seed)
    out = plot_scenario(scenario, args.out)
    print(f"wrote {out}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from rldwa.bench import run_benchmarks, write_json

    results = run_benchmarks(only=args.only, repeats=args.repeats)
    for key, value in results.items():
        print(f"{key:>22s}: {value:.4g}" if isinstance(value, float) else f"{key:>22s}: {value}")
    if args.json:
        write_json(results, args.json)
        print(f"wrote {args.json}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``rldwa`` command."""
    parser = _Parser(prog="rldwa", description=__doc__.splitlines()[0] if __doc__ else None)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("show", help="draw a scenario (map, person route, robot start) to a PNG")
    p.add_argument("scenario", help="paper scenario name (s1-u-path, ...), 'random' or a YAML file")
    p.add_argument("--out", type=Path, required=True, help="output image (.png, .pdf, .svg)")
    p.add_argument("--seed", type=int, default=0, help="seed for the 'random' scenario")
    p.set_defaults(func=_cmd_show)

    p = sub.add_parser("bench", help="measure the speed of the hot paths (medians)")
    p.add_argument("--json", type=Path, help="write the results to this JSON file")
    p.add_argument("--only", nargs="+", help="run only these benchmarks")
    p.add_argument("--repeats", type=int, default=5, help="repeated runs per figure (median)")
    p.set_defaults(func=_cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse ``argv`` and run the subcommand; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except RldwaError as exc:
        sys.stderr.write(f"rldwa: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("rldwa: interrupted\n")
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
