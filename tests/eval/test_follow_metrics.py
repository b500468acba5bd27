"""Home diagnostics: contacts, personal space, identity switches, losses, being stuck."""

from __future__ import annotations

import numpy as np
import pytest

from rldwa.eval.follow_metrics import FollowTrace, crossings, diagnostics


def _log(n: int) -> dict[str, np.ndarray]:
    return {
        "t": 0.05 * np.arange(n),
        "robot": np.zeros((n, 3)),
        "robot_vel": np.zeros((n, 3)),
        "person": np.tile([2.0, 0.0], (n, 1)),
        "collision": np.zeros(n, bool),
        "wall_collision": np.zeros(n, bool),
        "person_contact": np.zeros(n, bool),
    }


def test_contacts_and_time_too_close() -> None:
    log = _log(11)
    log["person"][6:] = [0.4, 0.0]  # 5 steps at 0.4 m: too close and touching
    log["person_contact"][6:] = True
    log["wall_collision"][2] = True
    d = diagnostics(log, None, min_distance=0.8)
    assert d.person_contacts == 5 and d.wall_collisions == 1
    assert d.time_too_close_s == pytest.approx(5 * 0.05)
    assert d.final_person_distance_m == pytest.approx(0.4)
    assert d.final_mode == "" and d.lost_events == 0


def test_switch_to_another_walker_lost_and_reacquired_and_stuck() -> None:
    n = 21
    log = _log(n)
    log["others"] = np.tile([[5.0, 5.0]], (n, 1, 1))
    tr = FollowTrace()
    for k in range(1, n):
        if 5 <= k < 9:
            tr.append("follow", "", (5.1, 5.0))  # the estimate sits on the other walker
        elif 12 <= k < 16:
            tr.append("search", "person unseen", (2.0, 0.0))
        else:
            tr.append("follow", "no_admissible" if k == 20 else "", (2.0, 0.0))
    d = diagnostics(log, tr.to_arrays(), truncate_distance=1.0)
    assert d.target_switches == 1
    assert d.time_on_wrong_person_s == pytest.approx(4 * 0.05)
    assert d.lost_events == 1 and d.reacquire_time_s == pytest.approx(4 * 0.05)
    # standing 2 m from the person while following (not arrived, not retreating): stuck
    assert d.stuck_s == pytest.approx((20 - 4) * 0.05)
    assert d.final_mode == "follow" and d.final_reason == "no_admissible"
    # another walker brushing past the target, both within the gate of the (lagging) estimate,
    # the other one nearer to it: not a switch
    log["person"] = np.tile([1.6, 0.0], (n, 1))
    log["others"] = np.tile([[2.3, 0.0]], (n, 1, 1))
    assert diagnostics(log, tr.to_arrays()).target_switches == 0
    # looking for the person before the first sighting is not losing them
    first = FollowTrace()
    for k in range(1, n):
        first.append("search" if k < 4 else "follow", "", (2.0, 0.0))
    assert diagnostics(log, first.to_arrays()).lost_events == 0


def test_a_held_estimate_a_walker_passes_is_no_switch() -> None:
    n = 21
    log = _log(n)
    log["others"] = np.tile([[5.0, 5.0]], (n, 1, 1))
    for age, switches in ((0.1, 1), (2.0, 0)):  # fed by measurements / held while unseen
        tr = FollowTrace()
        for k in range(1, n):
            tr.append("follow", "", (5.1, 5.0) if 5 <= k < 9 else (2.0, 0.0), age)
        assert diagnostics(log, tr.to_arrays()).target_switches == switches


def test_crossings_count_walkers_entering_between_robot_and_person() -> None:
    t = np.linspace(0.0, 1.0, 41)
    robot = np.zeros((41, 3))
    person = np.tile([4.0, 0.0], (41, 1))
    across = np.column_stack((np.full(41, 2.0), 2.0 - 4.0 * t))  # walks across at x = 2
    behind = np.column_stack((np.full(41, 5.0), 2.0 - 4.0 * t))  # behind the person: none
    there_and_back = np.column_stack((np.full(41, 1.0), 0.8 * np.cos(2 * np.pi * t)))
    lingering = np.column_stack((np.full(41, 1.0), 0.3 * np.cos(2 * np.pi * t)))
    assert crossings(robot, person, across[:, None, :]) == 1
    assert crossings(robot, person, behind[:, None, :]) == 0
    assert crossings(robot, person, there_and_back[:, None, :]) == 2  # across and back
    assert crossings(robot, person, lingering[:, None, :]) == 1  # stays in between: once
    both = np.stack((across, behind), axis=1)
    assert crossings(robot, person, both) == 1


def test_follow_summary_counts_runs_and_applies_issue_10s_thresholds() -> None:
    from types import SimpleNamespace

    from rldwa.eval.follow_metrics import NEAR_END, follow_summary

    def run(wall=0, contact=0, end=1.0, switches=0, crossings=0):
        return SimpleNamespace(wall_collisions=wall, person_contacts=contact,
                               final_person_distance_m=end, target_switches=switches,
                               crossings=crossings)

    runs = [run(end=NEAR_END, crossings=60), run(end=1.0, switches=1, crossings=40)]
    runs += [run() for _ in range(18)]
    s = follow_summary(runs)
    assert (s.runs, s.wall, s.contact, s.near, s.switches, s.crossings) == (20, 0, 0, 20, 1, 100)
    assert s.near_fraction == 1.0 and s.switches_per_100 == 1.0
    assert s.meets_issue_10()  # ending at exactly 1.5 m is near; 1 per 100 crossings is allowed
    assert not follow_summary([*runs, run(switches=1)]).meets_issue_10()  # 2 per 100
    assert not follow_summary([*runs, run(contact=3)]).meets_issue_10()
    assert not follow_summary([*runs, run(wall=1)]).meets_issue_10()
    far = [*runs[:18], run(end=1.51), run(end=2.0)]  # 18 of 20 near: 90 %
    assert follow_summary(far).near == 18 and not follow_summary(far).meets_issue_10()
