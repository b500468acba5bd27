"""Training recipes of the yaw policy (``rldwa train --preset``): frozen :class:`TrainPreset`.

``paper``
    The paper's schedule: 3300 episodes x 300 steps (990,000 steps), one update of batch 256 per
    step, epsilon 1.0 x 0.992 per episode down to 0.05, start pose every 20 episodes. About a
    million SAC updates: hours on this CPU (~33 ms per update), so it checkpoints and resumes and
    accepts ``--device cuda``.
``quick``
    What reached a good policy fastest here (measured, see the preset's ``note``). The yaw task
    is small (DESIGN.md section 6: SAC beats the heuristic after ~5k steps), so the quick preset
    trains 6000 steps (~1/165 of the paper's) with the paper's batch 256 and one update per
    step, 1 torch thread, a faster epsilon decay (the paper's x0.992 per episode would leave
    eps ~ 0.8 after 30 episodes) and validation-based selection of the exported weights.
    Measured here (seed 0, mean |dtheta| on the four paper scenarios, training-only wall time):
    batch 64 / one update every 2 steps: 12k steps, 143 s, 1.2-1.4 deg, noisy between
    checkpoints; batch 128 / every step: 0.7-2.7 deg over 9k-15k steps; batch 256 / every
    step: 0.65 deg after 6k steps (~270 s for the whole preset including 9 validations);
    gamma 0.95 or 0.9, or a lower target entropy / fixed entropy coefficient: no better.
    Its validation (session 6) runs 12 followable apartments (``val_min_view``) each under the
    profile and ``latest@0.25s`` (``val_paired``) and keeps the least mean |dtheta|
    (``val_score``): 3 apartments cycling the two conditions, scored by the reward, could not
    tell a 30000-step run's final weights from its step 5000.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from typing import Any

from rldwa.errors import RldwaError

#: Bounds of the numeric preset fields, checked before any work (a checkpoint's state.json
#: or an override cannot ask for a 10^12-transition buffer or 10^15 steps).
LIMITS: dict[str, tuple[float, float]] = {
    "total_steps": (1, 1e9), "batch_size": (1, 65536), "train_freq": (1, 1e6),
    "gradient_steps": (1, 1e4), "learning_starts": (0, 1e9), "buffer_size": (1, 1e7),
    "eps0": (0, 1), "eps_decay": (1e-9, 1), "eps_min": (0, 1), "start_every": (1, 1e9),
    "episode_steps": (1, 1e6), "learning_rate": (1e-12, 1), "gamma": (0, 1), "tau": (0, 1),
    "torch_threads": (1, 1024), "checkpoint_every": (1, 1e9), "val_every": (0, 1e9),
    "val_worlds": (1, 1000), "val_steps": (1, 1e6), "val_min_view": (0, 1),
}

#: Validation scores (:attr:`TrainPreset.val_score`).
VAL_SCORES = ("reward", "mae")

#: Placements a validation condition may name (``<sync>@<latency>s``), and its latency bound, s.
VAL_SYNCS = ("capture", "latest")
VAL_MAX_LATENCY_S = 1.0


def parse_val_condition(name: str) -> dict[str, Any]:
    """The config changes of one validation condition (:attr:`TrainPreset.val_conditions`).

    ``"profile"`` is the training profile as it is (``{}``); ``"<sync>@<latency>s"`` (e.g.
    ``"latest@0.25s"``) sets ``perception.sync`` and ``perception.latency_s`` (s, 0-1).

    Raises
    ------
    RldwaError
        Any other name.
    """
    if name == "profile":
        return {}
    pattern = "(" + "|".join(VAL_SYNCS) + r")@([0-9]*\.?[0-9]+)s"
    m = re.fullmatch(pattern, name) if isinstance(name, str) else None
    if m is None or not 0.0 <= float(m.group(2)) <= VAL_MAX_LATENCY_S:
        raise RldwaError(f"preset val_conditions: {str(name)[:40]!r} is not 'profile' or "
                         f"'<capture|latest>@<0-{VAL_MAX_LATENCY_S:g}>s'")
    return {"perception.sync": m.group(1), "perception.latency_s": float(m.group(2))}


@dataclass(frozen=True)
class TrainPreset:
    """One training recipe (SB3 SAC settings plus the environment schedule).

    Attributes
    ----------
    name : str
        Preset name.
    total_steps : int
        Environment steps.
    batch_size : int
        SAC minibatch.
    train_freq, gradient_steps : int
        ``gradient_steps`` updates every ``train_freq`` env steps.
    learning_starts : int
        Uniform-random warm-up steps before the first update.
    buffer_size : int
        Replay buffer capacity, transitions.
    eps0, eps_decay, eps_min : float
        Epsilon-greedy schedule (per episode).
    start_every : int
        New world and start pose every this many episodes.
    episode_steps : int
        Episode length T, steps.
    net_arch : tuple of int
        Actor and critic hidden widths.
    learning_rate : float
        Adam learning rate.
    gamma, tau : float
        Discount and target smoothing.
    torch_threads : int
        ``torch.set_num_threads``.
    checkpoint_every : int
        Steps between checkpoints.
    val_every : int
        Steps between validations (0: none). A validation runs the deterministic policy for
        ``val_steps`` steps on ``val_worlds`` procedural apartments fixed by the seed (not the
        paper scenarios) and scores the mean training reward per step; the exported policy is
        the best-scoring one (SAC's greedy policy fluctuates between updates).
    val_worlds, val_steps : int
        Size of the validation (apartments, steps per run of 0.05 s).
    val_conditions : tuple of str
        Perception conditions of a validation under domain randomisation
        (:func:`parse_val_condition`: ``"profile"`` or ``"<sync>@<latency>s"``). With
        ``val_paired`` every apartment runs under every condition (``val_worlds x
        len(val_conditions)`` runs); otherwise apartment ``i`` runs under condition ``i mod
        len(val_conditions)`` (the rule before session 6). Without randomisation the
        validation uses the profile only.
    val_paired : bool
        Every apartment under every condition (the score then compares checkpoints on the same
        runs; see :mod:`rldwa.rl.validation`).
    val_min_view : float
        Keep only validation apartments where a ground-truth reference sees the person at least
        this fraction of ``val_steps`` (0: any apartment;
        :func:`rldwa.rl.validation.validation_worlds`).
    val_score : {"reward", "mae"}
        What a validation maximises: the mean training reward per step (the paper's objective,
        tracking and smoothness together) or minus the mean |dtheta| over the runs (deg, the
        issue's tracking criterion alone). Measured on a 30000-step run (steps 5000-30000,
        the same policies on two disjoint sets of 12 apartments): rank correlation between the
        sets 0.47 for the reward (its terms trade against each other along the run: the MAE
        falls while |d omega| rises, so the sum is flat), 0.81 for the MAE, 0.995 for
        |d omega| alone.
    note : str
        Why these settings.
    """

    name: str
    total_steps: int
    batch_size: int = 256
    train_freq: int = 1
    gradient_steps: int = 1
    learning_starts: int = 1000
    buffer_size: int = 1_000_000
    eps0: float = 1.0
    eps_decay: float = 0.992
    eps_min: float = 0.05
    start_every: int = 20
    episode_steps: int = 300
    net_arch: tuple[int, ...] = (512, 256, 256)
    learning_rate: float = 2e-4
    gamma: float = 0.99
    tau: float = 0.005
    torch_threads: int = 2
    checkpoint_every: int = 10_000
    val_every: int = 0
    val_worlds: int = 3
    val_steps: int = 600
    val_conditions: tuple[str, ...] = ("profile", "latest@0.25s")
    val_paired: bool = False
    val_min_view: float = 0.0
    val_score: str = "reward"
    note: str = ""

    def __post_init__(self) -> None:
        for name, (lo, hi) in LIMITS.items():
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi:
                raise RldwaError(f"preset {name} must lie in [{lo:g}, {hi:g}], got {v!r}"[:160])
        if not (isinstance(self.val_conditions, tuple) and 1 <= len(self.val_conditions) <= 8):
            raise RldwaError("preset val_conditions must be a tuple of 1-8 condition names")
        for c in self.val_conditions:
            parse_val_condition(c)
        if self.val_score not in VAL_SCORES:
            raise RldwaError(f"preset val_score must be one of {', '.join(VAL_SCORES)}, got "
                             f"{str(self.val_score)[:40]!r}")
        if not isinstance(self.val_paired, bool):
            raise RldwaError("preset val_paired must be true or false")

    def to_dict(self) -> dict[str, Any]:
        """The settings as a JSON-ready dict."""
        d = dataclasses.asdict(self)
        d["net_arch"] = list(self.net_arch)
        d["val_conditions"] = list(self.val_conditions)
        return d


PRESETS: dict[str, TrainPreset] = {
    "paper": TrainPreset(
        name="paper",
        total_steps=3300 * 300,
        note="the paper: 3300 episodes x 300 steps, SAC 512/256/256, lr 2e-4, eps 1.0 x0.992 "
        "per episode (floor 0.05), start pose every 20 episodes, one update per step",
    ),
    "quick": TrainPreset(
        name="quick",
        total_steps=6000,
        batch_size=256,
        train_freq=1,
        gradient_steps=1,
        learning_starts=1000,
        buffer_size=100_000,
        eps0=1.0,
        eps_decay=0.85,
        eps_min=0.05,
        start_every=2,
        torch_threads=1,
        checkpoint_every=1000,
        val_every=1000,
        val_worlds=12,
        val_steps=500,
        val_conditions=("profile", "latest@0.25s"),
        val_paired=True,
        val_min_view=0.95,
        val_score="mae",
        note="measured on this 2-core CPU (see DESIGN/README): one update per step at batch 256 "
        "reached a better policy per wall-second than batch 64/128 or one update every two "
        "steps; the greedy policy fluctuates between updates, so it is validated every 1000 "
        "steps on 3 fixed apartments and the best is exported; eps 1.0 x0.85 per episode (the "
        "paper's x0.992 would still be ~0.8 after 30 episodes); a new apartment every 2 "
        "episodes (20 would give 2 worlds); 1 torch thread (2 threads collapse when another "
        "process shares the cores); 6000 steps (was 9000): under real with domain "
        "randomisation a step costs ~2x the ideal one (30 Hz timed perception, the tracker, "
        "validation on the perceived estimate), and the best validation of 9000-step runs came "
        "at 5000 (latency obs, DR) and 6000 (paper obs, ideal), so 6000 exports the same "
        "policies within the 10-minute budget; validation (session 6): 12 followable "
        "apartments (a ground-truth reference sees the person >= 95 % of 500 steps) each under "
        "the profile and latest@0.25s, because 3 apartments cycling the two conditions chose "
        "step 5000 of a 30000-step run whose final weights were better on every card check but "
        "one: on unfiltered apartments the same policy's mean reward varied 0.15-0.56 with the "
        "placement alone (the person lost behind walls); ~12000 validation steps, ~15-20 s "
        "here, against ~60-90 s per 1000 training steps; scored by the mean |dtheta| "
        "(val_score mae): on that run's 26 policies from 5000 to 30000 steps the reward's "
        "ranking agreed between two disjoint sets of 12 apartments with Spearman 0.47, the "
        "MAE's with 0.81, and the reward picked the smooth step 8000, worse than the shipped "
        "policy on two of the three card checks, where the MAE picks step 14000, better on all "
        "three",
    ),
}


def get_preset(name: str, **overrides: Any) -> TrainPreset:
    """A preset by name, with fields replaced by ``overrides`` (None values ignored)."""
    if name not in PRESETS:
        raise RldwaError(f"unknown preset {name!r}; choose from {', '.join(PRESETS)}")
    changes = {k: v for k, v in overrides.items() if v is not None}
    bad = [k for k in changes if k not in {f.name for f in dataclasses.fields(TrainPreset)}]
    if bad:
        raise RldwaError(f"unknown preset setting {bad[0]!r}")
    return dataclasses.replace(PRESETS[name], **changes)


def parse_preset_setting(text: str) -> tuple[str, Any]:
    """One ``FIELD=VALUE`` of ``rldwa train --preset-set`` as ``(field, value)``.

    The value is read by the field's type in :class:`TrainPreset`: int, float, ``true``/
    ``false``, text, or a comma-separated tuple (``net_arch=256,256``,
    ``val_conditions=profile,latest@0.25s``). Ranges are checked when the preset is built.

    Raises
    ------
    RldwaError
        No ``=``, an unknown field, or a value that is not of the field's type (the message
        names the field).
    """
    key, sep, raw = str(text).partition("=")
    key, raw = key.strip(), raw.strip()
    if not sep or not key:
        raise RldwaError(f"--preset-set takes FIELD=VALUE, got {str(text)[:60]!r}")
    fields = {f.name: f for f in dataclasses.fields(TrainPreset)}
    if key not in fields or key == "name":
        raise RldwaError(f"unknown preset setting {key[:40]!r}")
    default = getattr(PRESETS["quick"], key)
    try:
        if isinstance(default, bool):
            if raw.lower() not in ("true", "false"):
                raise ValueError
            return key, raw.lower() == "true"
        if isinstance(default, int):
            return key, int(raw)
        if isinstance(default, float):
            return key, float(raw)
        if isinstance(default, tuple):
            parts = tuple(x.strip() for x in raw.split(",") if x.strip())
            if default and all(isinstance(x, int) for x in default):
                return key, tuple(int(x) for x in parts)
            return key, parts
        return key, raw
    except ValueError:
        kind = ("true or false" if isinstance(default, bool) else "an integer"
                if isinstance(default, int) else "a number" if isinstance(default, float)
                else "a comma-separated list of integers")
        raise RldwaError(f"preset {key} takes {kind}, got {raw[:40]!r}") from None


def preset_from_dict(data: Any) -> TrainPreset:
    """A preset from its :meth:`TrainPreset.to_dict` (a checkpoint's ``state.json``).

    Raises
    ------
    RldwaError
        Not a mapping, an unknown field, or a value of the wrong type.
    """
    if not isinstance(data, dict):
        raise RldwaError("checkpoint preset is not a JSON object")
    fields = {f.name: f for f in dataclasses.fields(TrainPreset)}
    bad = [k for k in data if k not in fields]
    if bad:
        raise RldwaError(f"checkpoint preset has unknown setting {str(bad[0])[:40]!r}")
    clean: dict[str, Any] = {}
    for k, v in data.items():
        want = type(getattr(PRESETS["paper"], k))
        if k == "net_arch":
            if not (isinstance(v, list) and 0 < len(v) <= 16
                    and all(isinstance(n, int) and 0 < n <= 65536 for n in v)):
                raise RldwaError("checkpoint preset net_arch must be a list of 1-16 widths")
            clean[k] = tuple(v)
        elif k == "val_conditions":
            if not (isinstance(v, list) and all(isinstance(c, str) for c in v)):
                raise RldwaError("checkpoint preset val_conditions must be a list of names")
            clean[k] = tuple(v)
        elif want is bool:
            if not isinstance(v, bool):
                raise RldwaError(f"checkpoint preset {k} has the wrong type")
            clean[k] = v
        elif want is float and isinstance(v, (int, float)) and not isinstance(v, bool):
            clean[k] = float(v)
        elif isinstance(v, want) and not isinstance(v, bool):
            clean[k] = v
        else:
            raise RldwaError(f"checkpoint preset {k} has the wrong type")
    try:
        return TrainPreset(**clean)
    except TypeError as exc:
        raise RldwaError(f"checkpoint preset is incomplete: {exc}") from None
