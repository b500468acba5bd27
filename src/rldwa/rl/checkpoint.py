"""Training checkpoints that load without unpickling anything, written atomically.

Layout (``OUT/checkpoints/``)::

    state.json                 latest checkpoint name, steps, settings, validation record (JSON)
    ckpt_<steps>/weights.pt    policy + target networks, the three Adam states, log(alpha) and
                               the torch random state: tensors, read with
                               ``torch.load(weights_only=True)`` (no code can run)
    ckpt_<steps>/replay.npz    the filled part of the replay buffer and NumPy's global random
                               state, plain arrays read with ``allow_pickle=False``
    ckpt_<steps>/meta.json     counters, epsilon and its stream, the action space's and the
                               environment schedule's random states (JSON)
    best_policy.npz + .json    the best validated policy so far (:class:`NumpyPolicy`)

Every name read from ``state.json`` must be a plain ``ckpt_<9 digits>`` inside the folder: an
absolute path, ``..``, a separator or a symlink leading out is refused. A folder is written under
a temporary name and renamed into place, then ``state.json`` is replaced atomically, so a crash
leaves the previous checkpoint usable.

Exactness: SB3 trains after it collects, so a checkpoint is taken at the start of a rollout
(after the update of the last step) and, by :class:`EpisodeCheckpoint`, at the first episode end
after every ``checkpoint_every`` steps; the environment schedule is stored so that the resumed
run begins the same next episode. Resuming such a checkpoint continues bit for bit as the
uninterrupted run (tested). A checkpoint written on Ctrl-C or at the end of ``--steps`` mid
episode resumes at the start of the next episode: reproducible, not identical.

The readers (names, limits, confinement, file checks) are in :mod:`rldwa.rl.checkpoint_read`;
this module writes and restores.

SB3's own ``save``/``load`` (a zip holding pickles) remain available for files you made
yourself; never load one you did not write.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from rldwa.atomic import atomic_write_text
from rldwa.errors import RldwaError
from rldwa.rl.checkpoint_read import (
    META,
    NAME,
    REPLAY,
    REPLAY_KEYS,
    STATE,
    WEIGHTS,
    CheckpointData,
    check_optimizer,
    ckpt_dir,
    confined,
    read_checkpoint,
    read_state,
    same_structure,
)

__all__ = [
    "CheckpointData", "EpisodeCheckpoint", "ckpt_dir", "confined", "read_checkpoint",
    "read_state", "restore_checkpoint", "save_checkpoint",
]


# ---------------------------------------------------------------------------------- capture
def _rng_json(rng: np.random.Generator) -> dict[str, Any]:
    return rng.bit_generator.state


def _set_rng(rng: np.random.Generator, state: Any, what: str) -> None:
    try:
        rng.bit_generator.state = state
    except (TypeError, ValueError, KeyError) as exc:
        raise RldwaError(f"checkpoint {what} random state is malformed: {exc}") from None


def save_checkpoint(model: Any, env: Any, out: Path, record: dict[str, Any],
                    at_episode_start: bool, keep: int = 2) -> Path:
    """Write ``ckpt_<steps>`` for ``model`` (an :class:`EpsilonGreedySAC`) and its env.

    Parameters
    ----------
    model : EpsilonGreedySAC
        The agent (public SB3 API only: ``get_parameters``, ``replay_buffer``, ...).
    env : PersonFollowYawEnv
        The unwrapped training environment (its episode schedule is stored).
    out : Path
        Training output folder.
    record : dict
        JSON data kept in ``state.json`` (settings, wall time, validation history).
    at_episode_start : bool
        The current episode has not taken a step (exact resume).
    keep : int
        Checkpoint folders kept (older ones are deleted).

    Returns
    -------
    Path
        The checkpoint folder.
    """
    import torch

    d = ckpt_dir(out)
    d.mkdir(parents=True, exist_ok=True)
    steps = int(model.num_timesteps)
    name = f"ckpt_{steps:09d}"
    weights = {"params": model.get_parameters(), "torch_rng": torch.get_rng_state()}
    if isinstance(getattr(model, "log_ent_coef", None), torch.Tensor):
        weights["log_ent_coef"] = model.log_ent_coef.detach().cpu()
    buf = model.replay_buffer
    n = buf.buffer_size if buf.full else buf.pos
    arrays = {k: getattr(buf, k)[:n] for k in REPLAY_KEYS}
    np_state = np.random.get_state(legacy=False)  # noqa: NPY002 - SB3 samples from it
    arrays["numpy_rng_key"] = np.asarray(np_state["state"]["key"])
    meta = {
        "steps": steps, "episodes": int(model.episodes), "epsilon": float(model.epsilon),
        "eps_rng": _rng_json(model.eps_rng), "replay_pos": int(buf.pos),
        "replay_full": bool(buf.full), "replay_size": int(buf.buffer_size),
        "numpy_rng": {k: v for k, v in np_state.items() if k != "state"}
        | {"pos": int(np_state["state"]["pos"])},
        "action_space_rng": _rng_json(model.action_space.np_random),
        "schedule": env.schedule_state(at_episode_start), "exact": bool(at_episode_start),
    }
    tmp = Path(tempfile.mkdtemp(dir=d, prefix=f".{name}.", suffix=".tmp"))
    try:
        with open(tmp / WEIGHTS, "wb") as fh:
            torch.save(weights, fh)
        with open(tmp / REPLAY, "wb") as fh:
            np.savez(fh, **arrays)
        (tmp / META).write_text(json.dumps(meta, indent=1, sort_keys=True) + "\n")
        final = d / name
        if final.exists():
            trash = Path(tempfile.mkdtemp(dir=d, prefix=f".{name}.", suffix=".old"))
            os.replace(final, trash / name)
            os.replace(tmp, final)
            shutil.rmtree(trash, ignore_errors=True)
        else:
            os.replace(tmp, final)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise RldwaError(f"cannot write checkpoint {d / name}: {exc.strerror or exc}") from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    state = {**record, "steps": steps, "checkpoint": name, "episodes": int(model.episodes),
             "epsilon": float(model.epsilon), "exact": bool(at_episode_start)}
    atomic_write_text(d / STATE, json.dumps(state, indent=2, sort_keys=True) + "\n")
    old = sorted(p for p in d.glob("ckpt_*") if NAME.fullmatch(p.name))[:-keep] if keep else []
    for p in old:
        shutil.rmtree(p, ignore_errors=True)
    return d / name


# ---------------------------------------------------------------------------------- restore
def restore_checkpoint(model: Any, env: Any, ckpt: CheckpointData) -> None:
    """Load a checkpoint read by :func:`read_checkpoint` into a freshly built ``model`` (same
    settings) and its env.

    Raises
    ------
    RldwaError
        The checkpoint does not match the model (keys, shapes, buffer size).
    """
    import torch

    folder = Path(ckpt.name)
    data, meta, arrays = ckpt.weights, ckpt.meta, ckpt.arrays
    mine = model.get_parameters()
    params = data["params"]
    if set(params) != set(mine):
        raise RldwaError(f"checkpoint {folder.name} holds {sorted(params)[:5]}, expected "
                         f"{sorted(mine)}")
    for key, want in mine.items():
        if key.endswith("optimizer"):  # SB3's names: actor.optimizer, critic.optimizer, ...
            opt = _attr(model, key)
            plist = [p for g in opt.param_groups for p in g["params"]]
            check_optimizer(params[key], want, plist, key)
        else:
            same_structure(params[key], want, key)
    buf = model.replay_buffer
    n = int(meta["replay_size"]) if meta["replay_full"] else int(meta["replay_pos"])
    if int(meta["replay_size"]) != buf.buffer_size or not 0 <= meta["replay_pos"] <= n:
        raise RldwaError(f"checkpoint {folder.name}: replay buffer does not match the model")
    for k in REPLAY_KEYS:
        dst = getattr(buf, k)
        a = arrays[k]
        if a.shape != (n, *dst.shape[1:]) or a.dtype != dst.dtype:
            raise RldwaError(f"checkpoint {folder.name}: replay array {k!r} has shape "
                             f"{a.shape}, expected {(n, *dst.shape[1:])}")
    try:
        model.set_parameters(params, exact_match=True, device=model.device)
    except (RuntimeError, ValueError, KeyError) as exc:
        raise RldwaError(f"checkpoint {folder.name} does not match the model: "
                         f"{str(exc).splitlines()[0][:160]}") from None
    if "log_ent_coef" in data:
        if not isinstance(getattr(model, "log_ent_coef", None), torch.Tensor):
            raise RldwaError(f"checkpoint {folder.name} has an entropy coefficient the model lacks")
        same_structure(data["log_ent_coef"], model.log_ent_coef.detach().cpu(), "log_ent_coef")
        with torch.no_grad():
            model.log_ent_coef.copy_(data["log_ent_coef"])
    for k in REPLAY_KEYS:
        getattr(buf, k)[:n] = arrays[k]
    buf.pos, buf.full = int(meta["replay_pos"]), bool(meta["replay_full"])
    model.num_timesteps = int(meta["steps"])
    model.episodes = int(meta["episodes"])
    model.epsilon = float(meta["epsilon"])
    _set_rng(model.eps_rng, meta["eps_rng"], "epsilon")
    _set_rng(model.action_space.np_random, meta["action_space_rng"], "action space")
    rng_t = data.get("torch_rng")
    if not isinstance(rng_t, torch.Tensor) or rng_t.dtype != torch.uint8:
        raise RldwaError(f"checkpoint {folder.name}: torch random state is malformed")
    try:
        np.random.set_state({**meta["numpy_rng"], "state": {  # noqa: NPY002 - SB3 uses it
            "key": arrays["numpy_rng_key"].astype(np.uint32), "pos": meta["numpy_rng"]["pos"]}})
        torch.set_rng_state(rng_t)
    except (TypeError, ValueError, KeyError, RuntimeError) as exc:
        raise RldwaError(f"checkpoint {folder.name}: random state is malformed: {exc}") from None
    model.env.reset()  # consumes the seed SB3 set at construction; the schedule comes next
    try:
        env.restore_schedule(meta["schedule"])
    except (TypeError, ValueError, KeyError) as exc:
        raise RldwaError(f"checkpoint {folder.name}: schedule is malformed: {exc}") from None


def _attr(obj: Any, dotted: str) -> Any:
    """``obj.a.b`` for ``"a.b"`` (names from our own list, never from a file)."""
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


class EpisodeCheckpoint(BaseCallback):
    """Checkpoint at the first episode end after every ``every`` steps (an SB3 callback).

    ``save(at_episode_start)`` is called at the start of the next rollout, i.e. after SB3's
    update of that step (see the module docstring). ``last_done`` tells whether the latest step
    ended an episode (the final checkpoint is exact only then).
    """

    def __init__(self, every: int, save: Callable[[bool], Any]) -> None:
        super().__init__()
        self.every, self.save = int(every), save
        self.last_done = False
        self._next = 0

    def _on_training_start(self) -> None:
        self._next = (self.model.num_timesteps // self.every + 1) * self.every

    def _on_step(self) -> bool:
        self.last_done = bool(np.any(self.locals.get("dones", False)))
        return True

    def _on_rollout_start(self) -> None:
        n = self.model.num_timesteps
        if self.last_done and n >= self._next:
            self.save(True)
            self._next = (n // self.every + 1) * self.every
