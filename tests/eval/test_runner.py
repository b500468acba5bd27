"""Closed-loop evaluation runs through the whole stack."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rldwa.cli import main
from rldwa.errors import RldwaError
from rldwa.eval.runner import evaluate, run_episode
from rldwa.world.registry import load_scenario


@pytest.mark.parametrize("controller", ["omni-p", "diff"])
def test_paper_scenario_run_is_collision_free_and_reproducible(controller: str) -> None:
    sc = load_scenario("s1-u-path")
    a = run_episode(sc, controller, seed=3)
    b = run_episode(sc, controller, seed=3)
    assert a.metrics == b.metrics
    np.testing.assert_array_equal(a.log["robot"], b.log["robot"])
    m = a.metrics
    assert m.collisions == 0
    assert m.min_person_distance_m > 0.47  # never touches the person
    assert m.dtheta_mae_deg < 45.0  # it follows: the person stays roughly ahead
    assert m.in_view_fraction > 0.5


def test_omni_keeps_the_person_in_view_better_than_diff() -> None:
    sc = load_scenario("s3-clutter")
    omni = run_episode(sc, "omni-p", seed=0).metrics
    diff = run_episode(sc, "diff", seed=0).metrics
    assert omni.dtheta_mae_deg < diff.dtheta_mae_deg
    assert omni.in_view_fraction >= diff.in_view_fraction


def test_bad_names_fail_before_running() -> None:
    with pytest.raises(RldwaError, match="unknown controller 'tank'"):
        evaluate(["s1-u-path"], ["tank"], 1)
    with pytest.raises(RldwaError, match="s9"):
        evaluate(["s9"], ["diff"], 1)
    with pytest.raises(RldwaError, match="--runs"):
        evaluate(["s1-u-path"], ["diff"], 0)


def test_evaluate_cli_writes_metrics_json_and_plots(tmp_path: Path, capsys) -> None:
    js = tmp_path / "m.json"
    code = main(["evaluate", "--scenario", "s4-wall", "--controller", "diff", "--runs", "1",
                 "--json", str(js), "--plots", str(tmp_path / "plots"), "--quiet"])
    assert code == 0
    doc = json.loads(js.read_text())
    run = doc["runs"][0]
    for key in ("scenario", "controller", "seed", "dtheta_mean_deg", "dtheta_std_deg",
                "dtheta_rmse_deg", "dtheta_mae_deg", "in_view_fraction", "collisions",
                "min_person_distance_m", "mean_person_distance_m", "steps", "profile",
                "dtheta_uwb_mae_deg"):
        assert key in run
    assert doc["summary"][0]["runs"] == 1
    assert (tmp_path / "plots" / "s4-wall_diff_seed0.png").stat().st_size > 10_000
    assert "| s4-wall | diff |" in capsys.readouterr().out


def test_omni_dwa_follows_through_s1_from_the_cli(tmp_path: Path, capsys) -> None:
    js = tmp_path / "m.json"
    code = main(["evaluate", "--scenario", "s1-u-path", "--controller", "omni-dwa", "--runs", "1",
                 "--seed", "0", "--json", str(js), "--quiet", "--profile", "ideal"])
    assert code == 0
    run = json.loads(js.read_text())["runs"][0]
    assert run["controller"] == "omni-dwa" and run["seed"] == 0
    assert run["collisions"] == 0
    assert run["min_person_distance_m"] > 0.47
    assert run["mean_person_distance_m"] < 3.5  # it keeps up with the person
    assert run["in_view_fraction"] > 0.0
    assert "| s1-u-path | omni-dwa |" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["evaluate", "--scenario", "nowhere", "--controller", "diff", "--runs", "1"], "nowhere"),
        (["evaluate", "--scenario", "s1-u-path", "--controller", "tank"], "tank"),
        (["evaluate", "--scenario", "s1-u-path", "--runs", "x"], "invalid int"),
        (["bench", "--only", "warp"], "unknown benchmark"),
        (["demo", "--jobs", "0"], "--jobs"),
        (["demo", "--out", "/proc/rldwa-cannot-exist", "--runs", "1"], "cannot write to"),
        (["evaluate", "--scenario", "s1-u-path", "--runs", "1", "--json", "/proc/x/m.json"],
         "cannot write to"),
    ],
)
def test_cli_errors_are_one_line_exit_2(argv: list[str], needle: str, capsys) -> None:
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2
    assert needle in err and len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


def test_shipped_policy_beats_the_heuristic_in_closed_loop() -> None:
    """RL-DWA with the shipped SAC policy, real perception pipeline, measured on ground truth."""
    sc = load_scenario("s2-narrow")
    rl = run_episode(sc, "omni-rl", seed=1).metrics
    p = run_episode(sc, "omni-p", seed=1).metrics
    assert rl.collisions == 0
    assert rl.dtheta_mae_deg < p.dtheta_mae_deg
    assert rl.in_view_fraction >= 0.99
