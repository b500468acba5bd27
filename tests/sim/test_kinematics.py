"""Kinematics: closed-form motion under constant twists, velocity and acceleration limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rldwa.config import RobotConfig
from rldwa.errors import ConfigError
from rldwa.geometry import Pose2D, integrate_twist
from rldwa.sim.kinematics import (
    DifferentialKinematics,
    OmniKinematics,
    integrate_twist_scalar,
    make_kinematics,
)
from rldwa.types import Command

DT = 0.05
ROBOT = RobotConfig()


ORIGIN = Pose2D(0.0, 0.0, 0.0)


def _drive(kin, cmd: Command, seconds: float, pose=ORIGIN, vel=None):
    """Step ``kin`` at DT for ``seconds`` starting already at velocity ``vel`` (default cmd)."""
    vel = cmd if vel is None else vel
    for _ in range(round(seconds / DT)):
        pose, vel = kin.step(pose, cmd, vel, DT)
    return pose, vel


def test_constant_twist_follows_circle_of_radius_v_over_omega():
    kin = OmniKinematics(ROBOT)
    v, w = 0.4, 0.8
    r = v / w
    poses = []
    pose, vel = Pose2D(1.0, -2.0, 0.3), Command(v, 0.0, w)
    for _ in range(100):
        pose, vel = kin.step(pose, Command(v, 0.0, w), vel, DT)
        poses.append(pose)
    xy = np.array([(p.x, p.y) for p in poses])
    # Centre of the arc: r to the left of the start heading.
    centre = np.array([1.0 - r * math.sin(0.3), -2.0 + r * math.cos(0.3)])
    np.testing.assert_allclose(np.hypot(*(xy - centre).T), r, atol=1e-12)
    # Heading after t seconds is theta0 + omega t; the position matches the closed form.
    t = 100 * DT
    th = 0.3 + w * t
    np.testing.assert_allclose(
        xy[-1], centre + r * np.array([math.sin(th), -math.cos(th)]), atol=1e-12
    )
    assert math.isclose(poses[-1].theta, (th + math.pi) % (2 * math.pi) - math.pi, abs_tol=1e-12)


def test_omni_moves_sideways_without_turning():
    kin = OmniKinematics(ROBOT)
    pose, vel = _drive(kin, Command(0.0, 0.5, 0.0), 2.0, Pose2D(0.0, 0.0, math.pi / 2))
    # Body +y is world -x when facing +y.
    assert pose.x == pytest.approx(-1.0, abs=1e-12)
    assert pose.y == pytest.approx(0.0, abs=1e-12)
    assert pose.theta == pytest.approx(math.pi / 2)
    assert vel == Command(0.0, 0.5, 0.0)


def test_differential_ignores_vy():
    kin = DifferentialKinematics(ROBOT)
    pose, vel = _drive(kin, Command(0.3, 0.5, 0.0), 1.0, vel=Command(0.3, 0.0, 0.0))
    assert vel.vy == 0.0
    assert pose.x == pytest.approx(0.3, abs=1e-12)
    assert pose.y == pytest.approx(0.0, abs=1e-12)
    assert kin.limit(Command(0.0, 0.4, 0.0), Command(0.0, 0.4, 0.0), DT).vy == 0.0


@pytest.mark.parametrize("cls", [OmniKinematics, DifferentialKinematics])
def test_velocity_clipped_to_limits(cls):
    kin = cls(ROBOT)
    big = Command(5.0, -5.0, -9.0)
    v = kin.limit(big, Command(ROBOT.max_vx, -ROBOT.max_vy, -ROBOT.max_omega), 10.0)
    assert v.vx == ROBOT.max_vx
    assert v.omega == -ROBOT.max_omega
    assert v.vy == (-ROBOT.max_vy if cls is OmniKinematics else 0.0)


def test_acceleration_limit_from_rest_one_step():
    kin = OmniKinematics(ROBOT)
    pose, v = kin.step(Pose2D(0.0, 0.0, 0.0), Command(0.6, -0.6, 1.5), Command(), DT)
    assert v.vx == pytest.approx(ROBOT.acc_lin * DT)
    assert v.vy == pytest.approx(-ROBOT.acc_lin * DT)
    assert v.omega == pytest.approx(ROBOT.acc_ang * DT)
    # Reaching max_vx from rest takes max_vx / acc_lin = 0.4 s = 8 steps.
    vel = Command()
    for k in range(1, 10):
        _, vel = kin.step(pose, Command(0.6, 0.0, 0.0), vel, DT)
        assert vel.vx == pytest.approx(min(k * ROBOT.acc_lin * DT, ROBOT.max_vx))


@settings(max_examples=200, deadline=None)
@given(
    cmd=st.tuples(*[st.floats(-3, 3)] * 3),
    cur=st.tuples(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6), st.floats(-1.5, 1.5)),
    dt=st.floats(1e-3, 0.5),
)
def test_limit_respects_both_bounds(cmd, cur, dt):
    kin = OmniKinematics(ROBOT)
    v = kin.limit(Command(*cmd), Command(*cur), dt)
    maxes = (ROBOT.max_vx, ROBOT.max_vy, ROBOT.max_omega)
    accs = (ROBOT.acc_lin, ROBOT.acc_lin, ROBOT.acc_ang)
    for vi, ci, ui, m, a in zip(v, cur, cmd, maxes, accs, strict=True):
        assert abs(vi) <= m + 1e-12
        assert abs(vi - ci) <= a * dt + 1e-12
        # It moves toward the (clipped) request and never overshoots it.
        target = min(max(ui, -m), m)
        assert min(ci, target) - 1e-12 <= vi <= max(ci, target) + 1e-12


@settings(max_examples=200, deadline=None)
@given(
    st.tuples(
        st.floats(-10, 10), st.floats(-10, 10), st.floats(-4, 4),
        st.floats(-1, 1), st.floats(-1, 1), st.floats(-2, 2), st.floats(0.001, 1.0),
    )
)
def test_scalar_integration_matches_geometry(args):
    got = integrate_twist_scalar(*args)
    want = integrate_twist(*args)
    np.testing.assert_allclose(got[:2], [float(want[0]), float(want[1])], atol=1e-9)
    assert abs(((got[2] - float(want[2])) + math.pi) % (2 * math.pi) - math.pi) < 1e-9


def test_non_finite_command_rejected_and_unknown_drive():
    with pytest.raises(ValueError, match="finite"):
        OmniKinematics(ROBOT).limit(Command(math.nan, 0.0, 0.0), Command(), DT)
    assert isinstance(make_kinematics("diff", ROBOT), DifferentialKinematics)
    with pytest.raises(ConfigError, match="drive"):
        make_kinematics("tank", ROBOT)  # type: ignore[arg-type]
