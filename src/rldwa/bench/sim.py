"""Simulator and whole-stack benchmarks: the ray cast, world steps, the closed-loop stack."""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from rldwa.bench.common import median_time, shared_maps_dir
from rldwa.errors import RldwaError


def bench_map():
    """The small-house map if ``../shared`` is reachable, else a procedural apartment."""
    from rldwa.world.grid import OccupancyGrid

    maps = shared_maps_dir()
    if maps is not None:
        return OccupancyGrid.from_yaml(maps / "small_house.yaml")
    from rldwa.world.registry import load_scenario

    return load_scenario("random", seed=0).grid


def bench_lidar(repeats: int = 5) -> dict[str, float]:
    """``lidar_scan_us``: one 360-beam grid ray cast on the small-house map."""
    grid = bench_map()
    rng = np.random.default_rng(0)
    free = np.argwhere(~grid.obstacle_mask & (grid.distance_field() > 0.3))
    cells = free[rng.integers(0, len(free), 64)]
    pts = grid.cell_to_world(cells[:, 0], cells[:, 1])
    angles = np.linspace(-np.pi, np.pi, 360, endpoint=False)
    k = [0]

    def one() -> None:
        p = pts[k[0] % len(pts)]
        k[0] += 1
        grid.cast_rays(p[0], p[1], angles, 12.0)

    return {"lidar_scan_us": median_time(one, 200, repeats) * 1e6}


def bench_sim(repeats: int = 5, steps: int = 600) -> dict[str, float]:
    """``world_steps_per_s``: closed-loop world steps (kinematics, person, LiDAR, camera, log).

    Scenario ``s1-u-path`` with a trivial follower (keep 1 m, face the person; no planner),
    ``steps`` steps per timed block (reset when the run ends), median over ``repeats`` blocks:
    the cost of the simulator alone (issue 2's target), with the ``ideal`` perception (camera
    visibility: FOV, range, line of sight). ``world_steps_per_s_keypoints``: the same with the
    ``keypoints`` perception (synthetic skeleton and depth, then the real box -> SORT -> C ->
    depth pipeline on every visible step). ``sim_lidar_scan_us``: one LiDAR scan with the
    person disc inside the simulator.
    """
    from rldwa.config import Config, merge_config
    from rldwa.sim.simulator import Simulator
    from rldwa.world.registry import load_scenario

    scenario = load_scenario("s1-u-path")
    figures: dict[str, float] = {}
    for key, mode in (("world_steps_per_s", "ideal"), ("world_steps_per_s_keypoints", "keypoints")):
        cfg = merge_config(Config(), {"sim": {"perception": mode}})
        sim = Simulator(scenario, cfg, rng=np.random.default_rng(0))
        runner = _trivial_runner(sim)
        figures[key] = steps / median_time(lambda r=runner: r.run_steps(steps), 1, repeats)
    sim.reset()
    disc = np.array([[sim.person_state[0], sim.person_state[1], sim.config.person.radius]])
    rng = np.random.default_rng(1)

    def scan() -> None:
        sim.lidar.scan(sim.grid, sim.robot_pose, rng, disc)

    figures["sim_lidar_scan_us"] = median_time(scan, 500, repeats) * 1e6
    return figures


def _trivial_runner(sim: Any) -> Any:
    """The simulator under a trivial follower (keep 1 m, face the person; ground truth)."""

    from rldwa.sim.episode import EpisodeRunner
    from rldwa.types import Command

    def control(obs: Any) -> Command:
        p, r = sim.person_state, sim.robot_pose
        dx, dy = p[0] - r[0], p[1] - r[1]
        b = (math.atan2(dy, dx) - r[2] + math.pi) % (2.0 * math.pi) - math.pi
        k = 0.8 * (math.hypot(dx, dy) - 1.0)
        return Command(k * math.cos(b), k * math.sin(b), 1.3 * b)

    return EpisodeRunner(sim, control)


def bench_stack(repeats: int = 5, steps: int = 400) -> dict[str, float]:
    """``sim_steps_per_s`` and ``follower_step_ms``: the whole stack in closed loop.

    ``s1-u-path``, omnidirectional drive, the :class:`~rldwa.control.follower.PersonFollower`
    with the shipped SAC policy (the proportional heuristic if no policy is installed): world
    step + follower step per simulated step (DESIGN.md section 5). ``follower_step_ms`` is the
    follower alone (perception estimate, heading, global replan at 1 Hz, DWA) per step.
    ``sim_steps_per_s_real`` is the same loop under the ``real`` profile (timed 30 Hz
    perception, latency, misses, lag, drift, gait, 5.5 Hz LiDAR) and ``real_step_overhead``
    its cost per step relative to ``ideal`` (0.15: 15 % slower); the two are timed in
    interleaved blocks so that other load on the machine hits both alike.
    """
    from rldwa.config import load_config
    from rldwa.control.controllers import make_follower
    from rldwa.sim.episode import EpisodeRunner, follower_controller
    from rldwa.sim.simulator import Simulator
    from rldwa.world.registry import load_scenario

    sc = load_scenario("s1-u-path")

    def loop(cfg: Any) -> Callable[[], tuple[float, float]]:
        try:
            follower = make_follower("omni-rl", sc.grid, cfg)
        except RldwaError:
            follower = make_follower("omni-p", sc.grid, cfg)
        sim = Simulator(sc, cfg, rng=np.random.default_rng(0))
        state = {"follower_s": 0.0}
        control = follower_controller(follower)

        def timed(obs: Any) -> Any:
            t0 = time.perf_counter()
            cmd = control(obs)
            state["follower_s"] += time.perf_counter() - t0
            return cmd

        runner = EpisodeRunner(sim, timed, on_reset=follower.reset)

        def block() -> tuple[float, float]:
            state["follower_s"] = 0.0
            t0 = time.perf_counter()
            runner.run_steps(steps)
            return (time.perf_counter() - t0) / steps, state["follower_s"] / steps

        return block

    ideal, real = loop(load_config(profile="ideal")), loop(load_config(profile="real"))
    ideal()  # warm-up
    real()
    per_step, follower_s, per_real = [], [], []
    for _ in range(repeats):
        a, f = ideal()
        per_step.append(a)
        follower_s.append(f)
        per_real.append(real()[0])
    return {
        "sim_steps_per_s": 1.0 / statistics.median(per_step),
        "follower_step_ms": statistics.median(follower_s) * 1e3,
        "sim_steps_per_s_real": 1.0 / statistics.median(per_real),
        "real_step_overhead": statistics.median(per_real) / statistics.median(per_step) - 1.0,
    }
