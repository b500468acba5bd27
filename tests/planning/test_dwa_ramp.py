"""RampTrajectoryGenerator: the window the horizon reaches, acceleration-ramped rollouts."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rldwa.config import Config
from rldwa.limits import KinematicLimits
from rldwa.planning.dwa.generator import TrajectoryGenerator
from rldwa.planning.dwa.ramp import RampTrajectoryGenerator

CFG = Config()
LIM = KinematicLimits.from_robot(CFG.robot, holonomic=True)
DIFF = KinematicLimits.from_robot(CFG.robot, holonomic=False, min_vx=-CFG.robot.max_vx)


def test_the_window_spans_what_the_horizon_reaches_and_braking_turns_back() -> None:
    gen = RampTrajectoryGenerator(LIM, CFG.dwa, 0.05)
    v0 = np.array([0.6, 0.0, 0.0])
    tr = gen.generate(np.zeros(3), v0, 0.0)
    assert tr.twists[:, 0].min() < -0.5 and tr.twists[:, 1].max() > 0.5  # 1.7 s reach it all
    back = int(np.argmin(tr.twists[:, 0] + np.abs(tr.twists[:, 1])))  # full reverse, no side
    x = tr.poses[back, :, 0]
    a = CFG.robot.acc_lin
    assert np.isclose(x.max(), 0.6**2 / (2 * a), atol=0.01)  # stops after v0^2 / 2a ...
    assert x[-1] < x.max() - 0.3  # ... then backs away
    # the one-period window holds >= 0.6 - a dt forward for the whole horizon
    const = TrajectoryGenerator(LIM, CFG.dwa, 0.05).generate(np.zeros(3), v0, 0.0)
    assert const.poses[:, -1, 0].min() > (0.6 - a * 0.05) * CFG.dwa.sim_time - 1e-9


@settings(max_examples=40, deadline=None)
@given(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6), st.floats(-1.5, 1.5),
       st.floats(-3.2, 3.2))
def test_a_sample_at_the_current_velocity_is_the_constant_rollout(vx, vy, w, th) -> None:
    for lim, omega in ((LIM, w), (DIFF, None)):
        v = np.array([vx, vy if lim.holonomic else 0.0, w])
        ramp = RampTrajectoryGenerator(lim, CFG.dwa, 0.05)
        const = TrajectoryGenerator(lim, CFG.dwa, 0.05)
        pose = np.array([1.0, -2.0, th])
        got = ramp.rollout_ramp(pose, v, v[None])
        want = const.rollout(pose, v[None])
        np.testing.assert_allclose(got[..., :2], want[..., :2], atol=2e-3)
        dth = (got[..., 2] - want[..., 2] + np.pi) % (2 * np.pi) - np.pi
        assert np.abs(dth).max() < 1e-6
        tr = ramp.generate(pose, v, omega)
        assert np.isfinite(tr.poses).all()
        assert tr.poses.shape == (len(tr.twists), len(ramp.times), 3)


def test_braked_rollouts_go_then_stop_where_the_ramp_says() -> None:
    brakes = (0.1, 0.4, 0.8)
    dwa = replace(CFG.dwa, vx_samples=15, vy_samples=15)  # odd: 0 is a sample
    gen = RampTrajectoryGenerator(LIM, dwa, 0.05, brake_times=brakes)
    held = RampTrajectoryGenerator(LIM, dwa, 0.05)
    tr = gen.generate(np.zeros(3), np.zeros(3), 0.0)
    ref = held.generate(np.zeros(3), np.zeros(3), 0.0)
    k = len(brakes) + 1
    assert len(tr.twists) == k * len(ref.twists)
    np.testing.assert_array_equal(tr.twists[::k], ref.twists)  # each sample, held first ...
    np.testing.assert_array_equal(tr.poses[::k], ref.poses)  # ... exactly the held rollout
    assert list(gen.brakes) == [np.inf, *brakes]
    a = CFG.robot.acc_lin
    side = int(np.argmin(np.abs(tr.twists[::k, 0]) - tr.twists[::k, 1]))  # (0, +0.6): sideways
    for j, tb in enumerate(brakes, start=1):
        y = tr.poses[side * k + j, :, 1]
        u = min(0.6, a * tb)  # the speed reached at t_b from rest
        ramp_up = u * u / (2 * a)
        cruise = u * (tb - u / a) if tb > u / a else 0.0
        rest = ramp_up + cruise + u * u / (2 * a)
        stop = tb + u / a
        at_rest = tr.times >= stop
        assert at_rest.any()
        np.testing.assert_allclose(y[at_rest], rest, atol=2e-3)  # stands where it stopped
        assert np.all(np.diff(y) >= -1e-12) and y.max() <= rest + 2e-3  # never past it
        assert tr.poses[side * k + j, :, 0] == pytest.approx(0.0, abs=1e-12)


def test_brake_times_outside_the_horizon_are_refused() -> None:
    for bad in ((0.0,), (CFG.dwa.sim_time,), (float("nan"),)):
        with pytest.raises(ValueError, match="brake_times"):
            RampTrajectoryGenerator(LIM, CFG.dwa, 0.05, brake_times=bad)


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6), st.floats(-1.5, 1.5),
       st.floats(-3.2, 3.2), st.sampled_from([(), (0.05, 0.3), (0.1, 0.2, 0.5, 0.9)]),
       st.booleans(), st.booleans())
def test_the_compiled_ramp_rollout_equals_its_reference_to_the_bit(
        vx, vy, w, th, brakes, holonomic, sample_omega) -> None:
    lim = LIM if holonomic else DIFF
    dwa = replace(CFG.dwa, sim_time=1.0, vx_samples=7, vy_samples=5, vtheta_samples=3)
    gen = RampTrajectoryGenerator(lim, dwa, 0.05, sample_omega=sample_omega,
                                  brake_times=brakes)
    v = np.array([vx, vy if holonomic else 0.0, w])
    pose = np.array([1.0, -2.0, th])
    tw = gen.samples(v, w)
    for brake in (None, np.tile(gen.brakes, -(-len(tw) // len(gen.brakes)))[:len(tw)]):
        got = gen.rollout_ramp(pose, v, tw, brake)
        want = gen.rollout_ramp_reference(pose, v, tw, brake)
        assert got.shape == want.shape
        assert (got == want).all()
