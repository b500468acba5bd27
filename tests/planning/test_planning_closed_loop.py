"""Closed loop in the simulator: the full navigation stack (global planner + truncation + DWA).

* Random apartments: drive to a reachable goal (a person standing at a free point 2-6 m away,
  reachable in the costmap) within 40 s: no collision, >= 95 % of the goals reached. 20 episodes
  per drive in the default run, 200 per drive under ``-m slow``.
* The four paper scenarios, following the person's true position (goal updated every step; omni
  yaw from the authors' heuristic omega = clip(1.3 dtheta, 1.5)): no collision.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rldwa.config import Config
from rldwa.geometry import bearing_error
from rldwa.planning.navigator import Navigator
from rldwa.sim.simulator import Simulator
from rldwa.world.registry import load_scenario
from rldwa.world.scenario import PersonRoute, Scenario

CFG = Config()
CAP = 40.0


def _pick_goal(nav: Navigator, start: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A free point 2-6 m from the start (clearance >= 0.5 m) that the planner can reach."""
    cm = nav.costmap
    cells = np.argwhere(cm.distance >= 0.5)
    xy = cm.grid.cell_to_world(cells[:, 0], cells[:, 1])
    d = np.hypot(xy[:, 0] - start[0], xy[:, 1] - start[1])
    xy = xy[(d > 2.0) & (d < 6.0)]
    for k in rng.permutation(len(xy))[:50]:
        if nav.planner.is_reachable(start[:2], xy[k]) and nav.planner.plan(start[:2], xy[k]).ok:
            return xy[k]
    raise AssertionError("no reachable goal in this apartment")  # pragma: no cover


def _goal_episode(seed: int, drive: str) -> tuple[bool, int]:
    """One apartment: (goal reached, collisions)."""
    sc = load_scenario("random", seed=seed)
    nav = Navigator(sc.grid, CFG, drive)
    goal = _pick_goal(nav, np.asarray(sc.robot_start), np.random.default_rng(seed))
    world = Scenario("goal", sc.grid, sc.robot_start, PersonRoute(goal[None, :], 0.5),
                     duration=CAP)
    sim = Simulator(world, CFG, drive, np.random.default_rng(seed))
    obs = sim.reset()
    while sim.time < CAP - 1e-9:
        out = nav.compute(obs.time, obs.odom, obs.scan, goal)
        if out.status == "arrived":
            return True, sim.collisions
        obs = sim.step(out.command)
    return False, sim.collisions


def _apartments(drive: str, n: int) -> None:
    results = [_goal_episode(seed, drive) for seed in range(n)]
    reached = sum(r for r, _ in results)
    collisions = sum(c for _, c in results)
    print(f"\n{drive}: {reached}/{n} goals reached ({100.0 * reached / n:.1f} %), "
          f"{collisions} collisions")
    assert collisions == 0
    assert reached >= 0.95 * n


@pytest.mark.parametrize("drive", ["omni", "diff"])
def test_random_apartments_reach_goals(drive: str) -> None:
    _apartments(drive, 20)


@pytest.mark.slow
@pytest.mark.parametrize("drive", ["omni", "diff"])
def test_random_apartments_reach_goals_200(drive: str) -> None:
    _apartments(drive, 200)


@pytest.mark.parametrize("drive", ["omni", "diff"])
@pytest.mark.parametrize("name", ["s1-u-path", "s2-narrow", "s3-clutter", "s4-wall"])
def test_paper_scenarios_follow_true_person(name: str, drive: str) -> None:
    sc = load_scenario(name)
    nav = Navigator(sc.grid, CFG, drive)
    sim = Simulator(sc, CFG, drive, np.random.default_rng(0))
    obs = sim.reset()
    d_min, dtheta, moved = math.inf, [], 0.0
    start = np.asarray(sc.robot_start)[:2]
    while not sim.done:
        p, o = sim.person_state, obs.odom
        err = bearing_error((o.x, o.y, o.theta), (p.x, p.y))
        omega = max(-1.5, min(1.5, 1.3 * err)) if drive == "omni" else None
        out = nav.compute(obs.time, o, obs.scan, np.array([p.x, p.y]), omega=omega)
        obs = sim.step(out.command)
        p, o = sim.person_state, obs.odom
        d_min = min(d_min, math.hypot(o.x - p.x, o.y - p.y))
        dtheta.append(abs(bearing_error((o.x, o.y, o.theta), (p.x, p.y))))
        moved = max(moved, float(np.hypot(o.x - start[0], o.y - start[1])))
    mean_deg = math.degrees(float(np.mean(dtheta)))
    print(f"\n{name} {drive}: collisions {sim.collisions}, min person distance {d_min:.3f} m, "
          f"mean |dtheta| {mean_deg:.2f} deg, steps {sim.steps}")
    assert sim.collisions == 0
    # It really followed: the person's route ends far from the robot's start, and the robot
    # ended near the person.
    end = sim.person_state
    assert moved > 3.0
    assert math.hypot(obs.odom.x - end.x, obs.odom.y - end.y) < 2.0
    assert d_min > CFG.robot.radius + CFG.person.radius
