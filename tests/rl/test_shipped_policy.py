"""The shipped policy: a complete card, and it tracks better than the heuristic."""

from __future__ import annotations

import numpy as np
import pytest

from rldwa.control.heading import ProportionalHeading, SacHeading, ZeroHeading
from rldwa.control.policy import NumpyPolicy, default_policy_path
from rldwa.rl.evaluate_heading import run_heading
from rldwa.world.registry import load_scenario

pytestmark = pytest.mark.skipif(not default_policy_path().is_file(), reason="no shipped policy")


def test_card_is_complete() -> None:
    pol = NumpyPolicy.load(default_policy_path())
    card = pol.card
    assert card["obs"]["kind"] == "paper" and card["obs"]["size"] == 3
    assert pol.net_arch == [512, 256, 256] and card["action"]["scale"] == 1.5
    t = card["training"]
    for key in ("preset", "seed", "steps", "wall_time_s", "git_commit"):
        assert key in t
    assert t["preset"]["name"] == "quick"
    ev = card["evaluation"]
    assert ev["beats_proportional"] and ev["beats_zero"]
    assert set(ev["summary"]) == {"sac", "proportional", "zero"}


def test_tracks_better_than_the_heuristic_on_a_paper_scenario() -> None:
    sc = load_scenario("s2-narrow")
    sac = run_heading(SacHeading.load(), sc, max_steps=400)
    prop = run_heading(ProportionalHeading(), sc, max_steps=400)
    zero = run_heading(ZeroHeading(), sc, max_steps=400)
    assert sac["dtheta_mean_deg"] < prop["dtheta_mean_deg"] < zero["dtheta_mean_deg"]
    assert sac["collisions"] == 0


def test_policy_is_bounded_and_odd_enough() -> None:
    pol = NumpyPolicy.load(default_policy_path())
    rng = np.random.default_rng(0)
    obs = rng.uniform([0.3, -np.pi, -1.5], [8, np.pi, 1.5], (500, 3)).astype(np.float32)
    w = pol.act(obs)
    assert np.all(np.abs(w) <= 1.5)
    # it turns toward the person: a person well to the left gives a left turn, and vice versa
    left = pol.act(np.array([2.0, 1.0, 0.0], np.float32))
    right = pol.act(np.array([2.0, -1.0, 0.0], np.float32))
    assert left > 0.3 and right < -0.3
