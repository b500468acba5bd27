"""Benchmarks of the hot paths (``rldwa bench``): medians over repeated runs on this machine.

Each benchmark is a function ``name() -> dict[str, float]`` registered in :data:`BENCHMARKS`; the
keys are the JSON keys of DESIGN.md section 5. Figures are medians of ``repeats`` timed blocks,
after a warm-up call (numba compilation is not timed).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from rldwa.bench.common import median_time
from rldwa.bench.learning import bench_rl
from rldwa.bench.maps import bench_maps
from rldwa.bench.perception import bench_perception
from rldwa.bench.planning import bench_planning
from rldwa.bench.sim import bench_lidar, bench_sim, bench_stack
from rldwa.bench.worlds import bench_worlds
from rldwa.errors import RldwaError

__all__ = [
    "BENCHMARKS", "bench_camera", "bench_lidar", "bench_maps", "bench_perception",
    "bench_planning", "bench_rl", "bench_sim", "bench_stack", "bench_worlds", "median_time",
    "run_benchmarks", "write_json",
]


def bench_camera(repeats: int = 5) -> dict[str, Any]:
    """``perception_fps``, ``pose_ms``: real-frame perception, :mod:`rldwa.bench.camera`."""
    from rldwa.bench.camera import bench_camera as run

    return run(repeats=repeats)


BENCHMARKS: dict[str, Callable[..., dict[str, Any]]] = {
    "lidar": bench_lidar,
    "sim": bench_sim,
    "stack": bench_stack,
    "rl": bench_rl,
    "planning": bench_planning,
    "perception": bench_perception,
    "camera": bench_camera,
    "maps": bench_maps,
    "worlds": bench_worlds,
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
