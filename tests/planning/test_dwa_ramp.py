"""RampTrajectoryGenerator: the window the horizon reaches, acceleration-ramped rollouts."""

from __future__ import annotations

import numpy as np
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
