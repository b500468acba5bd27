"""NumPy policy: equality with SB3's deterministic action, save/load round trip, bad files."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from _yaw_dummy import DummyYawEnv

from rldwa.control.observation import obs_spec
from rldwa.control.policy import NumpyPolicy, default_policy_path
from rldwa.errors import PolicyError
from rldwa.rl.policy import from_sb3
from rldwa.rl.sac import make_sac

torch.set_num_threads(1)


def _card(kind: str) -> dict:
    s = obs_spec(kind)
    return {"obs": {"kind": kind, "size": s.size, "names": list(s.names),
                    "low": s.low.tolist(), "high": s.high.tolist()}}


@pytest.fixture(scope="module")
def model():
    m = make_sac(DummyYawEnv("paper"), seed=3, buffer_size=10)
    # Move the weights away from the initialisation so the outputs are not all near 0.
    with torch.no_grad():
        for p in m.actor.parameters():
            p.mul_(3.0)
    return m


def test_matches_sb3_deterministic_predict(model, rng: np.random.Generator) -> None:
    pol = from_sb3(model, _card("paper"))
    spec = obs_spec("paper")
    obs = rng.uniform(spec.low, spec.high, (256, 3)).astype(np.float32)
    want, _ = model.predict(obs, deterministic=True)
    got = pol.action(obs)
    assert np.abs(want).max() > 0.3  # a non-trivial comparison
    np.testing.assert_allclose(got, want, atol=1e-5)
    np.testing.assert_allclose(pol.act(obs), 1.5 * want[:, 0], atol=1.5e-5)
    single = pol.act(obs[7])
    assert isinstance(single, float)
    assert single == pytest.approx(1.5 * float(want[7, 0]), abs=1.5e-5)


def test_round_trip(model, tmp_path: Path, rng: np.random.Generator) -> None:
    pol = from_sb3(model, _card("paper"))
    npz = pol.save(tmp_path / "p", card={"training": {"seed": 3}})
    assert npz == tmp_path / "p.npz" and (tmp_path / "p.json").is_file()
    back = NumpyPolicy.load(tmp_path / "p.json")
    assert back.net_arch == [512, 256, 256] and back.card["training"]["seed"] == 3
    assert back.card["action"]["scale"] == 1.5
    obs = rng.uniform(obs_spec("paper").low, obs_spec("paper").high, (32, 3))
    np.testing.assert_array_equal(back.act(obs), pol.act(obs))
    with np.load(npz, allow_pickle=False) as data:
        assert sorted(data.files) == ["b0", "b1", "b2", "mu_b", "mu_w", "w0", "w1", "w2"]


def _small(tmp_path: Path, rng: np.random.Generator) -> Path:
    layers = [(rng.normal(size=(4, 3)), rng.normal(size=4)), (rng.normal(size=(5, 4)), np.zeros(5))]
    pol = NumpyPolicy(layers, (rng.normal(size=(1, 5)), np.zeros(1)), 1.5, _card("paper"))
    return pol.save(tmp_path / "small.npz")


def _rewrite_card(npz: Path, **changes) -> None:
    js = npz.with_suffix(".json")
    card = json.loads(js.read_text())
    for k, v in changes.items():
        if v is None:
            card.pop(k)
        else:
            card[k] = v
    js.write_text(json.dumps(card))


def test_missing_files(tmp_path: Path, rng: np.random.Generator) -> None:
    with pytest.raises(PolicyError, match="not found"):
        NumpyPolicy.load(tmp_path / "nope.npz")
    npz = _small(tmp_path, rng)
    npz.with_suffix(".json").unlink()
    with pytest.raises(PolicyError, match=r"small\.json"):
        NumpyPolicy.load(npz)


def test_truncated_weights(tmp_path: Path, rng: np.random.Generator) -> None:
    npz = _small(tmp_path, rng)
    data = npz.read_bytes()
    npz.write_bytes(data[: len(data) // 2])
    with pytest.raises(PolicyError, match="sha256"):
        NumpyPolicy.load(npz)
    # Even with a matching checksum the truncated zip is reported, not a traceback.
    import hashlib

    _rewrite_card(npz, weights_sha256=hashlib.sha256(npz.read_bytes()).hexdigest())
    with pytest.raises(PolicyError, match="cannot read policy weights"):
        NumpyPolicy.load(npz)


def test_card_problems(tmp_path: Path, rng: np.random.Generator) -> None:
    npz = _small(tmp_path, rng)
    _rewrite_card(npz, net_arch=None)
    with pytest.raises(PolicyError, match="net_arch"):
        NumpyPolicy.load(npz)
    npz = _small(tmp_path, rng)
    _rewrite_card(npz, net_arch=[4, 6])
    with pytest.raises(PolicyError, match=r"'w1' has shape \(5, 4\), expected \(6, 4\)"):
        NumpyPolicy.load(npz)
    npz = _small(tmp_path, rng)
    _rewrite_card(npz, net_arch=[4])
    with pytest.raises(PolicyError, match="mu_w"):
        NumpyPolicy.load(npz)
    npz = _small(tmp_path, rng)
    _rewrite_card(npz, format="something-else")
    with pytest.raises(PolicyError, match="format"):
        NumpyPolicy.load(npz)
    for bad in ({"mirror": "yes"}, ["mirror"]):
        npz = _small(tmp_path, rng)
        _rewrite_card(npz, inference=bad)
        with pytest.raises(PolicyError, match="inference"):
            NumpyPolicy.load(npz)
    npz = _small(tmp_path, rng)
    _rewrite_card(npz, inference={"mirror": True})
    assert NumpyPolicy.load(npz).card["inference"] == {"mirror": True}
    for ff in ({"gain": "1"}, {"gain": True}, {"gain": 11.0}, {}, 1.0, {"gain": None}):
        npz = _small(tmp_path, rng)
        _rewrite_card(npz, inference={"mirror": True, "feedforward": ff})
        with pytest.raises(PolicyError, match=r"inference\.feedforward"):
            NumpyPolicy.load(npz)
    npz = _small(tmp_path, rng)
    _rewrite_card(npz, inference={"mirror": True, "feedforward": {"gain": 1.0}})
    assert NumpyPolicy.load(npz).card["inference"]["feedforward"] == {"gain": 1.0}
    npz.with_suffix(".json").write_text("{not json")
    with pytest.raises(PolicyError, match="cannot read policy card"):
        NumpyPolicy.load(npz)


def test_missing_array_and_obs_mismatch(tmp_path: Path, rng: np.random.Generator) -> None:
    npz = _small(tmp_path, rng)
    pol = NumpyPolicy.load(npz)
    with pytest.raises(PolicyError, match="expected 39"):
        NumpyPolicy.load(npz, obs_size=39)
    with pytest.raises(PolicyError, match=r"expects \(\.\.\., 3\)"):
        pol.act(np.zeros(39))
    arrays = pol.arrays()
    del arrays["b1"]
    np.savez(npz, **arrays)
    import hashlib

    _rewrite_card(npz, weights_sha256=hashlib.sha256(npz.read_bytes()).hexdigest())
    with pytest.raises(PolicyError, match="'b1'"):
        NumpyPolicy.load(npz)
    with pytest.raises(PolicyError, match="obs size"):
        pol.save(tmp_path / "x.npz", card=_card("lidar36"))


def test_inference_does_not_import_torch(tmp_path: Path, rng: np.random.Generator) -> None:
    npz = _small(tmp_path, rng)
    code = (
        "import sys; from rldwa.control.policy import NumpyPolicy; "
        "from rldwa.control.heading import "
        f"SacHeading, HeadingInput; h = SacHeading(NumpyPolicy.load({str(npz)!r})); "
        "h(HeadingInput(1.0, 0.2)); print(any(m in sys.modules for m in ('torch', 'gymnasium')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_default_policy_path_points_into_the_package() -> None:
    p = default_policy_path()
    assert p.name == "omni_yaw_sac.npz" and p.parent.name == "policies"
