"""Mirror augmentation of the replay buffer: each transition is stored with its reflection."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces

from rldwa.control.observation import mirror_observation, obs_spec
from rldwa.rl.replay import MirrorReplayBuffer


@pytest.mark.parametrize("kind", ["latency", "latency_rate", "latency_ff", "lidar36"])
def test_stored_pair_is_the_transition_and_its_mirror_image(kind: str) -> None:
    spec = obs_spec(kind)
    box = spaces.Box(spec.low, spec.high, dtype=np.float32)
    act = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
    buf = MirrorReplayBuffer(10, box, act, device="cpu", obs_kind=kind)
    rng = np.random.default_rng(3)
    o = rng.uniform(spec.low, spec.high).astype(np.float32)[None]
    o2 = rng.uniform(spec.low, spec.high).astype(np.float32)[None]
    a = np.array([[0.4]], np.float32)
    buf.add(o, o2, a, np.array([0.7]), np.array([False]), [{"TimeLimit.truncated": True}])
    assert buf.pos == 2
    np.testing.assert_array_equal(buf.observations[0], o)
    np.testing.assert_array_equal(buf.next_observations[0], o2)
    np.testing.assert_array_equal(buf.observations[1], mirror_observation(kind, o))
    np.testing.assert_array_equal(buf.next_observations[1], mirror_observation(kind, o2))
    assert buf.actions[0, 0, 0] == pytest.approx(0.4)
    assert buf.actions[1, 0, 0] == pytest.approx(-0.4)
    assert buf.rewards[0, 0] == buf.rewards[1, 0] == pytest.approx(0.7)
    assert not buf.dones[:2].any() and buf.timeouts[:2, 0].all()
    names = spec.names
    # the bearing flips, the distance does not (a real reflection, not a copy)
    i, j = names.index("dtheta"), names.index("d")
    assert buf.observations[1, 0, i] == -o[0, i] and buf.observations[1, 0, j] == o[0, j]
    # the inputs were not modified in place
    assert buf.observations[0, 0, i] == o[0, i]


def test_unknown_kind_is_refused() -> None:
    box = spaces.Box(-1.0, 1.0, (3,), dtype=np.float32)
    with pytest.raises(ValueError, match="unknown observation kind"):
        MirrorReplayBuffer(4, box, box, device="cpu", obs_kind="radar")
