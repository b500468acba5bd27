"""Reading a training checkpoint without unpickling anything (see :mod:`rldwa.rl.checkpoint`).

The folder layout's names and limits, the confinement of every name read from ``state.json`` to
the checkpoint folder, and the readers that check each file on its own before any model is
built: ``weights.pt`` through ``torch.load(weights_only=True)`` (tensors only, size-capped),
``meta.json`` field by field, ``replay.npz`` with ``allow_pickle=False``; then
:func:`same_structure` and :func:`check_optimizer` hold the loaded state dicts to the model's.
"""

from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from rldwa.errors import RldwaError
from rldwa.safeio import load_npz, read_text

STATE = "state.json"
WEIGHTS, REPLAY, META = "weights.pt", "replay.npz", "meta.json"
NAME = re.compile(r"ckpt_[0-9]{9}")
REPLAY_KEYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")
#: Bytes a checkpoint's weights (uncompressed) and replay arrays may hold.
MAX_WEIGHT_BYTES = 4 * 1024**3
MAX_REPLAY_BYTES = 16 * 1024**3


def ckpt_dir(out: Path) -> Path:
    """The checkpoint folder of a training output folder."""
    return Path(out) / "checkpoints"


def confined(folder: Path, name: Any, what: str = "checkpoint") -> Path:
    """``folder / name`` for a plain checkpoint name; refuse anything that could lead outside.

    Raises
    ------
    RldwaError
        ``name`` is not a string ``ckpt_<9 digits>`` (absolute paths, ``..`` and separators
        are refused), or it resolves outside ``folder`` (a symlink).
    """
    if not isinstance(name, str) or not NAME.fullmatch(name):
        shown = repr(name)[:60]
        raise RldwaError(f"{what} name {shown} in {folder / STATE} is not a plain "
                         f"ckpt_<steps> name (paths are refused)")
    path = folder / name
    root = folder.resolve()
    if not path.resolve().is_relative_to(root):
        raise RldwaError(f"{what} {path} leads outside {folder}")
    return path


def read_state(out: Path) -> dict[str, Any] | None:
    """The latest checkpoint record of ``out`` (None when there is none), validated.

    Raises
    ------
    RldwaError
        ``state.json`` is unreadable or not an object, names a checkpoint by a path, or the
        checkpoint's files are missing.
    """
    d = ckpt_dir(out)
    p = d / STATE
    if not p.exists():
        return None
    try:
        state = json.loads(read_text(p, 16 * 1024 * 1024, "checkpoint state"))
    except json.JSONDecodeError as exc:
        raise RldwaError(f"cannot read checkpoint state {p}: {exc}") from None
    if not isinstance(state, dict):
        raise RldwaError(f"checkpoint state {p} is not a JSON object")
    folder = confined(d, state.get("checkpoint"))
    for f in (WEIGHTS, REPLAY, META):
        if not (folder / f).is_file():
            raise RldwaError(f"checkpoint {folder.name!r} named in {p} is missing {f}")
    if not isinstance(state.get("steps"), int) or state["steps"] < 0:
        raise RldwaError(f"checkpoint state {p}: steps must be a non-negative integer")
    return state


def load_weights(path: Path) -> dict[str, Any]:
    import pickle

    import torch

    try:
        with zipfile.ZipFile(path) as zf:
            total = sum(i.file_size for i in zf.infolist())
    except (OSError, zipfile.BadZipFile) as exc:
        raise RldwaError(f"checkpoint weights {path} are not a torch archive: {exc}") from None
    if total > MAX_WEIGHT_BYTES:
        raise RldwaError(f"checkpoint weights {path} hold {total} bytes, more than the limit "
                         f"of {MAX_WEIGHT_BYTES}")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, OSError, EOFError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RldwaError(f"checkpoint weights {path} refused (only tensors are loaded): "
                         f"{first[:160]}") from None
    if not isinstance(data, dict) or not isinstance(data.get("params"), dict):
        raise RldwaError(f"checkpoint weights {path} are not a rldwa checkpoint")
    return data


def same_structure(got: Any, want: Any, where: str) -> None:
    """Recursively compare a loaded state dict with the model's own (keys, tensor shapes)."""
    import torch

    if isinstance(want, torch.Tensor):
        if not isinstance(got, torch.Tensor) or got.shape != want.shape or got.dtype != want.dtype:
            raise RldwaError(f"checkpoint {where} does not match the model")
    elif isinstance(want, dict):
        if not isinstance(got, dict) or set(got) != set(want):
            raise RldwaError(f"checkpoint {where} does not match the model")
        for k in want:
            same_structure(got[k], want[k], f"{where}.{k}")


def check_optimizer(got: Any, want: dict[str, Any], params: list[Any], where: str) -> None:
    import torch

    if not isinstance(got, dict) or set(got) != {"state", "param_groups"}:
        raise RldwaError(f"checkpoint {where} is not an optimizer state")
    groups = got["param_groups"]
    if not isinstance(groups, list) or len(groups) != len(want["param_groups"]):
        raise RldwaError(f"checkpoint {where} has the wrong parameter groups")
    for g, w in zip(groups, want["param_groups"], strict=True):
        if not isinstance(g, dict) or g.get("params") != w["params"]:
            raise RldwaError(f"checkpoint {where} has the wrong parameter groups")
    index = [i for w in want["param_groups"] for i in w["params"]]
    shapes = {i: p.shape for i, p in zip(index, params, strict=True)}
    state = got["state"]
    if not isinstance(state, dict) or not set(state) <= set(shapes):
        raise RldwaError(f"checkpoint {where} holds state of unknown parameters")
    for i, s in state.items():
        for k, v in (s.items() if isinstance(s, dict) else [("?", None)]):
            if not isinstance(v, torch.Tensor) or (v.ndim and v.shape != shapes[i]):
                raise RldwaError(f"checkpoint {where} state {i}.{k} does not match the model")


class CheckpointData(NamedTuple):
    """A checkpoint's files, read and checked on their own (before any model is built).

    Attributes
    ----------
    name : str
        ``ckpt_<steps>``.
    weights : dict
        ``params`` (SB3 state dicts), ``torch_rng``, optionally ``log_ent_coef`` (tensors).
    meta : dict
        Counters, epsilon, random states, schedule (JSON).
    arrays : dict of ndarray
        Replay buffer arrays and NumPy's random key.
    """

    name: str
    weights: dict[str, Any]
    meta: dict[str, Any]
    arrays: dict[str, np.ndarray]


def read_checkpoint(out: Path, state: dict[str, Any]) -> CheckpointData:
    """Read ``state``'s checkpoint without unpickling: tensors only, JSON, plain arrays.

    Raises
    ------
    RldwaError
        A name leads outside the folder, a file is a pickle, oversize or malformed.
    """
    folder = confined(ckpt_dir(out), state.get("checkpoint"))
    data = load_weights(folder / WEIGHTS)
    meta = load_meta(folder / META)
    arrays = load_npz(folder / REPLAY, MAX_REPLAY_BYTES, "checkpoint replay buffer")
    if set(arrays) != {*REPLAY_KEYS, "numpy_rng_key"}:
        raise RldwaError(f"checkpoint {folder.name}: replay arrays are "
                         f"{sorted(arrays)[:8]}, expected {[*REPLAY_KEYS, 'numpy_rng_key']}")
    return CheckpointData(folder.name, data, meta, arrays)


def load_meta(path: Path) -> dict[str, Any]:
    try:
        meta = json.loads(read_text(path, 1024 * 1024, "checkpoint meta"))
    except json.JSONDecodeError as exc:
        raise RldwaError(f"cannot read checkpoint meta {path}: {exc}") from None
    need = {"steps": int, "episodes": int, "epsilon": float, "replay_pos": int,
            "replay_full": bool, "replay_size": int, "eps_rng": dict, "numpy_rng": dict,
            "action_space_rng": dict, "schedule": dict}
    if not isinstance(meta, dict):
        raise RldwaError(f"checkpoint meta {path} is not a JSON object")
    for k, t in need.items():
        v = meta.get(k)
        ok = isinstance(v, t) and not (t is int and isinstance(v, bool))
        if t is float:
            ok = isinstance(v, (int, float)) and not isinstance(v, bool)
        if not ok:
            raise RldwaError(f"checkpoint meta {path}: {k} is missing or has the wrong type")
    return meta
