"""What every benchmark shares: the timing rule and where the shared test maps are."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from pathlib import Path

__all__ = ["median_time", "shared_maps_dir"]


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


def shared_maps_dir() -> Path | None:
    """``../shared/maps`` beside the working folder or the repository, if it holds the maps."""
    for base in (Path.cwd(), Path(__file__).resolve().parents[3]):
        p = base.parent / "shared" / "maps"
        if (p / "warehouse.yaml").exists() and (p / "small_house.yaml").exists():
            return p
    return None
