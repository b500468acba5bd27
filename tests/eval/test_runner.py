"""Closed-loop evaluation runs through the whole stack."""

from __future__ import annotations

import dataclasses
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
    assert m.wall_collisions == 0 and m.person_contacts == 0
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
                "dtheta_rmse_deg", "dtheta_mae_deg", "in_view_fraction", "wall_collisions",
                "person_contacts", "min_person_distance_m", "mean_person_distance_m",
                "time_too_close_s", "target_switches", "time_on_wrong_person_s", "lost_events",
                "reacquire_time_s", "stuck_s", "final_mode", "final_reason", "steps", "profile",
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
    assert run["wall_collisions"] == 0 and run["person_contacts"] == 0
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
    assert rl.wall_collisions == 0 and rl.person_contacts == 0
    assert rl.dtheta_mae_deg < p.dtheta_mae_deg
    assert rl.in_view_fraction >= 0.99


def test_random_scenario_is_seeded_end_to_end(tmp_path: Path, monkeypatch) -> None:
    """Two identical `evaluate --scenario random --seed 3` commands give the same metrics.json,
    every run and every figure use the one apartment drawn from that seed."""
    from rldwa.eval import report

    drawn = []
    monkeypatch.setattr(report, "plot_trajectory",
                        lambda sc, log, path, title="": drawn.append((sc, log)))
    docs = []
    for k in range(2):
        js = tmp_path / f"{k}.json"
        assert main(["evaluate", "--scenario", "random", "--seed", "3", "--runs", "2",
                     "--controller", "omni-p", "--json", str(js), "--plots",
                     str(tmp_path / "plots"), "--quiet", "--profile", "ideal"]) == 0
        docs.append(js.read_bytes())
    assert docs[0] == docs[1]
    runs = json.loads(docs[0])["runs"]
    assert [r["scenario"] for r in runs] == ["random-3", "random-3"]
    assert [r["seed"] for r in runs] == [3, 4]
    apartment = load_scenario("random", seed=3)
    assert len(drawn) == 4
    for sc, log in drawn:  # the figure's world is the one the robot drove in
        np.testing.assert_array_equal(sc.grid.data, apartment.grid.data)
        np.testing.assert_allclose(log["robot"][0], list(apartment.robot_start), atol=1e-9)
        np.testing.assert_allclose(log["person"][0], apartment.person.waypoints[0], atol=1e-9)


@pytest.mark.parametrize("sway", [0.02, 0.0])
def test_under_real_the_first_pose_is_the_start_and_the_person_sways_off_the_route(
        sway: float) -> None:
    """Why the test above pins ``--profile ideal``: under ``real`` the robot's first logged
    pose is still exactly the scenario's start, but the person's body centre sways sideways by
    ``person.sway_amplitude sin(phi)`` with a random phase per run (the gait, not a seeding
    bug): off the first waypoint by at most the amplitude, perpendicular to the first leg."""
    from rldwa.config import load_config
    from rldwa.eval.sweep import set_key
    from rldwa.sim.simulator import Simulator

    apartment = load_scenario("random", seed=3)
    cfg = set_key(load_config(None, profile="real"), "person.sway_amplitude", sway)
    firsts = []
    for seed in (3, 3, 4):
        sim = Simulator(apartment, cfg, rng=np.random.default_rng(seed))
        log = sim.log.to_arrays()
        np.testing.assert_allclose(log["robot"][0], list(apartment.robot_start), atol=1e-12)
        firsts.append(log["person"][0])
    w0, w1 = (np.asarray(w, float) for w in apartment.person.waypoints[:2])
    leg = (w1 - w0) / np.linalg.norm(w1 - w0)
    off = [f - w0 for f in firsts]
    np.testing.assert_array_equal(firsts[0], firsts[1])            # same seed, same sway
    for o in off:
        assert np.linalg.norm(o) <= sway + 1e-12 and abs(float(o @ leg)) < 1e-9
    assert (np.linalg.norm(off[0] - off[2]) > 1e-4) == (sway > 0)  # another seed, another phase


def test_evaluate_loads_each_scenario_and_the_policy_once(monkeypatch) -> None:
    from types import SimpleNamespace

    from rldwa.eval import runner

    calls: dict[str, list] = {"scenario": [], "policy": [], "runs": []}
    real_scenario, real_policy = runner.load_scenario, runner.load_policy
    monkeypatch.setattr(runner, "load_scenario",
                        lambda *a, **k: calls["scenario"].append(a) or real_scenario(*a, **k))
    monkeypatch.setattr(runner, "load_policy",
                        lambda *a, **k: calls["policy"].append(a) or real_policy(*a, **k))

    def fake_run(scenario, controller, seed, config, policy, **kw):
        calls["runs"].append((scenario, policy))
        return runner.RunResult(SimpleNamespace(scenario=scenario.name, controller=controller),
                                {}, scenario)

    monkeypatch.setattr(runner, "run_episode", fake_run)
    res = evaluate(["s1-u-path", "s2-narrow"], ["omni-rl", "diff"], 3, progress=False)
    assert len(calls["scenario"]) == 2 and len(calls["policy"]) == 1
    assert len(calls["runs"]) == len(res) == 12
    assert len({id(p) for _, p in calls["runs"]}) == 1  # one policy object for every run
    assert [r.scenario.name for r in res[:6]] == ["s1-u-path"] * 6
    assert len({id(r.scenario) for r in res}) == 2


def test_scenarios_are_checked_with_the_runs_radii() -> None:
    from rldwa.config import Config, merge_config

    big = merge_config(Config(), {"robot": {"radius": 0.6}})
    with pytest.raises(RldwaError, match=r"robot radius 0\.60"):
        evaluate(["s3-clutter"], ["diff"], 1, config=big, progress=False)


def test_a_slower_walk_keeps_the_scenarios_time_after_the_walk() -> None:
    from rldwa.eval.runner import SPEED_JITTER, vary_scenario

    base = load_scenario("random", seed=3)
    margin = base.duration - base.person.walk_time
    for seed in range(20):
        v = vary_scenario(base, np.random.default_rng(seed))
        slower = v.person.speed < base.person.speed
        assert abs(v.person.speed / base.person.speed - 1.0) <= SPEED_JITTER
        assert v.duration - v.person.walk_time >= margin - 1e-9
        assert (v.duration > base.duration) == slower
    cut = dataclasses.replace(base, duration=0.5 * base.person.walk_time)  # ends mid-walk
    assert vary_scenario(cut, np.random.default_rng(0)).duration == cut.duration
