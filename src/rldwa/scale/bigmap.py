"""Closed-loop runs on real map_server maps, for the large-map benchmarks.

:func:`map_scenario` makes a follow scenario on any map without hand-picked coordinates: the robot
starts at the free cell of greatest clearance nearest the map's centre, and the person walks
from 1.5 m ahead of it along the longest clear of 16 directions (up to ``length`` m), then back.
:func:`measure` runs the whole stack (``PersonFollower`` + ``Simulator``, ideal perception) for
a number of steps and reports steps/s; :func:`measure_in_subprocess` does it in a fresh Python
process and adds that process's peak resident memory (``ru_maxrss``), so the figure is the run's
own and not the benchmark driver's.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def map_scenario(map_yaml: str | Path, length: float = 12.0, duration: float = 60.0):
    """A follow scenario on ``map_yaml`` (see the module docstring)."""
    from rldwa.geometry import Pose2D
    from rldwa.world.grid import OccupancyGrid
    from rldwa.world.scenario import PersonRoute, Scenario

    grid = OccupancyGrid.from_yaml(map_yaml)
    dist = grid.distance_field()
    rows, cols = np.nonzero(dist >= min(1.2, float(dist.max()) * 0.8))
    h, w = grid.shape
    k = int(np.argmin((rows - h / 2) ** 2 + (cols - w / 2) ** 2))
    start = grid.cell_to_world(rows[k], cols[k])
    angles = np.linspace(-np.pi, np.pi, 16, endpoint=False)
    # Clear for the person disc: the shortest of three parallel rays 0.35 m apart.
    free = np.array([min(float(grid.cast_rays(start[0] - o * math.sin(a),
                                              start[1] + o * math.cos(a), np.array([a]),
                                              40.0)[0]) for o in (-0.35, 0.0, 0.35))
                     for a in angles])
    j = int(np.argmax(free))
    a = float(angles[j])
    u = np.array([math.cos(a), math.sin(a)])
    walk = max(min(length, float(free[j]) - 1.0), 2.0)
    p0, p1 = start + 1.5 * u, start + walk * u
    route = PersonRoute(np.array([p0, p1, p0]), speed=0.5)
    return Scenario(name=Path(map_yaml).stem, grid=grid,
                    robot_start=Pose2D(float(start[0]), float(start[1]), a), person=route,
                    duration=duration)


def measure(map_yaml: str | Path, steps: int = 600) -> dict[str, float]:
    """Steps/s of the whole stack on ``map_yaml`` (setup not timed) and the setup time, s."""
    from rldwa.config import Config, merge_config
    from rldwa.control.follower import FollowerInput, PersonFollower
    from rldwa.control.heading import ProportionalHeading
    from rldwa.sim.simulator import Simulator

    t0 = time.perf_counter()
    sc = map_scenario(map_yaml)
    cfg = merge_config(Config(), {"sim": {"perception": "ideal"}})
    follower = PersonFollower(sc.grid, cfg, drive="omni", heading=ProportionalHeading())
    sim = Simulator(sc, cfg, rng=np.random.default_rng(0))
    obs = sim.reset()
    setup = time.perf_counter() - t0
    for _ in range(40):  # warm-up (compiled kernels, caches)
        obs = sim.step(follower.step(FollowerInput(obs.time, obs.odom, obs.scan,
                                                   obs.person)).command)
    t0 = time.perf_counter()
    for _ in range(steps):
        if sim.done:
            obs = sim.reset()
            follower.reset()
        out = follower.step(FollowerInput(obs.time, obs.odom, obs.scan, obs.person))
        obs = sim.step(out.command)
    return {"steps_per_s": steps / (time.perf_counter() - t0), "setup_s": setup}


def peak_rss_mb() -> float:
    """This process's peak resident memory, MB.

    ``VmHWM`` of ``/proc/self/status`` where there is one (Linux): it belongs to the process's
    own address space, whereas ``getrusage``'s ``ru_maxrss`` survives ``fork`` + ``exec`` and
    reports the parent's peak when that was higher (a benchmark run after training's would read
    the training's memory). ``ru_maxrss`` elsewhere.
    """
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def measure_in_subprocess(map_yaml: str | Path, steps: int = 600) -> dict[str, float]:
    """:func:`measure` in a fresh interpreter, plus its peak RSS (``peak_rss_mb``)."""
    code = ("import json, sys\n"
            "from rldwa.scale.bigmap import measure, peak_rss_mb\n"
            "r = measure(sys.argv[1], int(sys.argv[2]))\n"
            "r['peak_rss_mb'] = peak_rss_mb()\n"
            "print(json.dumps(r))\n")
    p = subprocess.run([sys.executable, "-c", code, str(map_yaml), str(steps)],
                       capture_output=True, text=True, timeout=1800, check=False)
    if p.returncode != 0:
        raise RuntimeError(f"map benchmark failed: {p.stderr.strip().splitlines()[-1:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])
