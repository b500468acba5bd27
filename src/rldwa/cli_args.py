"""Argument types and output checks shared by the ``rldwa`` subcommands' parsers.

Each type is an argparse ``type=`` callable that turns a bad value into argparse's one-line
error; the output checks fail before any work when a path cannot become an output.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rldwa.errors import RldwaError

__all__ = [
    "MAX_JOBS", "MAX_RUNS", "OBS_CHOICES", "bounded_int", "check_output_dir",
    "check_output_file", "config_from_args", "feedforward_gain", "gain", "jobs", "pose_arg",
    "profile_args", "recipe_args", "repeats", "runs", "seed", "steps",
]


def bounded_int(lo: int, hi: int) -> Callable[[str], int]:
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
jobs = bounded_int(1, MAX_JOBS)
runs = bounded_int(1, MAX_RUNS)
seed = bounded_int(0, 2**32 - 1)
steps = bounded_int(1, 10**9)
repeats = bounded_int(1, 1000)


def check_output_file(path: Path | None, flag: str, suffixes: tuple[str, ...] = ()) -> None:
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


def check_output_dir(path: Path | None, flag: str) -> None:
    if path is None:
        return
    from rldwa.atomic import check_can_create

    if path.exists() and not path.is_dir():
        raise RldwaError(f"{flag} {path} exists and is not a folder")
    check_can_create(path, flag)


def gain(value: str) -> float:
    import math

    try:
        g = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {value!r}") from None
    if not (math.isfinite(g) and g > 0):
        raise argparse.ArgumentTypeError("must be a positive number")
    return g


#: Bound of ``--feedforward`` (``rldwa.control.policy.MAX_FEEDFORWARD_GAIN``, kept here so
#: that building the parser imports nothing heavy; a test keeps the two equal).
MAX_FEEDFORWARD = 10.0


def feedforward_gain(value: str) -> float:
    """``--feedforward``: a finite number within +-:data:`MAX_FEEDFORWARD` (0: none)."""
    import math

    try:
        g = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {value!r}") from None
    if not (math.isfinite(g) and abs(g) <= MAX_FEEDFORWARD):
        raise argparse.ArgumentTypeError(f"must be a number in [-{MAX_FEEDFORWARD:g}, "
                                         f"{MAX_FEEDFORWARD:g}]")
    return g


def preset_setting(value: str) -> tuple[str, object]:
    """``rldwa train --preset-set FIELD=VALUE`` (:func:`rldwa.rl.presets.parse_preset_setting`,
    imported only when the option is given)."""
    from rldwa.errors import RldwaError
    from rldwa.rl.presets import parse_preset_setting

    try:
        return parse_preset_setting(value)
    except RldwaError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def pose_arg(value: str) -> tuple[float, float, float]:
    import math

    parts = value.replace(" ", "").split(",")
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        vals = ()
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"expected X,Y,THETA (m, m, rad), got {value!r}")
    return vals  # type: ignore[return-value]


#: The yaw policy's observation layouts (``rldwa.control.observation.OBS_KINDS``, kept here
#: so that building the parser imports nothing heavy; a test keeps the two equal).
OBS_CHOICES = ("paper", "lidar36", "delay", "latency", "latency_rate", "latency_ff")


def recipe_args(p: argparse.ArgumentParser, obs_default: str | None) -> None:
    """Add the training recipe's ``--obs``, ``--no-randomize``, ``--no-mirror`` and
    ``--mirror-augment`` (``rldwa
    train`` and ``rldwa sweep train``); ``obs_default`` None: ``latency``, or a resumed
    checkpoint's."""
    p.add_argument("--obs", choices=OBS_CHOICES, default=obs_default,
                   help="observation: [d, dtheta, omega_prev], 36 LiDAR sectors + those 3, "
                   "those 3 + five earlier commands + the line-of-sight rate + age (delay), or "
                   "those 3 + odometry yaw rate + placement yaw + age (latency, the default; "
                   "with --resume: the checkpoint's), or latency + the line-of-sight rate "
                   "(latency_rate), or latency + the rate fed forward (latency_ff, with "
                   "--feedforward)")
    p.add_argument("--no-randomize", action="store_true",
                   help="train on the profile's values only (no domain randomisation)")
    p.add_argument("--no-mirror", dest="mirror", action="store_false", default=None,
                   help="validate and export the actor as trained, not made odd under the "
                   "task's left-right reflection (card inference.mirror)")
    p.add_argument("--mirror-augment", dest="augment", action="store_true", default=None,
                   help="store each transition's mirror image in the replay buffer too (card "
                   "training.mirror_augment; off by default: on seed 0 of the quick preset it "
                   "was smoother at 0.25 s latency but worse on the card's checks)")


def profile_args(p: argparse.ArgumentParser, default: str) -> None:
    """Add ``--profile``, ``--params FILE`` and ``--set KEY=VALUE`` (read by
    :func:`config_from_args`); ``default`` is the profile when neither names one."""
    p.add_argument("--profile", choices=("ideal", "real"), default=None,
                   help=f"sensing and actuation profile (default: the --params file's "
                   f"sim.profile, else {default})")
    p.add_argument("--params", type=Path, help="rldwa parameter YAML (merged over the profile)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override one parameter, e.g. perception.sync=latest (repeatable)")
    p.set_defaults(default_profile=default)


def config_from_args(args: argparse.Namespace) -> Any:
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


def check_policy_arg(p: argparse.ArgumentParser, path: str | None) -> None:
    """Load the yaw policy file ``path`` (``--policy``) once, before any run: a bad file is a
    one-line usage error of ``p`` (exit 2), not a traceback in a worker. None: nothing to do."""
    if path is None:
        return
    from rldwa.control.controllers import load_policy

    try:
        load_policy(path)
    except RldwaError as e:
        p.error(f"--policy: {e}")
