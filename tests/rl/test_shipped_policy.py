"""The shipped policy: a card consistent with its weights and observation, it tracks better
than the heuristic, and it survives the perception latency it was randomised over."""

from __future__ import annotations

import numpy as np
import pytest

from rldwa.control.heading import HeadingInput, ProportionalHeading, SacHeading, ZeroHeading
from rldwa.control.observation import obs_spec
from rldwa.control.policy import NumpyPolicy, default_policy_path
from rldwa.rl.evaluate_heading import run_heading
from rldwa.world.registry import load_scenario

pytestmark = pytest.mark.skipif(not default_policy_path().is_file(), reason="no shipped policy")


def test_card_is_complete_and_matches_the_observation() -> None:
    pol = NumpyPolicy.load(default_policy_path())
    card = pol.card
    spec = obs_spec(card["obs"]["kind"], omega_max=card["action"]["scale"])
    assert card["obs"]["names"] == list(spec.names) and pol.obs_size == spec.size
    np.testing.assert_allclose(card["obs"]["low"], spec.low)
    np.testing.assert_allclose(card["obs"]["high"], spec.high)
    assert card["action"]["scale"] == 1.5
    t = card["training"]
    for key in ("preset", "seed", "steps", "wall_time_s", "git_commit", "profile", "randomize"):
        assert key in t
    assert pol.net_arch == list(t["preset"]["net_arch"])
    if t["randomize"]:  # trained on what the robot sees, over the ranges
        from rldwa.rl.env import DR_RANGES

        assert t["perceive"] and set(t["randomize"]) == set(DR_RANGES)
        checks = card["evaluation"]["perceived"]["checks"]
        assert checks and all(c["beats_proportional"] for c in checks.values())
    ev = card["evaluation"]
    assert ev["beats_proportional"] and ev["beats_zero"]
    assert set(ev["summary"]) == {"sac", "proportional", "zero"}


def test_tracks_better_than_the_heuristic_on_a_paper_scenario() -> None:
    sc = load_scenario("s2-narrow")
    sac = run_heading(SacHeading.load(), sc, max_steps=400)
    prop = run_heading(ProportionalHeading(), sc, max_steps=400)
    zero = run_heading(ZeroHeading(), sc, max_steps=400)
    assert sac["dtheta_mae_deg"] < prop["dtheta_mae_deg"] < zero["dtheta_mae_deg"]
    assert sac["collisions"] == 0


def test_no_worse_than_the_heuristic_with_latest_pose_placement_at_0_2_s() -> None:
    """The limit cycle of the old high-gain policy (10.7 deg against the heuristic's 2.7 on
    s1-u-path): placed with the latest pose 0.2 s after capture, the shipped policy must track
    at least as well as the heuristic and stay smooth (no limit cycle)."""
    from rldwa.config import load_config
    from rldwa.eval.sweep import set_key

    cfg = set_key(set_key(load_config(None, profile="real"), "perception.sync", "latest"),
                  "perception.latency_s", 0.2)
    sc = load_scenario("s1-u-path")
    sac = run_heading(SacHeading.load(), sc, cfg, max_steps=400, perceive=True)
    prop = run_heading(ProportionalHeading(), sc, cfg, max_steps=400, perceive=True)
    assert sac["dtheta_mae_deg"] <= prop["dtheta_mae_deg"]
    assert sac["in_view_fraction"] == 1.0 and sac["collisions"] == 0
    assert sac["domega_abs_mean"] < 0.1  # rad/s per step; the limit cycle was ~0.2


def test_policy_is_bounded_and_odd_enough() -> None:
    pol = NumpyPolicy.load(default_policy_path())
    spec = obs_spec(pol.card["obs"]["kind"])
    rng = np.random.default_rng(0)
    obs = rng.uniform(spec.low, spec.high, (500, spec.size)).astype(np.float32)
    w = pol.act(obs)
    assert np.all(np.abs(w) <= 1.5)
    # from rest it turns toward the person, left for a person on the left and right for one on
    # the right (errors up to 0.5 rad, 29 deg; see the card's notes for larger ones)
    for err in (0.2, 0.5):
        for side in (1.0, -1.0):
            o = np.zeros(spec.size, np.float32)
            o[0], o[1] = 2.0, side * err
            if "age" in spec.names:
                o[spec.names.index("age")] = 0.12
            assert side * pol.act(o) > 0.15, (side * err, pol.act(o))


def test_from_rest_it_turns_toward_the_person_at_every_bearing() -> None:
    """As shipped (its card's inference, mirror-symmetric): at rest, with the person anywhere
    from 6 to 179 deg to either side and a measurement 0-0.25 s old, the first command turns
    toward them (the raw actor turned the wrong way at 37-75 deg to the right)."""
    heading = SacHeading.load()
    assert heading.mirror
    for age in (0.0, 0.12, 0.25):
        for th in np.radians(np.arange(6.0, 180.0, 1.0)):
            for side in (1.0, -1.0):
                heading.reset()
                w = heading(HeadingInput(2.0, side * th, 0.0, None, 0.0, age, 0.0, 0.0))
                assert side * w > 0.0, (age, side * th, w)
