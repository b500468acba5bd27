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
