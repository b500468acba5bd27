"""The closed-loop heading check on a paper scenario (short runs)."""

from __future__ import annotations

import math

import pytest

from rldwa.control.heading import HeadingInput, ProportionalHeading, ZeroHeading
from rldwa.rl.evaluate_heading import evaluate_heading, format_summary, run_heading
from rldwa.world.registry import load_scenario


class _Recorder(ProportionalHeading):
    def __init__(self) -> None:
        super().__init__()
        self.inputs: list[HeadingInput] = []

    def __call__(self, inp: HeadingInput) -> float:
        self.inputs.append(inp)
        return super().__call__(inp)


def test_run_heading_figures() -> None:
    sc = load_scenario("s1-u-path")
    rec = _Recorder()
    r = run_heading(rec, sc, max_steps=200)
    assert r["steps"] == 200 and len(rec.inputs) == 200
    # omega_prev handed to the controller is its own previous output
    assert rec.inputs[0].omega_prev == 0.0
    assert rec.inputs[1].omega_prev == pytest.approx(1.3 * rec.inputs[0].dtheta)
    z = run_heading(ZeroHeading(), sc, max_steps=200)
    assert z["domega_mean"] == 0.0
    assert r["dtheta_mean_deg"] < z["dtheta_mean_deg"]
    assert 0.0 <= r["in_view_fraction"] <= 1.0 and r["collisions"] >= 0
    assert -4.0 <= r["reward_mean"] <= 1.0 and math.isfinite(r["reward_mean"])


def test_evaluate_heading_summary() -> None:
    sc = load_scenario("s2-narrow")
    res = evaluate_heading({"p": ProportionalHeading(), "zero": ZeroHeading()}, [sc],
                           seeds=(0, 1))
    assert len(res["runs"]) == 4
    s = res["summary"]
    assert set(s) == {"p", "zero"}
    assert s["p"]["per_scenario"]["s2-narrow"]["dtheta_mean_deg"] == pytest.approx(
        s["p"]["dtheta_mean_deg"])
    assert s["p"]["dtheta_mean_deg"] < s["zero"]["dtheta_mean_deg"]
    text = format_summary(res)
    assert "zero" in text and "|dtheta| deg" in text
