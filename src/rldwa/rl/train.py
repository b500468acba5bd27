"""Training of the yaw policy (``rldwa train``): presets, checkpoints, resume, export.

Presets (:data:`PRESETS`, frozen :class:`TrainPreset`)
------------------------------------------------------
``paper``
    The paper's schedule: 3300 episodes x 300 steps (990,000 steps), one update of batch 256 per
    step, epsilon 1.0 x 0.992 per episode down to 0.05, start pose every 20 episodes. About a
    million SAC updates: hours on this CPU (~33 ms per update), so it checkpoints and resumes and
    accepts ``--device cuda``.
``quick``
    What reached a good policy fastest here (measured, see the preset's ``note``). The yaw task
    is small (DESIGN.md section 6: SAC beats the heuristic after ~5k steps), so the quick preset
    trains 9000 steps (~1/110 of the paper's) with the paper's batch 256 and one update per
    step, 1 torch thread, a faster epsilon decay (the paper's x0.992 per episode would leave
    eps ~ 0.8 after 30 episodes) and validation-based selection of the exported weights.
    Measured here (seed 0, mean |dtheta| on the four paper scenarios, training-only wall time):
    batch 64 / one update every 2 steps: 12k steps, 143 s, 1.2-1.4 deg, noisy between
    checkpoints; batch 128 / every step: 0.7-2.7 deg over 9k-15k steps; batch 256 / every
    step: 0.65 deg after 6k steps (~270 s for the whole preset including 9 validations);
    gamma 0.95 or 0.9, or a lower target entropy / fixed entropy coefficient: no better.

Output directory layout::

    OUT/checkpoints/ckpt_<steps>.zip          SB3 model (weights, optimisers, epsilon state)
    OUT/checkpoints/ckpt_<steps>_replay.pkl   replay buffer
    OUT/checkpoints/state.json                latest checkpoint, steps, wall time, settings
    OUT/tb/                                   TensorBoard logs (SB3 ``tensorboard_log``)
    OUT/omni_yaw_sac.npz + .json              the exported policy and its card

Resuming (``resume=True``) loads the latest checkpoint (model, replay buffer, epsilon and its
random stream) and continues the step count; the environment restarts with a seed derived from
``(seed, steps)``, so a resumed run is reproducible but not bit-identical to an uninterrupted
one. Ctrl-C saves a checkpoint and returns cleanly (``TrainResult.interrupted``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rldwa.errors import RldwaError
from rldwa.rl.observation import OBS_KINDS, obs_spec

POLICY_STEM = "omni_yaw_sac"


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
        Size of the validation.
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
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        """The settings as a JSON-ready dict."""
        d = dataclasses.asdict(self)
        d["net_arch"] = list(self.net_arch)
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
        total_steps=9000,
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
        note="measured on this 2-core CPU (see DESIGN/README): one update per step at batch 256 "
        "reached a better policy per wall-second than batch 64/128 or one update every two "
        "steps; the greedy policy fluctuates between updates, so it is validated every 1000 "
        "steps on 3 fixed apartments and the best is exported; eps 1.0 x0.85 per episode (the "
        "paper's x0.992 would still be ~0.8 after 30 episodes); a new apartment every 2 "
        "episodes (20 would give 2 worlds); 1 torch thread (2 threads collapse when another "
        "process shares the cores)",
    ),
}


@dataclass
class TrainResult:
    """Outcome of :func:`train`.

    Attributes
    ----------
    out : Path
        Output directory.
    steps : int
        Environment steps done (including resumed ones).
    wall_time_s : float
        Training wall time summed over resumed sessions, s.
    interrupted : bool
        Stopped by Ctrl-C (a checkpoint was saved).
    checkpoint : Path or None
        Last checkpoint written.
    policy : Path or None
        Exported policy (``.npz``), None when interrupted.
    evaluation : dict
        The closed-loop check's summary (empty when skipped).
    """

    out: Path
    steps: int
    wall_time_s: float
    interrupted: bool = False
    checkpoint: Path | None = None
    policy: Path | None = None
    evaluation: dict[str, Any] = field(default_factory=dict)


def get_preset(name: str, **overrides: Any) -> TrainPreset:
    """A preset by name, with fields replaced by ``overrides`` (None values ignored)."""
    if name not in PRESETS:
        raise RldwaError(f"unknown preset {name!r}; choose from {', '.join(PRESETS)}")
    changes = {k: v for k, v in overrides.items() if v is not None}
    bad = [k for k in changes if k not in {f.name for f in dataclasses.fields(TrainPreset)}]
    if bad:
        raise RldwaError(f"unknown preset setting {bad[0]!r}")
    return dataclasses.replace(PRESETS[name], **changes)


def git_commit() -> str:
    """The source tree's git commit (``+dirty`` when modified), or ``unknown``."""
    here = Path(__file__).resolve().parent
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                             text=True, timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", str(here)], cwd=here,
                               capture_output=True, text=True, timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return sha + ("+dirty" if dirty else "")


# ---------------------------------------------------------------------------------- checkpoints
def _ckpt_dir(out: Path) -> Path:
    return out / "checkpoints"


def read_state(out: Path) -> dict[str, Any] | None:
    """The latest checkpoint record of ``out`` (None when there is none)."""
    p = _ckpt_dir(out) / "state.json"
    if not p.is_file():
        return None
    try:
        state = json.loads(p.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise RldwaError(f"cannot read checkpoint state {p}: {exc}") from None
    if not (_ckpt_dir(out) / state.get("model", "?")).is_file():
        raise RldwaError(f"checkpoint {state.get('model')!r} named in {p} is missing")
    return state


def save_checkpoint(model: Any, out: Path, state: dict[str, Any], keep: int = 2) -> Path:
    """Save model + replay buffer as ``ckpt_<steps>`` and point ``state.json`` at them.

    Older checkpoints beyond the ``keep`` most recent are deleted.
    """
    d = _ckpt_dir(out)
    d.mkdir(parents=True, exist_ok=True)
    steps = int(model.num_timesteps)
    stem = f"ckpt_{steps:09d}"
    model.save(d / f"{stem}.zip")
    model.save_replay_buffer(d / f"{stem}_replay.pkl")
    state = {**state, "steps": steps, "model": f"{stem}.zip", "replay": f"{stem}_replay.pkl",
             "epsilon": float(model.epsilon), "episodes": int(model._episode_num)}
    tmp = d / "state.json.tmp"
    tmp.write_text(json.dumps(state, indent=2, sort_keys=True) + "\n")
    tmp.replace(d / "state.json")
    old = sorted(d.glob("ckpt_*.zip"))[:-keep] if keep > 0 else []
    for z in old:
        z.unlink(missing_ok=True)
        (d / f"{z.stem}_replay.pkl").unlink(missing_ok=True)
    return d / f"{stem}.zip"


# ---------------------------------------------------------------------------------- training
def _make_env(obs: str, preset: TrainPreset, seed: int, navigator_factory: Any = None,
              config: Any = None, randomize: bool = False) -> Any:
    from stable_baselines3.common.monitor import Monitor

    from rldwa.rl.env import DR_RANGES, PersonFollowYawEnv

    perceive = randomize or (config is not None and config.sim.profile != "ideal")
    env = PersonFollowYawEnv(obs=obs, episode_steps=preset.episode_steps,
                             start_every=preset.start_every, navigator_factory=navigator_factory,
                             config=config, perceive=perceive,
                             randomize=DR_RANGES if randomize else None)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    return Monitor(env)


def _callbacks(
    model_target: int,
    checkpoint: Callable[[], None],
    every: int,
    bar: bool,
    validate: Callable[[], None] | None = None,
    val_every: int = 0,
) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class _Cb(BaseCallback):
        def _on_training_start(self) -> None:
            self._next = (self.model.num_timesteps // every + 1) * every
            self._next_val = ((self.model.num_timesteps // val_every + 1) * val_every
                              if val_every > 0 and validate is not None else None)
            self._bar = None
            if bar:
                from tqdm.auto import tqdm

                self._bar = tqdm(total=model_target, initial=self.model.num_timesteps,
                                 unit="step", desc="train", dynamic_ncols=True)

        def _on_step(self) -> bool:
            n = self.model.num_timesteps
            if self._bar is not None:
                self._bar.update(n - self._bar.n)
                if n % 200 == 0:
                    self._bar.set_postfix(eps=f"{self.model.epsilon:.2f}", refresh=False)
            if self._next_val is not None and n >= self._next_val:
                validate()  # before the checkpoint, so the checkpoint records the best so far
                self._next_val += val_every
            if n >= self._next:
                checkpoint()
                self._next += every
            return True

        def _on_training_end(self) -> None:
            if self._bar is not None:
                self._bar.close()

    return _Cb()


def train(
    preset: str | TrainPreset = "quick",
    obs: str = "paper",
    out: str | Path = "runs/yaw",
    seed: int = 0,
    resume: bool = False,
    device: str = "cpu",
    steps: int | None = None,
    threads: int | None = None,
    evaluate: bool = True,
    progress: bool = True,
    tensorboard: bool = True,
    navigator_factory: Any = None,
    eval_scenarios: tuple[str, ...] | None = None,
    config: Any = None,
    randomize: bool = False,
    **preset_overrides: Any,
) -> TrainResult:
    """Train the SAC yaw policy, checkpointing as it goes, and export it with its card.

    Parameters
    ----------
    preset : str or TrainPreset
        ``paper`` or ``quick`` (or a custom preset).
    obs : {"paper", "lidar36"}
        Observation layout.
    out : str or Path
        Output directory (see the module docstring).
    seed : int
        Seed of torch, the env schedule and the exploration.
    resume : bool
        Continue from ``out``'s latest checkpoint (an error when there is none).
    device : {"cpu", "cuda"}
        Torch device (``cuda`` must be available).
    steps : int, optional
        Override of the preset's ``total_steps`` (the target total, resumed steps included).
    threads : int, optional
        Override of the preset's ``torch_threads``.
    evaluate : bool
        Run the closed-loop check (:mod:`rldwa.rl.evaluate_heading`) on the paper scenarios at
        the end and store it in the card.
    progress : bool
        Show a tqdm progress bar.
    tensorboard : bool
        Write TensorBoard logs to ``out/tb``.
    navigator_factory : callable, optional
        Passed to the env (tests).
    eval_scenarios : tuple of str, optional
        Scenarios of the final check (default: the four paper scenarios).
    config : Config, optional
        The environment's parameters (``--profile``/``--params``); a non-``ideal`` profile makes
        the policy observe the person estimate as the robot sees it
        (:class:`~rldwa.rl.env.PersonFollowYawEnv` ``perceive``).
    randomize : bool
        Domain randomisation over :data:`rldwa.rl.env.DR_RANGES` per episode (implies
        ``perceive``); validation then alternates the profile's placement at the capture stamp
        and the latest pose at 0.25 s latency.
    **preset_overrides
        Other preset fields to replace (``batch_size=...``, ``net_arch=(8,)``, ...).

    Raises
    ------
    RldwaError
        Unknown preset or observation, ``resume`` without a checkpoint, CUDA unavailable.
    """
    if obs not in OBS_KINDS:
        raise RldwaError(f"unknown observation {obs!r}; choose from {', '.join(OBS_KINDS)}")
    if device not in ("cpu", "cuda"):
        raise RldwaError(f"--device must be cpu or cuda, got {device!r}")
    if isinstance(preset, str):
        p = get_preset(preset, total_steps=steps, torch_threads=threads, **preset_overrides)
    else:
        p = dataclasses.replace(preset, **{k: v for k, v in
                                           dict(total_steps=steps, torch_threads=threads,
                                                **preset_overrides).items() if v is not None})
    out = Path(out)
    state = read_state(out) if resume else None
    if resume and state is None:
        raise RldwaError(f"--resume: no checkpoint in {_ckpt_dir(out)}")
    if state:
        # A resumed run keeps the checkpoint's settings; only the step target and threads change.
        saved = dict(state["preset"])
        if saved.get("name") != p.name:
            raise RldwaError(f"--resume: checkpoint was trained with --preset {saved.get('name')}, "
                             f"not {p.name}")
        saved["net_arch"] = tuple(saved["net_arch"])
        keep = {k: v for k, v in dict(total_steps=steps, torch_threads=threads).items()
                if v is not None}
        p = dataclasses.replace(TrainPreset(**saved), **keep)
    if p.total_steps < 1:
        raise RldwaError("--steps must be positive")

    import torch

    if device == "cuda" and not torch.cuda.is_available():
        raise RldwaError("--device cuda: CUDA is not available on this machine")
    torch.set_num_threads(max(1, int(p.torch_threads)))

    from rldwa.rl.sac import EpsilonGreedySAC, make_sac, quiet_logger_unless_logging

    done_before = int(state["steps"]) if state else 0
    wall_before = float(state.get("wall_time_s", 0.0)) if state else 0.0
    env = _make_env(obs, p, seed + 7919 * done_before, navigator_factory, config, randomize)
    val_configs = validation_configs(env.unwrapped, randomize)
    tb = str(out / "tb") if tensorboard else None
    out.mkdir(parents=True, exist_ok=True)
    if state:
        if state.get("obs") != obs:
            raise RldwaError(f"--resume: checkpoint was trained with --obs {state.get('obs')}, "
                             f"not {obs}")
        d = _ckpt_dir(out)
        model = EpsilonGreedySAC.load(d / state["model"], env=env, device=device)
        model.load_replay_buffer(d / state["replay"])
        model.tensorboard_log = tb
        quiet_logger_unless_logging(model)
    else:
        model = make_sac(
            env, net_arch=p.net_arch, learning_rate=p.learning_rate, eps0=p.eps0,
            eps_decay=p.eps_decay, eps_min=p.eps_min, seed=seed, device=device,
            batch_size=p.batch_size, train_freq=p.train_freq, gradient_steps=p.gradient_steps,
            learning_starts=p.learning_starts, buffer_size=p.buffer_size, gamma=p.gamma,
            tau=p.tau, tensorboard_log=tb, verbose=0,
        )
    base_state = {"preset": p.to_dict(), "obs": obs, "seed": seed, "device": device}
    t0 = time.perf_counter()

    def wall() -> float:
        return wall_before + time.perf_counter() - t0

    last_ckpt: list[Path | None] = [None]
    best: dict[str, Any] = dict(state.get("best", {})) if state else {}
    history: list[list[float]] = list(state.get("val_history", [])) if state else []
    val_worlds = validation_worlds(seed, p.val_worlds) if p.val_every > 0 else []
    best_path = _ckpt_dir(out) / "best_policy.npz"

    def checkpoint() -> None:
        last_ckpt[0] = save_checkpoint(model, out, {**base_state, "wall_time_s": wall(),
                                                    "best": best, "val_history": history})

    def validate() -> None:
        from rldwa.rl.policy import from_sb3

        pol = from_sb3(model, {"obs": _obs_card(obs, env)})
        score = validation_reward(pol, val_worlds, p.val_steps, navigator_factory, val_configs)
        history.append([int(model.num_timesteps), round(score, 5)])
        if not best or score > best["reward"]:
            best.update(step=int(model.num_timesteps), reward=score)
            pol.save(best_path)

    remaining = p.total_steps - int(model.num_timesteps)
    interrupted = False
    if remaining > 0:
        cb = _callbacks(p.total_steps, checkpoint, p.checkpoint_every, progress, validate,
                        p.val_every)
        try:
            model.learn(total_timesteps=remaining, callback=cb, reset_num_timesteps=False,
                        tb_log_name="sac", log_interval=1)
        except KeyboardInterrupt:
            interrupted = True
        if not interrupted and p.val_every > 0 and (not history or
                                                    history[-1][0] != model.num_timesteps):
            validate()  # the final weights compete too
        checkpoint()
    result = TrainResult(out, int(model.num_timesteps), wall(), interrupted, last_ckpt[0])
    if interrupted:
        return result

    from rldwa.rl.policy import NumpyPolicy, from_sb3

    card = {
        "name": POLICY_STEM,
        "description": "SAC yaw-rate policy of RL-DWA (omnidirectional person following)",
        "obs": _obs_card(obs, env),
        "reward": "(1 - 2 sqrt(|dtheta/pi|)) - |omega_prev - omega|, omega in rad/s",
        "training": {
            "preset": p.to_dict(), "seed": seed, "steps": int(model.num_timesteps),
            "episodes": int(model._episode_num), "wall_time_s": round(wall(), 1),
            "device": device, "git_commit": git_commit(), "torch": torch.__version__,
            "stable_baselines3": _sb3_version(), "env": "rldwa/PersonFollowYaw-v0",
            "final_epsilon": float(model.epsilon),
            "profile": env.unwrapped.config.sim.profile,
            "perceive": bool(env.unwrapped.perceive),
            "randomize": {k: list(v) for k, v in env.unwrapped.randomize.items()},
        },
        "selection": {"rule": "final weights"},
        "evaluation": {},
    }
    policy = from_sb3(model, card)
    if best and best_path.is_file():
        policy = NumpyPolicy.load(best_path)
        policy.card = {}
        card["selection"] = {
            "rule": f"best mean validation reward per step ({p.val_worlds} procedural apartments, "
                    f"{p.val_steps} steps each, every {p.val_every} steps)",
            "step": best["step"], "reward": round(best["reward"], 5), "history": history,
        }
    if evaluate:
        card["evaluation"] = evaluate_policy_card(policy, eval_scenarios, navigator_factory)
    result.policy = policy.save(out / f"{POLICY_STEM}.npz", card)
    result.evaluation = card["evaluation"]
    env.close()
    return result


def _obs_card(obs: str, env: Any) -> dict[str, Any]:
    spec = obs_spec(obs, env.unwrapped.config.lidar.range_max)
    return {"kind": obs, "size": spec.size, "names": list(spec.names),
            "low": spec.low.tolist(), "high": spec.high.tolist(),
            "units": "d m, dtheta rad, omega_prev rad/s, sectors m"}


def validation_worlds(seed: int, n: int) -> list[Any]:
    """``n`` procedural apartments fixed by ``seed`` (drawn apart from the training stream)."""
    import numpy as np

    from rldwa.world.apartment import random_apartment

    return [random_apartment(np.random.default_rng([seed, 0xA11DA7E, i])) for i in range(n)]


def validation_configs(env: Any, randomize: bool) -> list[tuple[Any, bool]] | None:
    """``(config, perceive)`` per validation world, cycled (``None``: ground truth, defaults).

    Without randomisation: the env's own configuration and observation. With it: the profile
    as is, then the latest-pose placement at 0.25 s latency (the hardest trained case).
    """
    if not randomize and not env.perceive:
        return None
    from rldwa.eval.sweep import set_key

    cfg = env.config
    if not randomize:
        return [(cfg, True)]
    hard = set_key(set_key(cfg, "perception.sync", "latest"), "perception.latency_s", 0.25)
    return [(cfg, True), (hard, True)]


def validation_reward(policy: Any, worlds: list[Any], steps: int,
                      navigator_factory: Any = None,
                      configs: list[tuple[Any, bool]] | None = None) -> float:
    """Mean training reward per step of the deterministic ``policy`` on ``worlds``."""
    from rldwa.control.heading import SacHeading
    from rldwa.rl.evaluate_heading import run_heading

    runs = []
    for i, w in enumerate(worlds):
        cfg, perceive = configs[i % len(configs)] if configs else (None, False)
        runs.append(run_heading(SacHeading(policy), w, config=cfg, seed=i,
                                navigator_factory=navigator_factory, max_steps=steps,
                                perceive=perceive))
    return float(sum(r["reward_mean"] for r in runs) / len(runs))


def _sb3_version() -> str:
    import stable_baselines3

    return stable_baselines3.__version__


def evaluate_policy_card(
    policy: Any, scenarios: tuple[str, ...] | None = None, navigator_factory: Any = None
) -> dict[str, Any]:
    """The quality check for the card: the policy vs the heuristic vs omega = 0.

    Returns the per-controller summary of :func:`rldwa.rl.evaluate_heading.evaluate_heading`
    (mean |dtheta| deg, mean |delta omega| rad/s per step, in-view fraction, collisions) and
    whether the policy beats both baselines on |dtheta| and the heuristic on smoothness.
    """
    from rldwa.control.heading import ProportionalHeading, SacHeading, ZeroHeading
    from rldwa.rl.evaluate_heading import PAPER_SCENARIOS, evaluate_heading

    scen = tuple(scenarios) if scenarios else PAPER_SCENARIOS
    res = evaluate_heading(
        {"sac": SacHeading(policy), "proportional": ProportionalHeading(), "zero": ZeroHeading()},
        scen, navigator_factory=navigator_factory,
    )
    s = res["summary"]
    sac, prop, zero = s["sac"], s["proportional"], s["zero"]
    return {
        "protocol": "omni drive, Navigator (vx, vy) to the true person position, ground-truth "
        "dtheta, one run per scenario (seed 0)",
        "scenarios": list(scen),
        "summary": _round(s),
        "beats_proportional": bool(sac["dtheta_mean_deg"] < prop["dtheta_mean_deg"]),
        "beats_zero": bool(sac["dtheta_mean_deg"] < zero["dtheta_mean_deg"]),
        "smoother_than_proportional": bool(sac["domega_mean"] < prop["domega_mean"]),
    }


def _round(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _round(v) for k, v in x.items()}
    if isinstance(x, float) and math.isfinite(x):
        return round(x, 4)
    return x
