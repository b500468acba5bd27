"""Observation builder of the yaw policy: layout, bounds, LiDAR min-pooling."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rldwa.control.observation import (
    build_observation,
    lidar_sectors,
    mirror_observation,
    obs_spec,
)
from rldwa.types import LaserScan


def _scan(ranges: np.ndarray, range_max: float = 12.0) -> LaserScan:
    n = len(ranges)
    return LaserScan(np.asarray(ranges, float), -math.pi, 2 * math.pi / n, 0.15, range_max)


def test_specs_have_the_paper_bounds() -> None:
    p = obs_spec("paper")
    assert p.size == 3 and p.names == ("d", "dtheta", "omega_prev")
    np.testing.assert_allclose(p.low, [0, -math.pi, -1.5], rtol=1e-6)
    np.testing.assert_allclose(p.high, [15, math.pi, 1.5], rtol=1e-6)
    lid = obs_spec("lidar36", range_max=8.0)
    assert lid.size == 39 and lid.low.dtype == np.float32
    assert np.all(lid.high[:36] == 8.0) and lid.names[-3:] == p.names
    with pytest.raises(ValueError, match="lidar37"):
        obs_spec("lidar37")


def test_build_clips_to_bounds() -> None:
    o = build_observation("paper", 20.0, -4.0, 2.0)
    assert o.dtype == np.float32
    np.testing.assert_allclose(o, [15.0, -math.pi, 1.5], rtol=1e-6)
    with pytest.raises(ValueError, match="LaserScan"):
        build_observation("lidar36", 1.0, 0.0, 0.0)


def test_sectors_min_pool_contiguous_blocks() -> None:
    r = np.full(360, 5.0)
    r[0] = 1.0  # beam at -pi: sector 0
    r[185] = 2.0  # beam at +5 deg: sector 18
    r[359] = np.inf  # invalid -> range_max, does not lower sector 35
    r[100] = -np.inf  # REP 117: closer than range_min -> range_min
    r[300] = np.nan  # no return
    s = lidar_sectors(_scan(r))
    assert s.shape == (36,)
    assert s[0] == 1.0 and s[18] == 2.0 and s[35] == 5.0 and s[30] == 5.0
    assert s[10] == np.float32(0.15)


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(7, 500),
    seed=st.integers(0, 2**31 - 1),
    rmax=st.floats(1.0, 20.0),
)
def test_sectors_general_path_matches_brute_force(n: int, seed: int, rmax: float) -> None:
    rng = np.random.default_rng(seed)
    ranges = rng.uniform(0.0, rmax * 1.2, n)
    ranges[rng.random(n) < 0.1] = np.nan
    scan = LaserScan(ranges, -math.pi + 0.01, 2 * math.pi / n, 0.15, rmax)
    got = lidar_sectors(scan)
    ok = scan.valid_mask()
    ang = (scan.angles + math.pi) % (2 * math.pi)
    want = np.full(36, rmax)
    for a, r, v in zip(ang, ranges, ok, strict=True):
        k = min(int(a // (2 * math.pi / 36)), 35)
        want[k] = min(want[k], r if v else (0.15 if r < 0.15 else rmax))
    np.testing.assert_allclose(got, want, rtol=1e-6)
    assert np.all((got >= 0) & (got <= np.float32(rmax)))
    o = build_observation("lidar36", 3.0, 0.5, -0.2, scan, range_max=rmax)
    assert o.shape == (39,)
    np.testing.assert_allclose(o[:36], got)


@given(st.floats(allow_nan=True, allow_infinity=True), st.floats(-10, 10),
       st.floats(allow_nan=True, allow_infinity=True), st.floats(-1e3, 1e3))
def test_latency_observation_is_bounded_and_ordered(yaw: float, age: float, w: float,
                                                    d: float) -> None:
    from rldwa.control.observation import ObservationBuilder

    spec = obs_spec("latency")
    assert spec.names == ("d", "dtheta", "omega_prev", "omega_odom", "placement_yaw", "age")
    b = ObservationBuilder("latency")
    o = b(d, 0.3, 0.5, None, 0.0, age, w, yaw)
    assert o.shape == (6,) and o.dtype == np.float32 and np.all(np.isfinite(o))
    assert np.all(o >= spec.low) and np.all(o <= spec.high)
    assert o[1] == pytest.approx(0.3) and o[2] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="ObservationBuilder"):
        build_observation("latency", 1.0, 0.0, 0.0)


@given(st.floats(allow_nan=True, allow_infinity=True))
def test_latency_rate_is_latency_and_the_bounded_los_rate(rate: float) -> None:
    from rldwa.control.observation import LOS_RATE_MAX, ObservationBuilder

    spec = obs_spec("latency_rate")
    assert spec.names == (*obs_spec("latency").names, "los_rate")
    o = ObservationBuilder("latency_rate")(2.0, 0.3, 0.5, None, rate, 0.1, 0.2, -0.05)
    lat = ObservationBuilder("latency")(2.0, 0.3, 0.5, None, rate, 0.1, 0.2, -0.05)
    assert o.shape == (7,) and np.all(np.isfinite(o))
    np.testing.assert_array_equal(o[:6], lat)
    if math.isfinite(rate):
        assert o[6] == pytest.approx(np.clip(rate, -LOS_RATE_MAX, LOS_RATE_MAX))
    assert mirror_observation("latency_rate", o)[6] == -o[6]


@given(st.floats(allow_nan=True, allow_infinity=True))
def test_latency_ff_is_latency_and_the_bounded_feedforward_rate(rate: float) -> None:
    from rldwa.control.observation import LOS_RATE_MAX, ObservationBuilder

    spec = obs_spec("latency_ff")
    assert spec.names == (*obs_spec("latency").names, "ff_rate")
    o = ObservationBuilder("latency_ff")(2.0, 0.3, 0.5, None, 0.7, 0.1, 0.2, -0.05, rate)
    lat = ObservationBuilder("latency")(2.0, 0.3, 0.5, None, 0.7, 0.1, 0.2, -0.05, rate)
    assert o.shape == (7,) and np.all(np.isfinite(o))
    np.testing.assert_array_equal(o[:6], lat)
    if math.isfinite(rate):
        assert o[6] == pytest.approx(np.clip(rate, -LOS_RATE_MAX, LOS_RATE_MAX))
    assert mirror_observation("latency_ff", o)[6] == -o[6]


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_mirror_of_a_mirrored_scan_is_the_mirrored_observation(seed: int) -> None:
    """The observation of the reflected world (a scan read backwards, a bearing and yaw rates of
    the opposite sign) is ``mirror_observation`` of the original's; mirroring twice is the
    identity."""
    rng = np.random.default_rng(seed)
    n = 360
    ranges = rng.uniform(0.2, 14.0, n)
    ranges[rng.random(n) < 0.1] = np.inf
    half = math.pi / n  # beams at the sector centres' lattice: -pi + (i + 1/2) 2pi/n
    scan = LaserScan(ranges, -math.pi + half, 2 * math.pi / n, 0.15, 12.0)
    mirrored = LaserScan(ranges[::-1].copy(), -math.pi + half, 2 * math.pi / n, 0.15, 12.0)
    d, th, w = rng.uniform(0, 10), rng.uniform(-3, 3), rng.uniform(-1.5, 1.5)
    o = build_observation("lidar36", d, th, w, scan)
    m = build_observation("lidar36", d, -th, -w, mirrored)
    np.testing.assert_array_equal(mirror_observation("lidar36", o), m)
    for kind in ("paper", "delay", "latency", "latency_rate", "latency_ff"):
        x = rng.uniform(obs_spec(kind).low, obs_spec(kind).high).astype(np.float32)
        mx = mirror_observation(kind, x)
        np.testing.assert_array_equal(mirror_observation(kind, mx), x)
        names = obs_spec(kind).names
        assert mx[names.index("d")] == x[names.index("d")]
        assert mx[names.index("dtheta")] == -x[names.index("dtheta")]
        if "age" in names:
            assert mx[names.index("age")] == x[names.index("age")]


_FEATURE = st.one_of(st.floats(-20.0, 20.0), st.floats(allow_nan=True, allow_infinity=True),
                     st.sampled_from([0.0, -0.0, 15.0, 0.4, -math.pi, math.pi, 1.5, -1.5]))


@settings(max_examples=400, deadline=None)
@given(st.lists(_FEATURE, min_size=7, max_size=7))
def test_latency_features_bitwise_equal_the_numpy_form(vals) -> None:
    from rldwa.control.observation import ObservationBuilder, clipped_features_reference
    for kind, n in (("latency", 6), ("latency_rate", 7)):
        b = ObservationBuilder(kind)
        got = b(*vals[:3], None, vals[6] if n == 7 else 0.0, vals[5], vals[3], vals[4])
        names = ["d", "dtheta", "omega_prev", "omega_odom", "placement_yaw", "age", "los_rate"]
        order = dict(zip(names, [*vals[:6], vals[6]], strict=True))
        want = clipped_features_reference([order[k] for k in obs_spec(kind).names],
                                          b.spec.low, b.spec.high)
        assert got.dtype == np.float32 and got.view(np.uint32).tolist() == \
            want.view(np.uint32).tolist()


@settings(max_examples=200, deadline=None)
@given(st.lists(_FEATURE, min_size=39, max_size=39), st.sampled_from(
    ["paper", "lidar36", "delay", "latency", "latency_rate", "latency_ff"]), st.booleans())
def test_mirror_by_signs_bitwise_equals_the_indexed_negation(vals, kind, batch) -> None:
    from rldwa.control.observation import _signed_entries
    n = obs_spec(kind).size
    with np.errstate(over="ignore"):  # large doubles become float32 infinities
        x = np.array(vals[:n], dtype=np.float32)
    if batch:
        x = np.stack((x, x[::-1]))
    want = np.array(x, dtype=np.float32)
    want[..., list(_signed_entries(kind))] *= -1.0
    if kind == "lidar36":
        want[..., :36] = want[..., 35::-1]
    got = mirror_observation(kind, x)
    assert got.view(np.uint32).tolist() == want.view(np.uint32).tolist()
