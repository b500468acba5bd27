"""Shared fixtures: seeded generators, small worlds and the optional shared data folder."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import worlds
from rldwa.world.grid import OccupancyGrid

SHARED = Path(__file__).resolve().parents[1].parent / "shared"


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator: tests are reproducible."""
    return np.random.default_rng(12345)


@pytest.fixture
def shared_dir() -> Path:
    """``../shared`` beside the checkout; tests using it skip when it is absent."""
    if not SHARED.is_dir():
        pytest.skip("../shared is absent")
    return SHARED


@pytest.fixture
def small_house(shared_dir: Path) -> OccupancyGrid:
    """The real ROS map_server map of the AWS small house."""
    path = shared_dir / "maps" / "small_house.yaml"
    if not path.exists():
        pytest.skip("small_house map is absent")
    return OccupancyGrid.from_yaml(path)


@pytest.fixture
def box_world() -> OccupancyGrid:
    """A 6 m x 4 m room with 0.1 m walls and a 1 m square block in the middle."""
    return worlds.box_world()
