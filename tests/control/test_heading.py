"""Heading controllers: the proportional heuristic, zero, and the SAC policy wrapper."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rldwa.control.heading import (
    HeadingController,
    HeadingInput,
    ProportionalHeading,
    SacHeading,
    ZeroHeading,
)
from rldwa.control.observation import obs_spec
from rldwa.control.policy import NumpyPolicy
from rldwa.types import LaserScan


def _policy(n_in: int, kind: str, rng: np.random.Generator) -> NumpyPolicy:
    spec = obs_spec(kind)
    layers = [(rng.normal(0, 0.3, (8, n_in)), rng.normal(0, 0.1, 8))]
    card = {"obs": {"kind": kind, "size": n_in, "names": list(spec.names),
                    "low": spec.low.tolist(), "high": spec.high.tolist()}}
    return NumpyPolicy(layers, (rng.normal(0, 0.3, (1, 8)), np.zeros(1)), 1.5, card)


def test_proportional_is_the_authors_heuristic() -> None:
    p = ProportionalHeading()
    assert p(HeadingInput(2.0, 0.5)) == pytest.approx(0.65)
    assert p(HeadingInput(2.0, -3.0)) == -1.5
    assert p(HeadingInput(2.0, 2.0)) == 1.5
    fast = ProportionalHeading(gain=8.0, max_omega=1.0)
    assert fast(HeadingInput(1.0, 0.05)) == pytest.approx(0.4)


def test_zero_and_protocol() -> None:
    z = ZeroHeading()
    assert z(HeadingInput(1.0, 2.0)) == 0.0
    for c in (z, ProportionalHeading()):
        assert isinstance(c, HeadingController)


def test_sac_heading_uses_its_previous_output(rng: np.random.Generator) -> None:
    pol = _policy(3, "paper", rng)
    h = SacHeading(pol)
    assert isinstance(h, HeadingController)
    w1 = h(HeadingInput(2.0, 0.3))
    assert w1 == pytest.approx(pol.act(np.array([2.0, 0.3, 0.0], np.float32)), abs=1e-6)
    w2 = h(HeadingInput(2.0, 0.3))
    assert w2 == pytest.approx(pol.act(np.array([2.0, 0.3, w1], np.float32)), abs=1e-6)
    explicit = h(HeadingInput(2.0, 0.3, omega_prev=-1.0))
    assert explicit == pytest.approx(pol.act(np.array([2.0, 0.3, -1.0], np.float32)), abs=1e-6)
    h.reset()
    assert h(HeadingInput(2.0, 0.3)) == pytest.approx(w1)
    assert abs(w1) <= 1.5


def test_sac_heading_lidar36(rng: np.random.Generator) -> None:
    h = SacHeading(_policy(39, "lidar36", rng))
    scan = LaserScan(np.full(360, 3.0), -math.pi, 2 * math.pi / 360, 0.15, 12.0)
    w = h(HeadingInput(2.0, 0.3, 0.0, scan))
    assert -1.5 <= w <= 1.5
    with pytest.raises(ValueError, match="LaserScan"):
        h(HeadingInput(2.0, 0.3))


@pytest.mark.parametrize("kind", ["paper", "latency", "delay"])
def test_mirrored_policy_is_odd_in_the_reflection(kind: str) -> None:
    """With ``mirror`` the command of the reflected situation is exactly the opposite one,
    whatever the network (a random, asymmetric one here); without it, it is not."""
    rng = np.random.default_rng(3)
    pol = _policy(obs_spec(kind).size, kind, rng)
    odd, raw = SacHeading(pol, mirror=True), SacHeading(pol)
    assert odd.mirror and not raw.mirror
    gaps = []
    for _ in range(20):
        d, th, w = rng.uniform(0.5, 5), rng.uniform(-3, 3), rng.uniform(-1.5, 1.5)
        wo, py, age = rng.uniform(-1.5, 1.5), rng.uniform(-1, 1), rng.uniform(0, 0.4)
        inp = HeadingInput(d, th, w, None, 0.0, age, wo, py)
        mir = HeadingInput(d, -th, -w, None, 0.0, age, -wo, -py)
        for c in (odd, raw):
            c.reset()
        a, b = odd(inp), (odd.reset(), odd(mir))[1]
        assert a == pytest.approx(-b, abs=1e-6) and abs(a) <= 1.5
        gaps.append(abs(raw(inp) + (raw.reset(), raw(mir))[1]))
    assert max(gaps) > 1e-3  # the raw network is not odd: the test can tell


def test_mirror_comes_from_the_card() -> None:
    rng = np.random.default_rng(4)
    pol = _policy(6, "latency", rng)
    assert not SacHeading(pol).mirror
    pol.card["inference"] = {"mirror": True}
    assert SacHeading(pol).mirror and not SacHeading(pol, mirror=False).mirror


def test_a_card_feedforward_adds_the_rate_outside_the_mirrored_average() -> None:
    """``omega = clip(k ff_rate + pi(o))``: the actor's command plus the fed rate, saturated,
    and odd under the reflection (the rate changes sign with the rest)."""
    rng = np.random.default_rng(5)
    pol = _policy(6, "latency", rng)
    pol.card["inference"] = {"mirror": True, "feedforward": {"gain": 0.8}}
    ff, plain = SacHeading(pol), SacHeading(pol, feedforward=0.0)
    assert ff.feedforward == 0.8 and ff.mirror and plain.mirror
    saturated = 0
    for _ in range(30):
        d, th, w = rng.uniform(0.5, 5), rng.uniform(-3, 3), rng.uniform(-1.5, 1.5)
        wo, py, age = rng.uniform(-1.5, 1.5), rng.uniform(-1, 1), rng.uniform(0, 0.4)
        rate = rng.uniform(-2, 2)
        inp = HeadingInput(d, th, w, None, 0.0, age, wo, py, rate)
        mir = HeadingInput(d, -th, -w, None, 0.0, age, -wo, -py, -rate)
        a, base = ff(inp), plain(inp)
        assert a == pytest.approx(min(1.5, max(-1.5, base + 0.8 * rate)), abs=1e-12)
        saturated += abs(a) == 1.5
        assert ff(mir) == pytest.approx(-a, abs=1e-6)
        assert ff(inp._replace(ff_rate=math.nan)) == base  # a non-finite rate adds nothing
    assert saturated  # the clip was exercised


def test_a_card_without_feedforward_ignores_the_rate() -> None:
    rng = np.random.default_rng(6)
    pol = _policy(6, "latency", rng)
    pol.card["inference"] = {"mirror": True}
    h = SacHeading(pol)
    assert h.feedforward == 0.0
    inp = HeadingInput(2.0, 0.3, 0.1, None, 0.5, 0.1, 0.1, 0.02)
    assert h(inp) == h(inp._replace(ff_rate=1.3))


def test_proportional_with_feedforward() -> None:
    p = ProportionalHeading(4.0, feedforward=1.0)
    assert p(HeadingInput(2.0, 0.1, ff_rate=0.3)) == pytest.approx(0.7)
    assert p(HeadingInput(2.0, 0.3, ff_rate=1.0)) == 1.5
    assert ProportionalHeading(4.0)(HeadingInput(2.0, 0.1, ff_rate=0.3)) == pytest.approx(0.4)


def test_a_latency_ff_policy_sees_the_rate_it_adds() -> None:
    rng = np.random.default_rng(7)
    pol = _policy(7, "latency_ff", rng)
    pol.card["inference"] = {"mirror": True, "feedforward": {"gain": 1.0}}
    h = SacHeading(pol)
    inp = HeadingInput(2.0, 0.3, 0.1, None, 0.5, 0.1, 0.1, 0.02, 0.4)
    assert h.observation(inp)[6] == pytest.approx(0.4)
    assert h.observation(inp._replace(los_rate=-2.0))[6] == pytest.approx(0.4)
    assert h(inp._replace(ff_rate=-0.4, dtheta=-0.3, omega_prev=-0.1, omega_odom=-0.1,
                          placement_yaw=-0.02)) == pytest.approx(-h(inp), abs=1e-6)
