"""Large-map benchmarks: steps/s and peak memory on the shared Nav2 warehouse and small house."""

from __future__ import annotations

import statistics

from rldwa.bench.common import shared_maps_dir


def bench_maps(repeats: int = 3, steps: int = 600) -> dict[str, float]:
    """``sim_steps_per_s_warehouse``, ``peak_rss_mb_warehouse`` and the same for the small house.

    The whole stack (ideal perception, proportional heading) in closed loop on the Nav2
    warehouse map (1006 x 1674 cells at 0.03 m) and the small house (500 x 500 at 0.05 m), each
    run in its own interpreter so the peak RSS is the run's (:mod:`rldwa.scale.bigmap`); steps/s
    median over ``repeats`` runs. Skipped (no keys) when ``../shared/maps`` is absent.
    """
    from rldwa.scale.bigmap import measure_in_subprocess

    base = shared_maps_dir()
    if base is None:
        return {}
    out: dict[str, float] = {}
    for name in ("small_house", "warehouse"):
        runs = [measure_in_subprocess(base / f"{name}.yaml", steps) for _ in range(repeats)]
        out[f"sim_steps_per_s_{name}"] = statistics.median(r["steps_per_s"] for r in runs)
        out[f"peak_rss_mb_{name}"] = max(r["peak_rss_mb"] for r in runs)
    return out
