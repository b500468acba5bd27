"""Hostile checkpoints and bags through the CLI (one capped subprocess for the group).

A checkpoint folder crafted by hand (no training needed) whose ``weights.pt`` is a pickle that
would run a shell command: ``rldwa train --resume`` must refuse it in one line and the command
must never run. A bag whose odometry sits at 1e300 m with no ``--map`` must be refused before
the free-space grid is built; a parameter file of "billion laughs" before the follower is built.
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _hostile import assert_refused, listing, run_group

from rldwa.rl.presets import PRESETS
from rldwa.types import LaserScan, Odometry

ROS2_TESTS = Path(__file__).resolve().parents[1] / "ros2" / "_rosbag_tools.py"


class _RunsCode:
    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def _crafted_checkpoint(out: Path, marker: Path, name: str = "ckpt_000000100") -> None:
    import torch

    d = out / "checkpoints"
    (d / "ckpt_000000100").mkdir(parents=True)
    torch.save({"params": _RunsCode(marker)}, d / "ckpt_000000100" / "weights.pt")
    np.savez(d / "ckpt_000000100" / "replay.npz", x=np.zeros(1))
    (d / "ckpt_000000100" / "meta.json").write_text("{}")
    (d / "ckpt_000000100" / "replay.pkl").write_bytes(b"never read")
    state = {"checkpoint": name, "steps": 100, "preset": PRESETS["quick"].to_dict(),
             "obs": "paper", "seed": 0}
    (d / "state.json").write_text(json.dumps(state))


def _bag(path: Path, x: float) -> Path:
    spec = importlib.util.spec_from_file_location("_rosbag_tools", ROS2_TESTS)
    tools = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("_rosbag_tools", tools)
    spec.loader.exec_module(tools)  # type: ignore[union-attr]
    times = np.array([0.0, 0.05, 0.1])
    scans = [LaserScan(np.full(36, 3.0), -np.pi, np.pi / 18, 0.15, 12.0, t) for t in times]
    odoms = [Odometry(x, 1.0, 0.0, stamp=t) for t in times]
    rec = tools.Recording(times, scans, odoms, [None] * 3, np.zeros((3, 2)), np.zeros((3, 3)))
    return tools.write_bag(path, rec, scan_every=1)


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    pytest.importorskip("rosbags")
    d = tmp_path_factory.mktemp("state")
    marker = d / "pwned"
    _crafted_checkpoint(d / "evil", marker)
    _crafted_checkpoint(d / "escape", marker, name="../../../etc")
    _bag(d / "far_bag", 1e300)
    _bag(d / "ok_bag", 1.0)
    lol = ['a0: &a0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    lol += [f"a{i}: &a{i} [{','.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 9)]
    (d / "laughs.yaml").write_text("\n".join(lol) + "\n")
    cases = {
        "resume_pickled_weights": (["train", "--out", "evil", "--resume", "--quiet", "--no-eval"],
                                   "refused (only tensors are loaded)"),
        "resume_path_escape": (["train", "--out", "escape", "--resume", "--quiet"],
                               "is not a plain ckpt_<steps> name"),
        "replay_position_1e300": (["replay", "far_bag", "--controller", "omni-p", "--out",
                                   "c.csv"], "free-space map around the positions"),
        "replay_params_laughs": (["replay", "ok_bag", "--controller", "omni-p", "--params",
                                  "laughs.yaml", "--out", "c.csv"], "YAML expands to more than"),
    }
    before = listing(d)
    got = run_group([{"argv": a, "cwd": str(d), "timeout": 60} for a, _ in cases.values()])
    return {"cases": cases, "got": dict(zip(cases, got, strict=True)), "marker": marker,
            "before": before, "after": listing(d)}


@pytest.mark.parametrize("cid", ["resume_pickled_weights", "resume_path_escape",
                                 "replay_position_1e300", "replay_params_laughs"])
def test_refused_in_one_line(results: dict[str, Any], cid: str) -> None:
    assert_refused(results["got"][cid], re.escape(results["cases"][cid][1]))


def test_the_pickle_never_ran_and_nothing_was_written(results: dict[str, Any]) -> None:
    assert not results["marker"].exists()
    assert results["after"] == results["before"]
