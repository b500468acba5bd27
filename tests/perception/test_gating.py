"""Keeping the target among several people: gating on the predicted position and appearance."""

from __future__ import annotations

import numpy as np
import pytest

from rldwa.config import CameraConfig
from rldwa.geometry import Pose2D
from rldwa.perception.pipeline import PersonLocalizer
from rldwa.sim.camera import Camera

CAM = Camera(CameraConfig())
POSE = Pose2D(0.0, 0.0, 0.0)
DT = 0.05
RED = np.array([0.9, 0.1, 0.0, 0.0])
BLUE = np.array([0.0, 0.1, 0.0, 0.9])


def _run(loc, frames, rng, with_appearance):
    """frames: list of [(x, y, signature), ...] per frame -> list of (measurement, people)."""
    out = []
    for k, people in enumerate(frames):
        states = [(x, y, np.pi) for x, y, _ in people]
        kps = [CAM.synthetic_keypoints(None, POSE, s, rng) for s in states]
        depth = CAM.depth_lookup(None, POSE, np.array(states).reshape(-1, 3), rng)
        sigs = [s for _, _, s in people] if with_appearance else None
        out.append(loc.update(kps, depth, POSE, k * DT, appearance=sigs))
    return out


def _walk_hide_return(distractor_y: float, target_stops: bool):
    """The target walks right-to-left at 0.8 m/s, hides 0.85 s, and comes back; a second
    person steps in at the moment it returns."""
    frames = []
    for k in range(40):
        y = 0.8 - 0.04 * (min(k, 10) if target_stops else k)
        people = [] if 10 <= k < 27 else [(3.0, y, RED)]
        if k >= 27:
            people.append((3.0, distractor_y, BLUE))
        frames.append(people)
    return frames


def test_predicted_position_keeps_the_target_when_a_stranger_appears_where_it_was(rng):
    frames = _walk_hide_return(distractor_y=0.55, target_stops=False)
    ms = _run(PersonLocalizer(CAM.config), frames, rng, with_appearance=False)
    first = next(m for m in ms if m is not None).track_id
    back = [m for m in ms[27:] if m is not None]
    assert back, "the target was never re-acquired"
    assert all(m.track_id != first for m in back)  # a new SORT track...
    assert all(m.y < 0.0 for m in back)  # ...on the target (y < 0), not the stranger (0.55)


def test_appearance_rejects_a_stranger_at_the_predicted_position(rng):
    # the target stopped while hidden, the stranger walks into where it was predicted to be
    frames = _walk_hide_return(distractor_y=0.4 - 0.8 * 0.85, target_stops=True)
    with_app = _run(PersonLocalizer(CAM.config), frames, rng, with_appearance=True)
    back = [m for m in with_app[27:] if m is not None]
    assert back and all(abs(m.y - 0.4) < 0.15 for m in back)  # the stopped target
    # control: without appearance the stranger takes the lock
    without = _run(PersonLocalizer(CAM.config), frames, np.random.default_rng(1), False)
    assert any(m is not None and m.y < -0.1 for m in without[27:])


def test_nobody_matching_the_signature_gives_no_measurement(rng):
    frames = [[(3.0, 0.0, RED)]] * 8 + [[]] * 3 + [[(3.0, 0.1, BLUE)]] * 8
    ms = _run(PersonLocalizer(CAM.config), frames, rng, with_appearance=True)
    assert all(m is not None for m in ms[3:8])
    assert all(m is None for m in ms[11:])


def test_every_reported_person_is_listed(rng):
    loc = PersonLocalizer(CAM.config)
    frames = [[(3.0, 0.6, RED), (4.0, -0.6, BLUE)]] * 5
    _run(loc, frames, rng, with_appearance=True)
    assert sorted(d.index for d in loc.last_people) == [0, 1]
    assert len({d.track_id for d in loc.last_people}) == 2
    assert loc.locked_id in {d.track_id for d in loc.last_people}


@pytest.mark.parametrize("rate", [0.0, 1.5])
def test_prediction_is_capped_at_the_person_speed(rng, rate):
    loc = PersonLocalizer(CAM.config, max_person_speed=rate or 1e-9)
    _run(loc, [[(3.0 - 0.2 * k, 0.0, RED)] for k in range(6)], rng, with_appearance=False)
    assert np.hypot(*loc._velocity) <= (rate or 1e-9) + 1e-9


def test_a_target_lost_for_long_is_found_again_though_its_last_velocity_pointed_away(rng):
    """random-22: the target hurried off toward -y (the velocity estimate at its 1.5 m/s cap)
    and came back 10 s later 1 m behind where it was lost; the prediction extrapolated for the
    whole loss lay 15 m away and receded as fast as the gate grew, so the person was never
    found again. It moves on for PREDICT_FOR s only."""
    walk = [[(3.0, 0.8 - 0.1 * k, RED)] for k in range(12)]
    frames = walk + [[]] * 200 + [[(3.0, 0.7, RED)]] * 8
    loc = PersonLocalizer(CAM.config)
    ms = _run(loc, frames, rng, with_appearance=True)
    back = [m for m in ms[-5:] if m is not None]
    assert back and all(abs(m.y - 0.7) < 0.15 for m in back)
