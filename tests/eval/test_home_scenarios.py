"""Following in a home (issue #10): the home scenarios and seeded random apartments.

The default run keeps a small sample; the ``slow`` tests are the issue's acceptance figures
(every scenario file, 500 random apartments per drive with turn-backs and 0-2 others).
"""

from __future__ import annotations

import os

import pytest

from rldwa.config import load_config
from rldwa.eval.follow_metrics import NEAR_END, follow_summary
from rldwa.eval.runner import run_episode
from rldwa.world.registry import list_scenarios, load_scenario

HOME = ("h1-corridor-turn-back", "h2-walk-past", "h3-crossing", "h4-door-and-back")


def _check(m) -> None:
    assert m.wall_collisions == 0, (m.scenario, m.seed, m.final_reason)
    assert m.person_contacts == 0, (m.scenario, m.seed, m.min_person_distance_m)


def test_home_scenarios_are_packaged() -> None:
    assert set(HOME) <= set(list_scenarios())
    assert len(load_scenario("h3-crossing").others) == 2


def test_omni_rl_backs_off_in_the_corridor_turn_back() -> None:
    m = run_episode(load_scenario("h1-corridor-turn-back"), "omni-rl", 0).metrics
    _check(m)
    assert m.min_person_distance_m > 0.6  # kept (nearly) the 0.8 m personal space
    assert m.final_person_distance_m <= NEAR_END and m.target_switches == 0


def test_random_sample_omni_rl() -> None:
    sc = load_scenario("random", seed=2)  # two wandering others and a turn-back
    assert len(sc.others) == 2
    m = run_episode(sc, "omni-rl", 2).metrics
    _check(m)
    assert m.final_person_distance_m <= NEAR_END and m.target_switches == 0


REAL = load_config({}, profile="real")


def test_the_person_turning_back_in_the_corridor_is_not_walked_into(monkeypatch) -> None:
    """A ``real`` run of h1-corridor-turn-back (seed 9) that ended in contact with held
    step-aside rollouts (9 steps): the robot closed on the corridor wall too slowly. With the
    braked rollouts it steps to the wall at speed; without them (``ASIDE_BRAKE_TIMES = ()``) it
    is walked into again."""
    from rldwa.planning import navigator

    sc = load_scenario("h1-corridor-turn-back")
    m = run_episode(sc, "omni-rl", 9, REAL).metrics
    _check(m)
    assert m.final_person_distance_m <= NEAR_END
    monkeypatch.setattr(navigator, "ASIDE_BRAKE_TIMES", ())
    assert run_episode(sc, "omni-rl", 9, REAL).metrics.person_contacts > 0


#: Apartments per drive of the slow acceptance test (``RLDWA_APARTMENTS=4`` tries it on a few).
APARTMENTS = int(os.environ.get("RLDWA_APARTMENTS", "500"))
#: Seeds per scenario file of the slow scenario-file test (``RLDWA_SCENARIO_SEEDS``; 21 since
#: the thirteenth session: seeds 0-6 alone passed 56 of 56 with a policy that fails 3 of 168).
SCENARIO_SEEDS = int(os.environ.get("RLDWA_SCENARIO_SEEDS", "21"))
#: Worker processes of the slow tests (``RLDWA_JOBS``; default: every core).
JOBS = int(os.environ.get("RLDWA_JOBS", str(os.cpu_count() or 1)))


def _episode(job: tuple[str, int, str]):
    name, seed, controller = job
    scenario = load_scenario(name, seed=seed) if name == "random" else load_scenario(name)
    return run_episode(scenario, controller, seed, REAL).metrics


def _episodes(jobs: list[tuple[str, int, str]]) -> list:
    if JOBS <= 1:
        return [_episode(j) for j in jobs]
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    with ProcessPoolExecutor(JOBS, mp_context=get_context("spawn")) as pool:
        return list(pool.map(_episode, jobs, chunksize=1))


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["omni-rl", "omni-p", "diff"])
def test_every_scenario_file(controller: str) -> None:
    names = [n for n in list_scenarios() if n != "random"]
    ms = _episodes([(n, seed, controller) for n in names for seed in range(SCENARIO_SEEDS)])
    print(f"\n{controller}: {follow_summary(ms)}")
    if controller == "omni-rl":
        for m in ms:
            _check(m)
            assert m.final_person_distance_m <= NEAR_END, (m.scenario, m.seed, m.final_reason)


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["omni-rl", "omni-p", "diff"])
def test_500_random_apartments(controller: str) -> None:
    ms = _episodes([("random", s, controller) for s in range(APARTMENTS)])
    s = follow_summary(ms)
    print(f"\n{controller}: {s}")
    if controller == "omni-rl":
        assert s.meets_issue_10(), s
