"""World-generation benchmark: ``apartment_ms``, one procedural apartment (``random`` scenario)."""

from __future__ import annotations

import itertools

import numpy as np

from rldwa.bench.common import median_time


def bench_worlds(repeats: int = 5) -> dict[str, float]:
    """``apartment_ms``: generating one procedural apartment with its person route, ms.

    Each call draws a new apartment (seeds 1, 2, ...), as a training run does every
    ``start_every`` episodes; target < 300 ms (it used to be a timed unit test).
    """
    from rldwa.world.apartment import random_apartment

    seeds = itertools.count(1)

    def one() -> None:
        random_apartment(np.random.default_rng(next(seeds)))

    return {"apartment_ms": median_time(one, 4, repeats) * 1e3}
