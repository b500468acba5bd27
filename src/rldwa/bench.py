"""Benchmarks of the hot paths (``rldwa bench``): medians over repeated runs on this machine.

Each benchmark is a function ``name() -> dict[str, float]`` registered in :data:`BENCHMARKS`; the
keys are the JSON keys of DESIGN.md section 5. Figures are medians of ``repeats`` timed blocks,
after a warm-up call (numba compilation is not timed).
"""

from __future__ import annotations

import itertools
import json
import statistics
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from rldwa.errors import RldwaError


def median_time(fn: Callable[[], object], number: int, repeats: int) -> float:
    """Median over ``repeats`` blocks of the mean wall time of ``number`` calls of ``fn``, s."""
    fn()  # warm-up (compilation, caches)
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        samples.append((time.perf_counter() - t0) / number)
    return statistics.median(samples)


def _bench_map():
    """The small-house map if ``../shared`` is reachable, else a procedural apartment."""
    from rldwa.world.grid import OccupancyGrid

    for base in (Path.cwd(), Path(__file__).resolve().parents[2]):
        p = base.parent / "shared" / "maps" / "small_house.yaml"
        if p.exists():
            return OccupancyGrid.from_yaml(p)
    from rldwa.world.registry import load_scenario

    return load_scenario("random", seed=0).grid


def bench_lidar(repeats: int = 5) -> dict[str, float]:
    """``lidar_scan_us``: one 360-beam grid ray cast on the small-house map."""
    grid = _bench_map()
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
    import math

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


def bench_rl(repeats: int = 5, updates: int = 10) -> dict[str, float]:
    """``policy_us`` and ``sac_updates_per_s``: the yaw policy's inference and training cost.

    ``policy_us``: one single-observation :meth:`NumpyPolicy.act` of the shipped policy (random
    512/256/256 weights if none is installed). ``sac_updates_per_s``: SB3 SAC gradient updates
    of the paper's networks (512/256/256, batch 256) on a filled replay buffer, with one torch
    thread (on this shared 2-core machine two threads are slower as soon as another process
    runs); ``sac_updates_per_s_b64``: the same at batch 64 (the quick preset).
    """
    from rldwa.control.observation import obs_spec
    from rldwa.control.policy import NumpyPolicy, default_policy_path

    rng = np.random.default_rng(0)
    spec = obs_spec("paper")
    try:
        policy = NumpyPolicy.load(default_policy_path())
    except RldwaError:
        sizes = [spec.size, 512, 256, 256]
        layers = [(rng.normal(0, 0.05, (o, i)), rng.normal(0, 0.05, o))
                  for i, o in itertools.pairwise(sizes)]
        policy = NumpyPolicy(layers, (rng.normal(0, 0.05, (1, 256)), np.zeros(1)))
    obs = rng.uniform(spec.low, spec.high, (64, spec.size)).astype(np.float32)
    k = [0]

    def act() -> None:
        policy.act(obs[k[0] % 64])
        k[0] += 1

    out = {"policy_us": median_time(act, 2000, repeats) * 1e6}

    import torch

    from rldwa.rl.env import PersonFollowYawEnv
    from rldwa.rl.sac import make_sac

    model = make_sac(PersonFollowYawEnv(), seed=0, buffer_size=5000, learning_starts=0)
    model._setup_learn(1)
    buf = model.replay_buffer
    n = 2000
    o = rng.uniform(spec.low, spec.high, (n, 1, spec.size)).astype(np.float32)
    a = rng.uniform(-1, 1, (n, 1, 1)).astype(np.float32)
    for i in range(n - 1):
        buf.add(o[i], o[i + 1], a[i], np.array([rng.uniform(-1, 1)]), np.array([False]), [{}])
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        for key, batch in (("sac_updates_per_s", 256), ("sac_updates_per_s_b64", 64)):
            t = median_time(lambda b=batch: model.train(gradient_steps=updates, batch_size=b),
                            1, repeats)
            out[key] = updates / t
    finally:
        torch.set_num_threads(threads)
    return out


def bench_planning(repeats: int = 5) -> dict[str, float]:
    """``global_plan_ms`` and ``dwa_plan_ms`` (omni; ``dwa_plan_ms_diff`` for the diff base).

    On the small-house map (500 x 500 cells): ``global_plan_ms`` is one
    :meth:`GlobalPlanner.plan` between free points at least 8 m apart (across the house);
    ``dwa_plan_ms`` one :meth:`HolonomicDWA.plan` (vx 20 x vy 5 samples, sim_time 1.7 s) with a
    360-beam scan cast from the map (with 0.01 m noise) and the truncated global path.
    """
    from rldwa.config import Config
    from rldwa.planning.costmap import Costmap, scan_points
    from rldwa.planning.dwa.planner import DifferentialDWA, HolonomicDWA
    from rldwa.planning.global_planner import GlobalPlanner
    from rldwa.planning.path import truncate_path
    from rldwa.types import LaserScan

    cfg = Config()
    grid = _bench_map()
    cm = Costmap.from_grid(grid, cfg.robot, cfg.costmap)
    planner = GlobalPlanner(cm)
    rng = np.random.default_rng(0)
    free = np.argwhere(cm.distance > 0.5)
    pts = grid.cell_to_world(free[:, 0], free[:, 1])
    pairs: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    angles = -np.pi + 2 * np.pi / 360 * np.arange(360)
    while len(pairs) < 16:
        a, b = pts[rng.integers(0, len(pts), 2)]
        if np.hypot(*(b - a)) < 8.0:
            continue
        res = planner.plan(a, b)
        if res.ok:
            pairs.append((a, b, truncate_path(res.path, cfg.follow.truncate_distance)))
    cases = []
    for a, _, path in pairs:
        th = float(rng.uniform(-np.pi, np.pi))
        r = grid.cast_rays(a[0], a[1], angles + th, 12.0) + rng.normal(0, 0.01, 360)
        scan = LaserScan(r, -np.pi, 2 * np.pi / 360, 0.15, 12.0)
        cases.append((np.array([a[0], a[1], th]), path, scan_points(scan, (a[0], a[1], th))))
    k = [0]

    def glob() -> None:
        a, b, _ = pairs[k[0] % len(pairs)]
        k[0] += 1
        planner.plan(a, b)

    out = {"global_plan_ms": median_time(glob, 16, repeats) * 1e3}
    for key, cls in (("dwa_plan_ms", HolonomicDWA), ("dwa_plan_ms_diff", DifferentialDWA)):
        dwa = cls(cfg.robot, cfg.dwa, cfg.costmap, dt=cfg.sim.dt)

        def local(dwa=dwa) -> None:
            pose, path, scan_xy = cases[k[0] % len(cases)]
            k[0] += 1
            dwa.plan(pose, (0.3, 0.1, 0.2), path, scan_xy, cm, omega=0.5)

        out[key] = median_time(local, 100, repeats) * 1e3
    return out


def bench_perception(repeats: int = 5, frames: int = 200) -> dict[str, float]:
    """``sort_update_us`` and the perception pipeline's cost per camera frame.

    ``sort_update_us``: one :meth:`SortTracker.update` with 6 moving, noisy person boxes per frame
    (MOT15's mean is 6.4), median over ``repeats`` passes of ``frames`` frames;
    ``sort_update_us_1``: the same with the one followed person. ``localizer_update_us``: one
    :meth:`PersonLocalizer.update` (box, SORT, C, depth window, map frame) on a synthetic person;
    ``synthetic_frame_us``: the simulator's synthetic keypoints plus its depth lookup at C.
    """
    from rldwa.config import CameraConfig
    from rldwa.geometry import Pose2D
    from rldwa.perception.pipeline import PersonLocalizer
    from rldwa.perception.sort import SortTracker
    from rldwa.sim.camera import Camera

    rng = np.random.default_rng(0)
    out: dict[str, float] = {}
    for key, n in (("sort_update_us", 6), ("sort_update_us_1", 1)):
        start = np.column_stack([rng.uniform(0, 560, n), rng.uniform(0, 200, n)])
        size = np.column_stack([rng.uniform(40, 80, n), rng.uniform(120, 260, n)])
        vel = rng.normal(0, 2.0, (n, 2))
        seq = []
        for k in range(frames):
            xy = start + k * vel + rng.normal(0, 1.0, (n, 2))
            seq.append(np.column_stack([xy, xy + size, np.full(n, 0.9)]))
        tracker = SortTracker()

        def run(tracker=tracker, seq=seq) -> None:
            tracker.reset()
            for d in seq:
                tracker.update(d)

        out[key] = median_time(run, 1, repeats) / frames * 1e6
    cam = Camera(CameraConfig())
    pose = Pose2D(0.0, 0.0, 0.0)
    person = (3.0, 0.3, np.pi)
    people = np.array([person])
    kps = [cam.synthetic_keypoints(None, pose, person, rng) for _ in range(64)]
    depth = cam.depth_lookup(None, pose, people, rng)
    loc = PersonLocalizer(cam.config)
    k = [0]

    def step() -> None:
        loc.update([kps[k[0] % 64]], depth, pose, 0.05 * k[0])
        k[0] += 1

    out["localizer_update_us"] = median_time(step, 500, repeats) * 1e6
    cols, rows = np.meshgrid(np.arange(318, 323), np.arange(180, 185))

    def frame() -> None:
        cam.synthetic_keypoints(None, pose, person, rng)
        cam.depth_lookup(None, pose, people, rng)(cols.ravel(), rows.ravel())

    out["synthetic_frame_us"] = median_time(frame, 500, repeats) * 1e6
    return out


def bench_camera(repeats: int = 5) -> dict[str, Any]:
    """``perception_fps``, ``pose_ms``: real-frame perception, :mod:`rldwa.bench_camera`."""
    from rldwa.bench_camera import bench_camera as run

    return run(repeats=repeats)


def bench_maps(repeats: int = 3, steps: int = 600) -> dict[str, float]:
    """``sim_steps_per_s_warehouse``, ``peak_rss_mb_warehouse`` and the same for the small house.

    The whole stack (ideal perception, proportional heading) in closed loop on the Nav2
    warehouse map (1006 x 1674 cells at 0.03 m) and the small house (500 x 500 at 0.05 m), each
    run in its own interpreter so the peak RSS is the run's (:mod:`rldwa.scale.bigmap`); steps/s
    median over ``repeats`` runs. Skipped (no keys) when ``../shared/maps`` is absent.
    """
    from rldwa.scale.bigmap import measure_in_subprocess

    base = _bench_map_dir()
    if base is None:
        return {}
    out: dict[str, float] = {}
    for name in ("small_house", "warehouse"):
        runs = [measure_in_subprocess(base / f"{name}.yaml", steps) for _ in range(repeats)]
        out[f"sim_steps_per_s_{name}"] = statistics.median(r["steps_per_s"] for r in runs)
        out[f"peak_rss_mb_{name}"] = max(r["peak_rss_mb"] for r in runs)
    return out


def _bench_map_dir() -> Path | None:
    for base in (Path.cwd(), Path(__file__).resolve().parents[2]):
        p = base.parent / "shared" / "maps"
        if (p / "warehouse.yaml").exists():
            return p
    return None


BENCHMARKS: dict[str, Callable[..., dict[str, Any]]] = {
    "lidar": bench_lidar,
    "sim": bench_sim,
    "stack": bench_stack,
    "rl": bench_rl,
    "planning": bench_planning,
    "perception": bench_perception,
    "camera": bench_camera,
    "maps": bench_maps,
}


def run_benchmarks(only: Iterable[str] | None = None, repeats: int = 5) -> dict[str, float]:
    """Run the selected benchmarks (all by default) and merge their figures."""
    names = list(only) if only else list(BENCHMARKS)
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        raise RldwaError(f"unknown benchmark {unknown[0]!r}; choose from {', '.join(BENCHMARKS)}")
    if repeats < 1:
        raise RldwaError("--repeats must be at least 1")
    out: dict[str, float] = {}
    for name in names:
        out.update(BENCHMARKS[name](repeats=repeats))
    return out


def write_json(results: dict[str, float], path: str | Path) -> None:
    """Write the figures as one JSON object (atomically: no half-written file)."""
    from rldwa.atomic import atomic_write_text

    atomic_write_text(path, json.dumps(results, indent=2, sort_keys=True) + "\n")
