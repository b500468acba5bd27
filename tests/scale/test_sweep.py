"""Ray sweeps: same metrics as a local evaluate; a killed training task resumes; helpers."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from rldwa.errors import RldwaError
from rldwa.scale.sweep import (
    best_row,
    card_quality,
    mean_std_ci,
    parse_grid,
    parse_seeds,
    seed_table,
)


def test_parse_seeds_and_grid() -> None:
    assert parse_seeds("0-3,7") == [0, 1, 2, 3, 7]
    assert parse_seeds("5") == [5]
    for bad in ("3-1", "a", "-2", "1,,"):
        with pytest.raises(RldwaError, match="--seeds"):
            parse_seeds(bad)
    assert parse_grid(["dwa.path_dist_scale=16,32"]) == {"dwa.path_dist_scale": [16.0, 32.0]}
    with pytest.raises(RldwaError, match="--grid"):
        parse_grid(["path_dist_scale=1"])


def test_mean_std_ci_student_t() -> None:
    s = mean_std_ci([1.0, 2.0, 3.0, 4.0, 5.0])
    assert s["mean"] == 3.0 and s["std"] == pytest.approx(1.5811388)
    assert s["ci95"] == pytest.approx(2.776445 * 1.5811388 / 5 ** 0.5, rel=1e-5)
    assert mean_std_ci([2.0])["n"] == 1 and mean_std_ci([])["n"] == 0
    rows = [{"seed": k, "steps": 10, "resumed_from": 0, "wall_time_s": 1.0,
             "dtheta_mae_deg": float(k), "domega_abs_mean": 0.1, "val_reward": 0.5} for k in (0, 1)]
    table = seed_table(rows)
    assert "| **mean** | | | | 0.500 |" in table and table.count("\n") == 2 + 2 + 3


def test_card_quality_reads_the_perceived_checks_and_ranks_by_them() -> None:
    def summary(mae: float) -> dict:
        return {"summary": {"sac": {"dtheta_mae_deg": mae, "domega_abs_mean": 0.05}}}

    card = {"selection": {"reward": 0.6}, "evaluation": {
        **summary(1.0), "perceived": {"checks": {"profile": summary(2.5),
                                                 "latest@0.2s": summary(3.0)}}}}
    q = card_quality(card)
    assert q == {"dtheta_mae_deg": 1.0, "dtheta_mae_profile_deg": 2.5,
                 "dtheta_mae_latest_deg": 3.0, "domega_abs_mean": 0.05, "val_reward": 0.6}
    ideal_only = card_quality({"evaluation": summary(0.7)})
    assert ideal_only["dtheta_mae_profile_deg"] is None and ideal_only["val_reward"] is None
    # the profile's check decides when every seed has it, not the ground-truth one
    rows = [{"seed": 0, "dtheta_mae_deg": 0.5, "dtheta_mae_profile_deg": 3.0},
            {"seed": 1, "dtheta_mae_deg": 0.9, "dtheta_mae_profile_deg": 2.0}]
    assert best_row(rows)["seed"] == 1
    assert best_row([{**r, "dtheta_mae_profile_deg": None} for r in rows])["seed"] == 0


def test_sweep_train_defaults_are_rldwa_train_s() -> None:
    """The seeds of a sweep follow the shipped policy's recipe: latency obs, real, randomised."""
    from rldwa.cli import build_parser
    from rldwa.cli_args import config_from_args

    args = build_parser().parse_args(["sweep", "train", "--seeds", "0-4"])
    assert (args.obs, args.no_randomize, args.preset) == ("latency", False, "quick")
    assert args.mirror is None  # train's default: mirrored
    assert build_parser().parse_args(["sweep", "train", "--no-mirror"]).mirror is False
    from rldwa.cli_args import OBS_CHOICES
    from rldwa.control.observation import OBS_KINDS

    assert OBS_CHOICES == OBS_KINDS
    assert config_from_args(args).sim.profile == "real"
    train_args = build_parser().parse_args(["train"])
    assert config_from_args(train_args).sim.profile == "real"
    for what in ("evaluate", "gains"):
        extra = ["--grid", "dwa.path_dist_scale=1"] if what == "gains" else []
        a = build_parser().parse_args(["sweep", what, "--scenario", "s1-u-path", "--profile",
                                       "ideal", "--set", "perception.latency_s=0.1", *extra])
        cfg = config_from_args(a)
        assert cfg.sim.profile == "ideal" and cfg.perception.latency_s == 0.1


def test_sweep_without_ray_exits_2(tmp_path: Path) -> None:
    code = ("import sys; sys.modules['ray'] = None\n"
            "from rldwa.cli import main\n"
            "sys.exit(main(['sweep', 'evaluate', '--scenario', 's1-u-path', '--runs', '1']))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "pip install 'rldwa[scale]'" in p.stderr


ray = pytest.importorskip("ray")


@pytest.mark.parametrize("what, bad, names", [
    ("evaluate", ["--params", "missing.yaml"], "missing.yaml"),
    ("gains", ["--set", "bogus.key=1"], "bogus"),
    ("train", ["--profile", "noisy"], "--profile"),
])
def test_sweep_profile_arguments_fail_in_one_line(capsys, tmp_path: Path, what: str,
                                                  bad: list[str], names: str) -> None:
    """A bad --params / --set / --profile on a sweep is one line naming it, before Ray starts."""
    from cli_errors import one_line_error

    extra = {"evaluate": ["--scenario", "s1-u-path"], "train": ["--out", str(tmp_path / "o")],
             "gains": ["--scenario", "s1-u-path", "--grid", "dwa.path_dist_scale=1"]}[what]
    assert names in one_line_error(capsys, ["sweep", what, *extra, *bad])
    assert not (tmp_path / "o").exists()


@pytest.fixture(scope="module")
def local_ray():
    from rldwa.scale.cluster import connect

    try:
        connect(None, num_cpus=2)
    except RldwaError as exc:  # e.g. the raylet's 30 s startup limit on an overloaded machine
        pytest.skip(f"a local Ray did not start here: {exc}")
    yield ray
    ray.shutdown()


def test_sweep_evaluate_equals_local_evaluate(local_ray, tmp_path: Path) -> None:
    from rldwa.eval.report import write_report
    from rldwa.eval.runner import evaluate
    from rldwa.scale.sweep import sweep_evaluate

    args = (["s1-u-path"], ["omni-p", "diff"], 1)  # two tasks over the two CPUs
    local = evaluate(*args, seed=3, progress=False)
    remote = sweep_evaluate(*args, seed=3)
    write_report(local, json_path=tmp_path / "local.json")
    write_report(remote, json_path=tmp_path / "ray.json")
    assert (tmp_path / "local.json").read_bytes() == (tmp_path / "ray.json").read_bytes()
    assert len(json.loads((tmp_path / "ray.json").read_text())["runs"]) == 2


TINY = dict(net_arch=(8, 8), learning_starts=30, checkpoint_every=60, episode_steps=40,
            batch_size=8, buffer_size=1000, eps_decay=0.5, start_every=1, val_every=0)


@pytest.mark.slow  # a local Ray plus two tiny trainings and a retry: minutes on a shared machine
def test_killed_training_task_resumes_from_its_checkpoint(local_ray, tmp_path: Path) -> None:
    """SIGKILL the worker of seed 1 after its first checkpoint: Ray retries the task, which
    resumes from that checkpoint (worker.json says so) and the sweep finishes both seeds."""
    from rldwa.scale.sweep import sweep_train

    out = tmp_path / "sweep"
    killed: list[int] = []

    def killer() -> None:
        state, info = out / "seed_1" / "checkpoints" / "state.json", out / "seed_1" / "worker.json"
        deadline = time.time() + 600
        while time.time() < deadline and not killed:
            if state.is_file() and info.is_file():
                pid = json.loads(info.read_text())["pid"]
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
            time.sleep(0.05)

    t = threading.Thread(target=killer, daemon=True)
    t.start()
    rec = sweep_train([0, 1], out, preset="quick", steps=400, evaluate=False, **TINY)
    t.join(timeout=1)
    assert killed, "the training task finished before it could be killed"
    rows = {r["seed"]: r for r in rec["rows"]}
    assert rows[1]["steps"] == 400 and rows[1]["resumed_from"] >= 60
    assert rows[0]["steps"] == 400 and rows[0]["resumed_from"] == 0
    assert json.loads((out / "seed_1" / "worker.json").read_text())["pid"] != killed[0]
    assert (out / "best" / "omni_yaw_sac.npz").is_file()
    card = json.loads((out / "best" / "omni_yaw_sac.json").read_text())
    assert card["sweep"]["seeds"] == [0, 1] and "| **95 % CI +-**" in (out / "table.md").read_text()
