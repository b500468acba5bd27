"""geometry: angle wrapping, SE(2) poses, exact twist integration."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rldwa.geometry import Pose2D, bearing_error, integrate_twist, wrap_angle

angles = st.floats(-50.0, 50.0)


@given(angles)
def test_wrap_angle_range_and_equivalence(a: float) -> None:
    w = wrap_angle(a)
    assert -math.pi <= w < math.pi
    assert math.cos(w) == pytest.approx(math.cos(a), abs=1e-9)
    assert math.sin(w) == pytest.approx(math.sin(a), abs=1e-9)
    np.testing.assert_allclose(wrap_angle(np.array([a])), [w])


def test_bearing_error_sign() -> None:
    assert bearing_error((0.0, 0.0, 0.0), (1.0, 1.0)) == pytest.approx(math.pi / 4)
    assert bearing_error((0.0, 0.0, math.pi / 2), (1.0, 0.0)) == pytest.approx(-math.pi / 2)


@given(st.floats(-5, 5), st.floats(-5, 5), angles, st.floats(-5, 5), st.floats(-5, 5), angles)
def test_compose_inverse_identity(x, y, t, u, v, s) -> None:
    p, q = Pose2D(x, y, t), Pose2D(u, v, s)
    back = p.compose(q).compose(q.inverse())
    assert back.x == pytest.approx(p.x, abs=1e-9) and back.y == pytest.approx(p.y, abs=1e-9)
    pts = np.array([[u, v]])
    np.testing.assert_allclose(p.to_local(p.transform_points(pts)), pts, atol=1e-9)


def test_integrate_twist_is_an_arc() -> None:
    v, w, dt = 0.5, 0.8, 1.3
    x, y, th = integrate_twist(0.0, 0.0, 0.0, v, 0.0, w, dt)
    r = v / w  # circle centred at (0, r)
    assert float(x) == pytest.approx(r * math.sin(w * dt))
    assert float(y) == pytest.approx(r - r * math.cos(w * dt))
    assert float(th) == pytest.approx(w * dt)


def test_integrate_twist_matches_fine_euler() -> None:
    vx, vy, w, dt = 0.4, -0.3, 1.1, 0.9
    x, y, th = 0.3, -0.2, 0.7
    n = 20000
    ex, ey, et = x, y, th
    for _ in range(n):
        c, s = math.cos(et + 0.5 * w * dt / n), math.sin(et + 0.5 * w * dt / n)
        ex += (c * vx - s * vy) * dt / n
        ey += (s * vx + c * vy) * dt / n
        et += w * dt / n
    gx, gy, gt = integrate_twist(x, y, th, vx, vy, w, dt)
    assert (float(gx), float(gy)) == pytest.approx((ex, ey), abs=1e-9)
    assert float(gt) == pytest.approx(wrap_angle(et))


def test_integrate_twist_straight_limit_and_broadcast() -> None:
    x, y, _ = integrate_twist(0.0, 0.0, math.pi / 2, np.array([[1.0], [0.0]]), 0.5, 0.0, 2.0)
    assert x.shape == (2, 1)
    np.testing.assert_allclose(np.c_[x, y], [[-1.0, 2.0], [-1.0, 0.0]], atol=1e-12)
