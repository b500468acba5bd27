"""Large-map benchmark helpers: a valid follow scenario on any map, a measured run."""

from __future__ import annotations

from pathlib import Path

from rldwa.scale.bigmap import map_scenario, measure
from rldwa.world.schema import validate_scenario


def test_map_scenario_is_valid_and_runs(tmp_path: Path, box_world) -> None:
    path = box_world.to_yaml(tmp_path / "box.yaml")
    sc = map_scenario(path, length=4.0)
    validate_scenario(sc)  # start and route clear for the robot and person discs
    assert sc.person.length > 0.5
    r = measure(path, steps=30)
    assert r["steps_per_s"] > 0 and r["setup_s"] > 0


def test_peak_rss_is_the_child_s_own_not_its_parent_s() -> None:
    """``ru_maxrss`` survives fork + exec; the benchmark's figure must not read the parent's."""
    import subprocess
    import sys

    import numpy as np

    from rldwa.scale.bigmap import peak_rss_mb

    big = np.ones(40_000_000)  # ~320 MB resident in this process
    assert peak_rss_mb() > 300
    code = "from rldwa.scale.bigmap import peak_rss_mb; print(peak_rss_mb())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120).stdout
    assert float(out) < 250 and big[0] == 1.0
