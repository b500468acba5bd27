"""Planning benchmarks: the global planner and the DWA local planner."""

from __future__ import annotations

import numpy as np

from rldwa.bench.common import median_time
from rldwa.bench.sim import bench_map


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
    grid = bench_map()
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
