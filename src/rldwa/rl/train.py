"""Training of the yaw policy (``rldwa train``): composition of presets, checkpoints, validation.

Parts (one concept per module): :mod:`rldwa.rl.presets` (``paper`` / ``quick``),
:mod:`rldwa.rl.checkpoint` (pickle-free checkpoints, exact resume),
:mod:`rldwa.rl.validation` (best-policy selection and the card's quality check). The SB3 loop is
driven by callbacks: :class:`~rldwa.rl.checkpoint.EpisodeCheckpoint`,
:class:`~rldwa.rl.validation.ValidationCallback` and a progress bar.

Output directory layout::

    OUT/checkpoints/...                       see rldwa.rl.checkpoint
    OUT/tb/                                   TensorBoard logs (SB3 ``tensorboard_log``)
    OUT/omni_yaw_sac.npz + .json              the exported policy and its card

Resuming (``resume=True``) loads the latest checkpoint and continues: bit for bit as the
uninterrupted run when the checkpoint was taken at an episode boundary (the periodic ones),
from the next episode otherwise. Ctrl-C saves a checkpoint and returns cleanly
(``TrainResult.interrupted``).
"""

from __future__ import annotations

import dataclasses
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rldwa.control.policy import MAX_FEEDFORWARD_GAIN, valid_feedforward_gain
from rldwa.errors import RldwaError
from rldwa.rl.observation import OBS_KINDS, obs_spec
from rldwa.rl.presets import PRESETS, TrainPreset, get_preset, preset_from_dict
from rldwa.rl.validation import (
    evaluate_policy_card,
    evaluate_policy_latency,
    validation_configs,
    validation_score,
    validation_worlds,
)

__all__ = ["POLICY_STEM", "PRESETS", "TrainPreset", "TrainResult", "get_preset", "read_state",
           "train"]

POLICY_STEM = "omni_yaw_sac"


def read_state(out: str | Path) -> dict[str, Any] | None:
    """The latest checkpoint record of ``out`` (see :func:`rldwa.rl.checkpoint.read_state`)."""
    from rldwa.rl.checkpoint import read_state as _read

    return _read(Path(out))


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


def _make_env(obs: str, preset: TrainPreset, seed: int, navigator_factory: Any = None,
              config: Any = None, randomize: bool = False,
              feedforward: float = 0.0) -> tuple[Any, Any]:
    from stable_baselines3.common.monitor import Monitor

    from rldwa.rl.env import DR_RANGES, PersonFollowYawEnv

    perceive = randomize or (config is not None and config.sim.profile != "ideal")
    env = PersonFollowYawEnv(obs=obs, episode_steps=preset.episode_steps,
                             start_every=preset.start_every, navigator_factory=navigator_factory,
                             config=config, perceive=perceive,
                             randomize=DR_RANGES if randomize else None,
                             feedforward=feedforward)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    return env, Monitor(env)


def _progress(total: int) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class _Bar(BaseCallback):
        def _on_training_start(self) -> None:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=total, initial=self.model.num_timesteps, unit="step",
                             desc="train", dynamic_ncols=True)

        def _on_step(self) -> bool:
            n = self.model.num_timesteps
            self._bar.update(n - self._bar.n)
            if n % 200 == 0:
                self._bar.set_postfix(eps=f"{self.model.epsilon:.2f}", refresh=False)
            return True

        def _on_training_end(self) -> None:
            self._bar.close()

    return _Bar()


def check_out_dir(out: Path) -> None:
    """Fail before any work when ``out`` cannot be the output folder (a file, unwritable)."""
    from rldwa.atomic import check_can_create

    if out.exists() and not out.is_dir():
        raise RldwaError(f"--out {out} exists and is not a folder")
    check_can_create(out, "--out")


def train(
    preset: str | TrainPreset = "quick",
    obs: str | None = "paper",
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
    mirror: bool | None = None,
    augment: bool | None = None,
    feedforward: float | None = None,
    **preset_overrides: Any,
) -> TrainResult:
    """Train the SAC yaw policy, checkpointing as it goes, and export it with its card.

    Parameters
    ----------
    preset : str or TrainPreset
        ``paper`` or ``quick`` (or a custom preset).
    obs : {"paper", "lidar36", "delay", "latency", "latency_rate", "latency_ff"} or None
        Observation layout (None: the checkpoint's when resuming, else ``latency``).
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
        the end and store it in the card (with ``perceive``, also
        :func:`~rldwa.rl.validation.evaluate_policy_latency` under ``evaluation.perceived``).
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
    mirror : bool, optional
        Use the actor made odd under the task's left-right reflection
        (:class:`~rldwa.control.heading.SacHeading` ``mirror``) in the validations, the checks
        and the exported card's ``inference.mirror`` (None: the checkpoint's when resuming,
        else True).
    augment : bool, optional
        Store every transition with its mirror image in the replay buffer
        (:class:`rldwa.rl.replay.MirrorReplayBuffer`; the card's ``training.mirror_augment``).
        None: the checkpoint's when resuming (False for checkpoints from before it), else
        False.
    feedforward : float, optional
        Gain ``k`` of the line-of-sight rate fed forward: the actor learns the residual of
        ``omega = clip(k ff_rate + pi(o))`` (:class:`~rldwa.rl.env.PersonFollowYawEnv`
        ``feedforward``; the card's ``inference.feedforward``, absent for 0). None: the
        checkpoint's when resuming (0 for checkpoints from before it), else 0.
    **preset_overrides
        Other preset fields to replace (``batch_size=...``, ``net_arch=(8,)``, ...).

    Raises
    ------
    RldwaError
        Unknown preset or observation, ``resume`` without a checkpoint, CUDA unavailable.
    """
    if obs is not None and obs not in OBS_KINDS:
        raise RldwaError(f"unknown observation {obs!r}; choose from {', '.join(OBS_KINDS)}")
    if device not in ("cpu", "cuda"):
        raise RldwaError(f"--device must be cpu or cuda, got {device!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32:
        raise RldwaError(f"--seed must be an integer in [0, 2^32), got {seed!r}")
    if isinstance(preset, str):
        p = get_preset(preset, total_steps=steps, torch_threads=threads, **preset_overrides)
    else:
        p = dataclasses.replace(preset, **{k: v for k, v in
                                           dict(total_steps=steps, torch_threads=threads,
                                                **preset_overrides).items() if v is not None})
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise RldwaError(f"--out {out} exists and is not a folder")
    state = read_state(out) if resume else None
    if obs is None:
        saved_obs = state.get("obs") if state else None
        obs = saved_obs if saved_obs in OBS_KINDS else "latency"
    if resume and state is None:
        raise RldwaError(f"--resume: no checkpoint in {out / 'checkpoints'}")
    if state:
        # A resumed run keeps the checkpoint's settings; only the step target and threads change.
        saved = preset_from_dict(state.get("preset"))
        if saved.name != p.name:
            raise RldwaError(f"--resume: checkpoint was trained with --preset {saved.name[:40]}, "
                             f"not {p.name}")
        if state.get("obs") != obs:
            raise RldwaError(f"--resume: checkpoint was trained with --obs "
                             f"{str(state.get('obs'))[:40]}, not {obs}")
        if state.get("seed") != seed:
            raise RldwaError(f"--resume: checkpoint was trained with --seed "
                             f"{str(state.get('seed'))[:40]}, not {seed}")
        keep = {k: v for k, v in dict(total_steps=steps, torch_threads=threads).items()
                if v is not None}
        p = dataclasses.replace(saved, **keep)
    if feedforward is not None and not valid_feedforward_gain(feedforward):
        raise RldwaError(f"--feedforward must be a number in [-{MAX_FEEDFORWARD_GAIN:g}, "
                         f"{MAX_FEEDFORWARD_GAIN:g}], got {str(feedforward)[:40]}")
    saved_ff = _number(state.get("feedforward", 0.0)) if state else 0.0
    if feedforward is None:
        feedforward = saved_ff
    elif state and float(feedforward) != saved_ff:
        raise RldwaError(f"--resume: checkpoint was trained with --feedforward {saved_ff:g}, "
                         f"not {float(feedforward):g}; keep it")
    feedforward = float(feedforward)
    check_out_dir(out)

    import torch

    if device == "cuda" and not torch.cuda.is_available():
        raise RldwaError("--device cuda: CUDA is not available on this machine")
    torch.set_num_threads(max(1, int(p.torch_threads)))

    from stable_baselines3.common.callbacks import CallbackList

    from rldwa.rl.checkpoint import (
        EpisodeCheckpoint,
        ckpt_dir,
        read_checkpoint,
        restore_checkpoint,
        save_checkpoint,
    )
    from rldwa.rl.sac import make_sac
    from rldwa.rl.validation import ValidationCallback

    # the checkpoint's files are read and checked before anything is built
    ckpt = read_checkpoint(out, state) if state else None
    wall_before = _number(state.get("wall_time_s", 0.0)) if state else 0.0
    raw_env, env = _make_env(obs, p, seed, navigator_factory, config, randomize, feedforward)
    val_configs = validation_configs(raw_env, randomize, p.val_conditions)
    tb = str(out / "tb") if tensorboard else None
    if mirror is None:
        mirror = state.get("mirror") is True if state else True
    if augment is None:
        augment = state.get("augment") is True if state else False
    elif state and bool(augment) != (state.get("augment") is True):
        raise RldwaError("--resume: checkpoint was trained with mirror augmentation "
                         f"{'on' if state.get('augment') is True else 'off'}; keep it")
    model = make_sac(
        env, net_arch=p.net_arch, learning_rate=p.learning_rate, eps0=p.eps0,
        eps_decay=p.eps_decay, eps_min=p.eps_min, seed=seed, device=device,
        batch_size=p.batch_size, train_freq=p.train_freq, gradient_steps=p.gradient_steps,
        learning_starts=p.learning_starts, buffer_size=p.buffer_size, gamma=p.gamma,
        tau=p.tau, tensorboard_log=tb, verbose=0, mirror_augment=obs if augment else None,
    )
    if ckpt is not None:
        restore_checkpoint(model, raw_env, ckpt)
    inference: dict[str, Any] = {"mirror": bool(mirror)}
    base_state = {"preset": p.to_dict(), "obs": obs, "seed": seed, "device": device,
                  "mirror": bool(mirror), "augment": bool(augment)}
    if feedforward:  # absent for 0: the card and state of a run without it are as before
        inference["feedforward"] = {"gain": feedforward}
        base_state["feedforward"] = feedforward
    t0 = time.perf_counter()

    def wall() -> float:
        return wall_before + time.perf_counter() - t0

    last_ckpt: list[Path | None] = [None]
    best, history, detail = _validation_record(state)
    val_worlds = (validation_worlds(seed, p.val_worlds, p.val_min_view, p.val_steps,
                                    navigator_factory) if p.val_every > 0 else [])
    best_path = ckpt_dir(out) / "best_policy.npz"
    val_names = list(p.val_conditions) if randomize else ["profile"]

    def checkpoint(at_episode_start: bool) -> None:
        last_ckpt[0] = save_checkpoint(model, raw_env, out, {
            **base_state, "wall_time_s": wall(), "best": best, "val_history": history,
            "val_detail": detail},
            at_episode_start)

    def validate() -> None:
        from rldwa.rl.policy import from_sb3

        pol = from_sb3(model, {"obs": _obs_card(obs, env), "inference": inference})
        t = time.perf_counter()
        res = validation_score(pol, val_worlds, p.val_steps, navigator_factory, val_configs,
                               p.val_paired)
        score = res["score"] if p.val_score == "reward" else -res["dtheta_mae_deg"]
        step = int(model.num_timesteps)
        history.append([step, round(score, 5)])
        detail.append({"step": step, "score": round(score, 5), "reward": round(res["score"], 5),
                       "dtheta_mae_deg": round(res["dtheta_mae_deg"], 5),
                       "wall_s": round(time.perf_counter() - t, 2),
                       "conditions": {val_names[int(k)] if int(k) < len(val_names) else k: v
                                      for k, v in res["conditions"].items()}})
        # every validated policy is kept, so that another rule can choose after the run
        (ckpt_dir(out) / "validated").mkdir(parents=True, exist_ok=True)
        pol.save(ckpt_dir(out) / "validated" / f"step_{step:09d}.npz")
        if not best or score > best["reward"]:
            best.update(step=step, reward=score)
            pol.save(best_path)

    remaining = p.total_steps - int(model.num_timesteps)
    interrupted = False
    if remaining > 0:
        ckpt_cb = EpisodeCheckpoint(p.checkpoint_every, checkpoint)
        cbs: list[Any] = [ckpt_cb]
        if p.val_every > 0:
            cbs.insert(0, ValidationCallback(p.val_every, validate))  # before the checkpoint
        if progress:
            cbs.append(_progress(p.total_steps))
        try:
            model.learn(total_timesteps=remaining, callback=CallbackList(cbs),
                        reset_num_timesteps=False, tb_log_name="sac", log_interval=1)
        except KeyboardInterrupt:
            interrupted = True
        if not interrupted and p.val_every > 0 and (not history or
                                                    history[-1][0] != model.num_timesteps):
            validate()  # the final weights compete too
        checkpoint(ckpt_cb.last_done and not interrupted)
    result = TrainResult(out, int(model.num_timesteps), wall(), interrupted, last_ckpt[0])
    if interrupted:
        return result

    from rldwa.rl.policy import NumpyPolicy, from_sb3

    card = {
        "name": POLICY_STEM,
        "description": "SAC yaw-rate policy of RL-DWA (omnidirectional person following)",
        "obs": _obs_card(obs, env),
        "inference": inference,
        "reward": "(1 - 2 sqrt(|dtheta/pi|)) - |omega_prev - omega|, omega in rad/s",
        "training": {
            "preset": p.to_dict(), "seed": seed, "steps": int(model.num_timesteps),
            "episodes": int(model.episodes), "wall_time_s": round(wall(), 1),
            "device": device, "git_commit": git_commit(), "torch": torch.__version__,
            "stable_baselines3": _sb3_version(), "env": "rldwa/PersonFollowYaw-v0",
            "final_epsilon": float(model.epsilon),
            "mirror_augment": bool(augment),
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
        # the checks below build its observation and inference from it
        policy.card = {"obs": card["obs"], "inference": inference}
        card["selection"] = {
            "rule": ("best mean validation reward per step" if p.val_score == "reward" else
                     "least mean validation |dtheta| (score: minus it, deg)")
                    + f" ({p.val_worlds} procedural apartments"
                    + (f" where a ground-truth reference sees the person >= {p.val_min_view:g} "
                       "of the time" if p.val_min_view > 0 else "")
                    + f", {p.val_steps} steps each, "
                    + (f"each under {', '.join(val_names)}" if p.val_paired and
                       len(val_names) > 1 else f"cycling {', '.join(val_names)}")
                    + f", every {p.val_every} steps and at the end)",
            "step": best["step"], "reward": round(best["reward"], 5), "history": history,
            "detail": detail,
        }
    if evaluate:
        card["evaluation"] = evaluate_policy_card(policy, eval_scenarios, navigator_factory)
        if env.unwrapped.perceive:
            card["evaluation"]["perceived"] = evaluate_policy_latency(
                policy, env.unwrapped.config, eval_scenarios, navigator_factory)
    result.policy = policy.save(out / f"{POLICY_STEM}.npz", card)
    result.evaluation = card["evaluation"]
    env.close()
    return result


def _number(x: Any) -> float:
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else 0.0


def _validation_record(
    state: dict[str, Any] | None,
) -> tuple[dict[str, Any], list[list[float]], list[dict[str, Any]]]:
    """``best``, ``val_history`` and ``val_detail`` of a checkpoint's state, type-checked
    (JSON from a file; ``val_detail`` is absent from checkpoints before session 6)."""
    if not state:
        return {}, [], []
    best, hist = state.get("best", {}), state.get("val_history", [])
    ok = isinstance(best, dict) and (not best or (
        isinstance(best.get("step"), int) and isinstance(best.get("reward"), (int, float))))
    ok = ok and isinstance(hist, list) and all(
        isinstance(h, list) and len(h) == 2 and isinstance(h[0], int)
        and isinstance(h[1], (int, float)) for h in hist)
    detail = state.get("val_detail", [])
    ok = ok and isinstance(detail, list) and all(
        isinstance(d, dict) and isinstance(d.get("step"), int) for d in detail)
    if not ok:
        raise RldwaError("checkpoint state: best / val_history / val_detail are malformed")
    return dict(best), [list(h) for h in hist], [dict(d) for d in detail]


def _obs_card(obs: str, env: Any) -> dict[str, Any]:
    spec = obs_spec(obs, env.unwrapped.config.lidar.range_max)
    return {"kind": obs, "size": spec.size, "names": list(spec.names),
            "low": spec.low.tolist(), "high": spec.high.tolist(),
            "units": "d m, dtheta rad, omega_prev rad/s, sectors m"}


def _sb3_version() -> str:
    import stable_baselines3

    return stable_baselines3.__version__


