"""Training: a tiny run that checkpoints, resumes, exports; errors; the quick preset (slow)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from rldwa.control.policy import NumpyPolicy
from rldwa.errors import RldwaError
from rldwa.rl.policy import from_sb3
from rldwa.rl.train import PRESETS, get_preset, read_state, train

torch.set_num_threads(1)

TINY = dict(net_arch=(16, 16), learning_starts=50, checkpoint_every=100, episode_steps=60,
            batch_size=16, buffer_size=2000, eps_decay=0.5, start_every=1, val_every=100,
            val_worlds=1, val_steps=30)


def test_presets() -> None:
    paper = PRESETS["paper"]
    assert paper.total_steps == 3300 * 300 and paper.episode_steps == 300
    assert paper.net_arch == (512, 256, 256) and paper.learning_rate == 2e-4
    assert (paper.eps0, paper.eps_decay, paper.eps_min, paper.start_every) == (1.0, 0.992, 0.05, 20)
    quick = get_preset("quick", batch_size=32, total_steps=None)
    assert quick.batch_size == 32 and quick.total_steps == PRESETS["quick"].total_steps
    with pytest.raises(AttributeError):
        quick.batch_size = 1  # type: ignore[misc]
    with pytest.raises(RldwaError, match="unknown preset 'fast'"):
        get_preset("fast")


def _ckpts(out: Path) -> list[str]:
    return sorted(p.name for p in (out / "checkpoints").glob("ckpt_*"))


def _final_model(out: Path):
    """A model restored from ``out``'s latest checkpoint (the pickle-free loader)."""
    from rldwa.rl.checkpoint import read_checkpoint, restore_checkpoint
    from rldwa.rl.presets import preset_from_dict
    from rldwa.rl.sac import make_sac
    from rldwa.rl.train import _make_env

    state = read_state(out)
    p = preset_from_dict(state["preset"])
    raw, env = _make_env(state["obs"], p, state["seed"])
    model = make_sac(env, net_arch=p.net_arch, seed=state["seed"], buffer_size=p.buffer_size,
                     batch_size=p.batch_size, learning_starts=p.learning_starts)
    restore_checkpoint(model, raw, read_checkpoint(out, state))
    return model


def test_tiny_run_checkpoints_resumes_and_exports(tmp_path: Path) -> None:
    out = tmp_path / "run"
    r1 = train("quick", out=out, steps=150, threads=1, evaluate=False, progress=False,
               tensorboard=False, augment=True, **TINY)
    assert r1.steps == 150 and not r1.interrupted
    state = read_state(out)
    assert state["steps"] == 150 and state["obs"] == "paper"
    # periodic checkpoint at the first episode end after 100 steps (60-step episodes), final one
    assert _ckpts(out) == ["ckpt_000000120", "ckpt_000000150"]
    assert not state["exact"]  # 150 is mid-episode
    assert not list(out.rglob("*.pkl")) and not list(out.rglob("*.zip"))
    eps1 = state["epsilon"]
    assert eps1 == pytest.approx(0.5 ** state["episodes"]) and state["episodes"] >= 2

    r2 = train("quick", out=out, steps=260, threads=1, resume=True, evaluate=False,
               progress=False, tensorboard=False)
    assert r2.steps == 260
    state2 = read_state(out)
    assert state2["steps"] == 260 and state2["episodes"] > state["episodes"]
    assert state2["epsilon"] < eps1 and state2["wall_time_s"] > state["wall_time_s"]
    assert len(_ckpts(out)) == 2  # older ones pruned

    pol = NumpyPolicy.load(r2.policy)
    card = pol.card
    assert card["training"]["steps"] == 260 and card["training"]["seed"] == 0
    assert card["training"]["preset"]["name"] == "quick" and card["obs"]["kind"] == "paper"
    assert pol.net_arch == [16, 16]
    assert card["inference"] == {"mirror": True} and state2["mirror"] is True  # the default
    # mirror augmentation (opt-in) is kept by the resume: two stored transitions per step
    assert card["training"]["mirror_augment"] is True and state2["augment"] is True
    sel = card["selection"]
    assert [h[0] for h in sel["history"]] == [100, 150, 200, 260]  # resumed history kept
    assert sel["reward"] == max(h[1] for h in sel["history"])
    assert sel["step"] in (100, 150, 200, 260)
    # every validation's figures are kept (state and card) with its weights, for a later choice
    assert [d["step"] for d in state2["val_detail"]] == [100, 150, 200, 260]
    assert [d["score"] for d in sel["detail"]] == [h[1] for h in sel["history"]]
    assert set(sel["detail"][0]["conditions"]) == {"profile"}  # ground truth, no DR
    assert {"reward", "dtheta_mae_deg", "domega_abs_mean", "in_view"} <= set(
        sel["detail"][0]["conditions"]["profile"])
    kept = sorted(p.name for p in (out / "checkpoints" / "validated").glob("*.npz"))
    assert kept == [f"step_{n:09d}.npz" for n in (100, 150, 200, 260)]
    assert NumpyPolicy.load(out / "checkpoints" / "validated" / kept[-1]).net_arch == [16, 16]

    # The final weights, exported without selection, equal the torch deterministic action.
    model = _final_model(out)
    assert model.replay_buffer.pos == 2 * 260
    final = from_sb3(model, card)
    rng = np.random.default_rng(0)
    obs = rng.uniform([0, -np.pi, -1.5], [15, np.pi, 1.5], (64, 3)).astype(np.float32)
    want, _ = model.predict(obs, deterministic=True)
    final = NumpyPolicy.load(final.save(tmp_path / "final.npz"))
    np.testing.assert_allclose(final.action(obs), want, atol=1e-5)
    np.testing.assert_allclose(final.act(obs), 1.5 * want[:, 0], atol=1.5e-5)
    if sel["step"] == 260:
        np.testing.assert_array_equal(pol.act(obs), final.act(obs))


def test_resume_at_an_episode_boundary_is_bit_identical(tmp_path: Path) -> None:
    """Stopping at 120 steps (an episode end) and resuming to 190 gives exactly the weights,
    optimiser state and replay buffer of one uninterrupted 190-step run (a new world every 3
    episodes of 30 steps: the resume lands inside a world block; validations in between)."""
    tiny = {**TINY, "episode_steps": 30, "start_every": 3, "val_steps": 10}
    kw = dict(threads=1, evaluate=False, progress=False, tensorboard=False, **tiny)
    train("quick", out=tmp_path / "a", steps=190, **kw)
    r = train("quick", out=tmp_path / "b", steps=120, **kw)
    assert read_state(tmp_path / "b")["exact"] and r.steps == 120
    assert read_state(tmp_path / "b")["augment"] is False  # mirror augmentation is opt-in
    train("quick", out=tmp_path / "b", steps=190, resume=True, threads=1, evaluate=False,
          progress=False, tensorboard=False)
    a, b = _final_model(tmp_path / "a"), _final_model(tmp_path / "b")
    pa, pb = a.get_parameters(), b.get_parameters()
    for key in pa["policy"]:
        assert torch.equal(pa["policy"][key], pb["policy"][key]), key
    sa, sb = pa["actor.optimizer"]["state"], pb["actor.optimizer"]["state"]
    assert all(torch.equal(sa[i]["exp_avg"], sb[i]["exp_avg"]) for i in sa)
    assert torch.equal(a.log_ent_coef, b.log_ent_coef)
    np.testing.assert_array_equal(a.replay_buffer.observations, b.replay_buffer.observations)
    assert (a.epsilon, a.episodes) == (b.epsilon, b.episodes)


def test_resume_under_domain_randomisation_is_bit_identical(tmp_path: Path) -> None:
    """The same under ``real`` with domain randomisation and the ``latency`` observation: each
    episode draws latency, rate, misses, lag and placement, and a resumed run draws the same."""
    from rldwa.config import load_config

    cfg = load_config(None, profile="real")
    tiny = {**TINY, "episode_steps": 30, "start_every": 2, "val_steps": 10}
    kw = dict(obs="latency", threads=1, evaluate=False, progress=False, tensorboard=False,
              config=cfg, randomize=True)
    train("quick", out=tmp_path / "a", steps=120, **kw, **tiny)
    r = train("quick", out=tmp_path / "b", steps=60, **kw, **tiny)
    assert read_state(tmp_path / "b")["exact"] and r.steps == 60
    train("quick", out=tmp_path / "b", steps=120, resume=True, **kw)
    a, b = _final_model(tmp_path / "a"), _final_model(tmp_path / "b")
    pa, pb = a.get_parameters(), b.get_parameters()
    for key in pa["policy"]:
        assert torch.equal(pa["policy"][key], pb["policy"][key]), key
    np.testing.assert_array_equal(a.replay_buffer.observations, b.replay_buffer.observations)
    # the episodes did see the randomised timing: the measurement age varies
    obs = a.replay_buffer.observations[:120, 0]
    assert np.ptp(obs[:, 5]) > 0.05


def test_errors(tmp_path: Path) -> None:
    with pytest.raises(RldwaError, match="no checkpoint"):
        train("quick", out=tmp_path / "empty", resume=True)
    with pytest.raises(RldwaError, match="unknown preset"):
        train("medium", out=tmp_path)
    with pytest.raises(RldwaError, match="observation"):
        train("quick", obs="lidar", out=tmp_path)
    if not torch.cuda.is_available():
        with pytest.raises(RldwaError, match="CUDA"):
            train("quick", out=tmp_path, device="cuda")
    (tmp_path / "bad" / "checkpoints").mkdir(parents=True)
    (tmp_path / "bad" / "checkpoints" / "state.json").write_text(
        json.dumps({"checkpoint": "ckpt_000000100", "steps": 100}))
    with pytest.raises(RldwaError, match="missing"):
        train("quick", out=tmp_path / "bad", resume=True)
    with pytest.raises(RldwaError, match="seed"):
        train("quick", out=tmp_path, seed=-1)
    (tmp_path / "file").write_text("x")
    with pytest.raises(RldwaError, match="not a folder"):
        train("quick", out=tmp_path / "file")


def test_interrupt_saves_a_checkpoint(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from rldwa.rl import env as env_mod

    calls = {"n": 0}
    real_step = env_mod.PersonFollowYawEnv.step

    def step(self, action):
        calls["n"] += 1
        if calls["n"] == 120:
            raise KeyboardInterrupt
        return real_step(self, action)

    monkeypatch.setattr(env_mod.PersonFollowYawEnv, "step", step)
    r = train("quick", out=tmp_path, steps=500, threads=1, evaluate=False, progress=False,
              tensorboard=False, **TINY)
    assert r.interrupted and r.policy is None
    assert read_state(tmp_path)["steps"] == r.steps == 119


@pytest.mark.slow
def test_quick_preset_beats_zero_heading(tmp_path: Path) -> None:
    r = train("quick", out=tmp_path, progress=False, tensorboard=False)
    s = r.evaluation["summary"]
    assert r.evaluation["beats_zero"]
    assert s["sac"]["dtheta_mae_deg"] < s["zero"]["dtheta_mae_deg"]
    assert s["sac"]["collisions"] == 0


def test_lidar36_run_exports_a_39_input_policy(tmp_path: Path) -> None:
    tiny = {**TINY, "val_every": 0}
    r = train("quick", obs="lidar36", out=tmp_path, steps=70, threads=1, evaluate=False,
              progress=False, tensorboard=False, **tiny)
    pol = NumpyPolicy.load(r.policy, obs_size=39)
    assert pol.card["obs"]["kind"] == "lidar36" and pol.card["selection"]["rule"] == "final weights"
    from rldwa.control.heading import SacHeading

    assert SacHeading(pol).range_max == 12.0


def test_feedforward_reaches_the_card_and_is_kept_by_resume(
        tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch) -> None:
    """``feedforward=k``: the env adds the rate (the actor learns the residual), the state and
    the card's ``inference.feedforward`` record it, a resume keeps it (and refuses another),
    and the exported policy applies it."""
    from cli_errors import one_line_error
    from rldwa.cli import build_parser
    from rldwa.cli_args import MAX_FEEDFORWARD
    from rldwa.config import load_config
    from rldwa.control.heading import HeadingInput, SacHeading
    from rldwa.control.policy import MAX_FEEDFORWARD_GAIN
    from rldwa.rl import env as env_mod

    gains: list[float] = []

    class _Env(env_mod.PersonFollowYawEnv):
        def __init__(self, *a, **k) -> None:
            super().__init__(*a, **k)
            gains.append(self.feedforward)

    monkeypatch.setattr(env_mod, "PersonFollowYawEnv", _Env)
    cfg = load_config(None, profile="real")
    tiny = {**TINY, "episode_steps": 30, "start_every": 2, "val_steps": 10}
    kw = dict(obs="latency", threads=1, evaluate=False, progress=False, tensorboard=False,
              config=cfg, randomize=True)
    out = tmp_path / "ff"
    r = train("quick", out=out, steps=60, feedforward=1.0, **kw, **tiny)
    assert read_state(out)["feedforward"] == 1.0
    assert NumpyPolicy.load(r.policy).card["inference"] == {"mirror": True,
                                                            "feedforward": {"gain": 1.0}}
    with pytest.raises(RldwaError, match=r"--feedforward 1, not 0\.5"):
        train("quick", out=out, steps=90, resume=True, feedforward=0.5, **kw)
    r = train("quick", out=out, steps=90, resume=True, **kw)
    pol = NumpyPolicy.load(r.policy)
    assert pol.card["inference"]["feedforward"] == {"gain": 1.0}
    for d in pol.card["selection"]["detail"]:  # validated with the feedforward too
        assert set(d["conditions"]) == {"profile", "latest@0.25s"}
    validated = sorted((out / "checkpoints" / "validated").glob("*.json"))
    assert validated and all(
        json.loads(p.read_text())["inference"]["feedforward"] == {"gain": 1.0} for p in validated)
    h, bare = SacHeading(pol), SacHeading(pol, feedforward=0.0)
    inp = HeadingInput(2.0, 0.0, 0.0, None, 0.0, 0.1, 0.0, 0.0, 0.2)
    assert h(inp) == pytest.approx(min(1.5, max(-1.5, bare(inp) + 0.2)))
    # both training envs, the resumed one too, add the rate (the stored actions are residuals)
    assert gains == [1.0, 1.0]

    # without it: no key in the state or the card (as before)
    r0 = train("quick", out=tmp_path / "none", steps=40, **kw, **{**tiny, "val_every": 0})
    assert "feedforward" not in read_state(tmp_path / "none")
    assert "feedforward" not in NumpyPolicy.load(r0.policy).card["inference"]
    for bad in (math.nan, True, 11.0):
        with pytest.raises(RldwaError, match="--feedforward"):
            train("quick", out=tmp_path / "bad", feedforward=bad, **kw)
    # the command line
    assert MAX_FEEDFORWARD == MAX_FEEDFORWARD_GAIN
    assert build_parser().parse_args(["train"]).feedforward is None
    assert build_parser().parse_args(["train", "--feedforward", "1.5"]).feedforward == 1.5
    for bad in ("nan", "x", "20"):
        assert "--feedforward" in one_line_error(capsys, ["train", "--feedforward", bad])
