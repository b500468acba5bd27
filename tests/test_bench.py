"""rldwa bench: every figure of DESIGN.md section 5 is produced, positive and finite."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from rldwa.bench import BENCHMARKS, bench_sim, run_benchmarks, write_json
from rldwa.cli import main


def test_lidar_and_world_step_figures() -> None:
    figs = {**run_benchmarks(only=["lidar"], repeats=1), **bench_sim(repeats=1, steps=40)}
    for key in ("lidar_scan_us", "world_steps_per_s", "world_steps_per_s_keypoints",
                "sim_lidar_scan_us"):
        assert math.isfinite(figs[key]) and figs[key] > 0


def test_apartment_generation_figure() -> None:
    figs = run_benchmarks(only=["worlds"], repeats=1)
    assert math.isfinite(figs["apartment_ms"]) and figs["apartment_ms"] > 0


def test_design_keys_are_all_registered() -> None:
    import inspect

    source = "".join(inspect.getsource(fn) for fn in BENCHMARKS.values())
    for key in ("sim_steps_per_s", "dwa_plan_ms", "global_plan_ms", "lidar_scan_us",
                "policy_us", "sort_update_us", "follower_step_ms", "sac_updates_per_s"):
        assert f'"{key}"' in source, key


def test_write_json_is_atomic_and_reports_bad_paths(tmp_path: Path) -> None:
    out = tmp_path / "b.json"
    write_json({"lidar_scan_us": 1.0}, out)
    assert json.loads(out.read_text()) == {"lidar_scan_us": 1.0}
    assert not list(tmp_path.glob("*.tmp"))
    write_json({"a": 1.0}, tmp_path / "new" / "b.json")  # folders are made, as for every output
    assert json.loads((tmp_path / "new" / "b.json").read_text()) == {"a": 1.0}
    with pytest.raises(Exception, match="cannot write"):
        write_json({"a": 1.0}, out / "b.json")  # under a file: one clear error


def test_bench_cli_writes_json(tmp_path: Path, capsys) -> None:
    out = tmp_path / "bench.json"
    assert main(["bench", "--only", "lidar", "--repeats", "1", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["lidar_scan_us"] > 0
    assert "lidar_scan_us" in capsys.readouterr().out


def test_camera_bench_reports_fps_or_a_clear_note() -> None:
    from rldwa.bench.camera import bench_camera
    from rldwa.perception.pose import pose_available

    figs = bench_camera(repeats=1, frames=4)
    if pose_available("mediapipe"):
        assert figs["perception_fps"] > 0 and figs["pose_ms"] > 0
        assert figs["perception_frame_ms"] >= figs["pose_ms"] * 0.5
    else:
        assert set(figs) == {"perception_fps_note"} and "pose" in figs["perception_fps_note"]


def test_rl_figures_on_the_shipped_policy_observation() -> None:
    # The SAC updates run on the shipped policy's observation (latency: 6 inputs); a buffer built
    # for the paper's 3 made `rldwa bench` (all figures) stop with a traceback.
    from rldwa.bench.learning import bench_rl

    figs = bench_rl(repeats=1)
    for key in ("policy_us", "sac_updates_per_s", "sac_updates_per_s_b64"):
        assert math.isfinite(figs[key]) and figs[key] > 0, key
