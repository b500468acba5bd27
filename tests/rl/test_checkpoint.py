"""Checkpoints load without unpickling: crafted files are refused and never run code."""

from __future__ import annotations

import json
import os
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from rldwa.errors import RldwaError
from rldwa.rl.checkpoint import confined
from rldwa.rl.train import read_state, train

torch.set_num_threads(1)

TINY = dict(net_arch=(8,), learning_starts=20, checkpoint_every=30, episode_steps=30,
            batch_size=8, buffer_size=500, start_every=100, val_every=0)
KW = dict(threads=1, evaluate=False, progress=False, tensorboard=False)


class _RunsCode:
    """Unpickling this runs a shell command that creates ``marker``."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ckpt") / "run"
    train("quick", out=out, steps=30, **KW, **TINY)
    return out


def _copy(run: Path, tmp_path: Path) -> tuple[Path, Path]:
    out = tmp_path / "run"
    shutil.copytree(run, out)
    state = read_state(out)
    return out, out / "checkpoints" / state["checkpoint"]


def _resume(out: Path) -> None:
    train("quick", out=out, steps=40, resume=True, **KW)


def test_pickled_weights_are_refused_and_never_run(run: Path, tmp_path: Path) -> None:
    out, ck = _copy(run, tmp_path)
    marker = tmp_path / "pwned"
    torch.save({"params": _RunsCode(marker)}, ck / "weights.pt")  # a pickle with a payload
    with pytest.raises(RldwaError, match="refused"):
        _resume(out)
    assert not marker.exists()


def test_pickled_replay_buffer_is_refused_and_never_run(run: Path, tmp_path: Path) -> None:
    out, ck = _copy(run, tmp_path)
    marker = tmp_path / "pwned"
    payload = np.empty(1, dtype=object)
    payload[0] = _RunsCode(marker)
    np.savez(ck / "replay.npz", observations=payload)
    with pytest.raises(RldwaError, match="objects"):
        _resume(out)
    assert not marker.exists()
    # An old-format SB3 replay pickle beside it is never opened.
    (ck / "replay.pkl").write_bytes(pickle.dumps(_RunsCode(marker)))
    with pytest.raises(RldwaError):
        _resume(out)
    assert not marker.exists()


@pytest.mark.parametrize("name", ["/etc", "../../outside", "ckpt_000000030/../..", "x.zip", 7,
                                  None])
def test_state_paths_are_confined(run: Path, tmp_path: Path, name: object) -> None:
    out, _ = _copy(run, tmp_path)
    p = out / "checkpoints" / "state.json"
    state = json.loads(p.read_text())
    state["checkpoint"] = name
    p.write_text(json.dumps(state))
    with pytest.raises(RldwaError, match="plain ckpt_<steps> name"):
        _resume(out)


def test_symlink_out_of_the_folder_is_refused(run: Path, tmp_path: Path) -> None:
    out, ck = _copy(run, tmp_path)
    elsewhere = tmp_path / "elsewhere"
    shutil.move(ck, elsewhere)
    ck.symlink_to(elsewhere, target_is_directory=True)
    with pytest.raises(RldwaError, match="outside"):
        confined(out / "checkpoints", ck.name)


def test_mismatched_arrays_are_refused(run: Path, tmp_path: Path) -> None:
    out, ck = _copy(run, tmp_path)
    with np.load(ck / "replay.npz") as z:
        arrays = dict(z)
    arrays["actions"] = arrays["actions"][:3]
    np.savez(ck / "replay.npz", **arrays)
    with pytest.raises(RldwaError, match="actions"):
        _resume(out)


def test_a_valid_checkpoint_resumes_and_leaves_no_temporaries(run: Path, tmp_path: Path) -> None:
    out, _ = _copy(run, tmp_path)
    _resume(out)
    assert read_state(out)["steps"] == 40
    assert not [p for p in (out / "checkpoints").iterdir() if p.name.startswith(".")]


def test_a_failed_write_keeps_the_previous_checkpoint(run: Path, tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """A crash while a checkpoint is written leaves the previous one named and intact."""
    from rldwa.rl import checkpoint as ck

    out, folder = _copy(run, tmp_path)
    before = read_state(out)

    def boom(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(ck.np, "savez", boom)
    with pytest.raises(RldwaError, match="cannot write checkpoint"):
        _resume(out)
    monkeypatch.undo()
    assert read_state(out) == before and folder.is_dir()
    assert not [p for p in (out / "checkpoints").iterdir() if p.name.startswith(".")]
    _resume(out)  # and it still resumes
    assert read_state(out)["steps"] == 40
