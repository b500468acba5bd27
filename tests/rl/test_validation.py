"""The training's validation: conditions named in the preset, followable apartments, paired runs
(short runs: a few dozen steps)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from rldwa.config import load_config
from rldwa.control.policy import NumpyPolicy, default_policy_path
from rldwa.errors import RldwaError
from rldwa.rl.presets import PRESETS, get_preset, parse_val_condition, preset_from_dict
from rldwa.rl.validation import (
    validation_configs,
    validation_reward,
    validation_score,
    validation_worlds,
)


def test_condition_names() -> None:
    assert parse_val_condition("profile") == {}
    assert parse_val_condition("latest@0.25s") == {"perception.sync": "latest",
                                                   "perception.latency_s": 0.25}
    assert parse_val_condition("capture@0s")["perception.latency_s"] == 0.0
    for bad in ("latest", "latest@2s", "later@0.1s", "latest@-1s", "latest@0.1"):
        with pytest.raises(RldwaError, match="val_conditions"):
            parse_val_condition(bad)


def test_preset_knobs_are_checked_and_round_trip() -> None:
    q = PRESETS["quick"]
    assert q.val_paired and q.val_min_view == 0.95 and "latest@0.25s" in q.val_conditions
    assert q.val_score == "mae" and PRESETS["paper"].val_score == "reward"
    assert preset_from_dict(q.to_dict()) == q
    with pytest.raises(RldwaError, match="val_min_view"):
        get_preset("quick", val_min_view=1.5)
    with pytest.raises(RldwaError, match="val_conditions"):
        get_preset("quick", val_conditions=())
    with pytest.raises(RldwaError, match="val_conditions"):
        get_preset("quick", val_conditions=("latest@3s",))
    with pytest.raises(RldwaError, match="val_paired"):
        get_preset("quick", val_paired=1)
    with pytest.raises(RldwaError, match="val_score must be one of reward, mae"):
        get_preset("quick", val_score="loss")
    # a checkpoint from before these knobs validates as it did: 3 apartments, cycled, no filter
    old = {k: v for k, v in q.to_dict().items()
           if k not in ("val_conditions", "val_paired", "val_min_view", "val_score")}
    legacy = preset_from_dict({**old, "val_worlds": 3})
    assert not legacy.val_paired and legacy.val_min_view == 0.0
    assert legacy.val_score == "reward"
    with pytest.raises(RldwaError, match="val_paired has the wrong type"):
        preset_from_dict({**q.to_dict(), "val_paired": "yes"})
    with pytest.raises(RldwaError, match="val_conditions must be a list"):
        preset_from_dict({**q.to_dict(), "val_conditions": [1]})


def test_configs_follow_the_named_conditions() -> None:
    cfg = load_config(None, profile="real")
    env = SimpleNamespace(config=cfg, perceive=True)
    got = validation_configs(env, True, ("profile", "latest@0.2s", "capture@0s"))
    assert [c.perception.sync for c, _ in got] == [cfg.perception.sync, "latest", "capture"]
    assert [c.perception.latency_s for c, _ in got] == [cfg.perception.latency_s, 0.2, 0.0]
    assert all(p for _, p in got)
    assert validation_configs(env, False, ("latest@0.2s",)) == [(cfg, True)]  # no DR: profile
    assert validation_configs(SimpleNamespace(config=cfg, perceive=False), False) is None


def test_followable_worlds_are_the_first_candidates_passing_the_reference() -> None:
    import numpy as np

    from rldwa.control.heading import ProportionalHeading
    from rldwa.rl.evaluate_heading import run_heading
    from rldwa.rl.validation import REFERENCE_GAIN

    plain = validation_worlds(0, 6)
    view = [run_heading(ProportionalHeading(gain=REFERENCE_GAIN), w, seed=i, max_steps=40)
            ["in_view_fraction"] for i, w in enumerate(plain)]
    cut = sorted(view)[len(view) // 2]  # about half of the candidates pass
    want = [w for w, v in zip(plain, view, strict=True) if v >= cut][:2]
    kept = validation_worlds(0, 2, min_view=cut, steps=40)
    assert len(kept) == 2
    for a, b in zip(kept, want, strict=True):
        assert a.name == b.name and np.array_equal(a.grid.data, b.grid.data)
    with pytest.raises(RldwaError, match=r"only \d+ of \d+ apartments keep the person in view"):
        validation_worlds(0, 1, min_view=1.01, steps=5)


def test_paired_runs_every_world_under_every_condition() -> None:
    pol = NumpyPolicy.load(default_policy_path())
    cfg = load_config(None, profile="real")
    env = SimpleNamespace(config=cfg, perceive=True)
    configs = validation_configs(env, True, ("profile", "latest@0.25s"))
    worlds = validation_worlds(0, 2)
    paired = validation_score(pol, worlds, 30, configs=configs, paired=True)
    cycled = validation_score(pol, worlds, 30, configs=configs, paired=False)
    assert set(paired["conditions"]) == {"0", "1"} == set(cycled["conditions"])
    # the score is the mean over the runs: paired = mean of its two conditions (same run count)
    per = paired["conditions"]
    assert paired["score"] == pytest.approx((per["0"]["reward"] + per["1"]["reward"]) / 2,
                                            abs=1e-4)
    # cycled: world i under condition i mod 2, run seed i
    from rldwa.control.heading import SacHeading
    from rldwa.rl.evaluate_heading import run_heading

    for i in (0, 1):
        one = run_heading(SacHeading(pol), worlds[i], config=configs[i][0], seed=i,
                          max_steps=30, perceive=True)
        assert cycled["conditions"][str(i)]["reward"] == pytest.approx(one["reward_mean"],
                                                                       abs=1e-5)
    assert validation_reward(pol, worlds, 30, configs=configs, paired=True) == paired["score"]
    mae = (per["0"]["dtheta_mae_deg"] + per["1"]["dtheta_mae_deg"]) / 2
    assert paired["dtheta_mae_deg"] == pytest.approx(mae, abs=1e-3)
    for row in per.values():
        assert 0.0 <= row["in_view"] <= 1.0 and row["dtheta_mae_deg"] >= 0.0
        assert row["domega_abs_mean"] >= 0.0


def test_training_can_select_on_the_mae(tmp_path) -> None:
    """``val_score="mae"``: the history holds minus the validation MAE and the exported
    policy is the validated one with the least MAE."""
    from rldwa.rl.train import train

    tiny = dict(net_arch=(16, 16), learning_starts=50, checkpoint_every=100, episode_steps=60,
                batch_size=16, buffer_size=2000, eps_decay=0.5, start_every=1, val_every=50,
                val_worlds=1, val_steps=30, val_score="mae")
    r = train("quick", out=tmp_path / "run", steps=150, threads=1, evaluate=False,
              progress=False, tensorboard=False, **tiny)
    sel = NumpyPolicy.load(r.policy).card["selection"]
    assert sel["rule"].startswith("least mean validation |dtheta|")
    assert [h[1] for h in sel["history"]] == pytest.approx(
        [-d["dtheta_mae_deg"] for d in sel["detail"]], abs=2e-5)
    best = max(sel["history"], key=lambda h: h[1])
    assert sel["step"] == best[0] and all(d["dtheta_mae_deg"] >= 0 for d in sel["detail"])


def test_preset_settings_from_the_command_line_reach_the_training(monkeypatch) -> None:
    import rldwa.rl.train as train_mod
    from rldwa.cli import main
    from rldwa.rl.presets import parse_preset_setting

    assert parse_preset_setting("val_worlds=24") == ("val_worlds", 24)
    assert parse_preset_setting("learning_rate=1e-4")[1] == pytest.approx(1e-4)
    assert parse_preset_setting("val_paired=False") == ("val_paired", False)
    assert parse_preset_setting("val_conditions=profile, latest@0.2s") == (
        "val_conditions", ("profile", "latest@0.2s"))
    assert parse_preset_setting("net_arch=64,32") == ("net_arch", (64, 32))
    seen = {}

    class Stop(Exception):
        pass

    def fake(preset, **kw):
        seen.update(kw)
        raise Stop

    monkeypatch.setattr(train_mod, "train", fake)
    with pytest.raises(Stop):
        main(["train", "--out", "unused", "--quiet", "--preset-set", "val_worlds=24",
              "--preset-set", "val_score=reward"])
    assert seen["val_worlds"] == 24 and seen["val_score"] == "reward"
