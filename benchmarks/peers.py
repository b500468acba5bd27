"""Time rldwa's hot paths beside the peers' on this machine, interleaved (issue 13).

Peers (none is a dependency of rldwa; each is timed only if given):

- IR-SIM (``pip install ir-sim`` in the same environment): one world step of an omnidirectional
  robot with a 360-beam, 12 m 2D LiDAR in a furnished 10 m room of IR-SIM's own geometry,
  against rldwa's ``world_steps_per_s`` loop (``s1-u-path``, a grid map, 360 beams, 12 m).
- PythonRobotics (a checkout: ``--pythonrobotics PATH``): one ``dwa_control`` cycle of
  ``PathPlanning/DynamicWindowApproach/dynamic_window_approach.py`` with its own default config
  and obstacles, against rldwa's ``dwa_plan_ms`` (omni, 100 candidates, a 360-point scan).
- abewley/sort (a checkout: ``--sort PATH``; needs ``filterpy`` and ``scipy``): SORT over the
  MOT15 detections in ``../shared/mot15``, frames per second, against
  :class:`rldwa.perception.sort.SortTracker` in frame mode on the same detections.

Each figure is the median of ``--rounds`` rounds, the rounds of rldwa and of the peer
interleaved so that other load on the machine hits both alike. Run it with an interpreter that
has rldwa (and the peer's package for IR-SIM)::

    python benchmarks/peers.py --pythonrobotics ~/src/PythonRobotics --sort ~/src/sort \
        [--irsim] [--rounds 3] [--json peers.json]

It prints one line per figure: ``name  rldwa  peer  ratio``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"


def timed(fn: Callable[[], object], number: int) -> float:
    """Mean wall time of ``number`` calls of ``fn`` after one warm-up call, s."""
    fn()
    t0 = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - t0) / number


# ------------------------------------------------------------------------------- IR-SIM
def irsim_step(steps: int = 200) -> Callable[[], float]:
    """IR-SIM: seconds per world step (omni robot, 360-beam 12 m LiDAR, a furnished room).

    The room is IR-SIM's own geometry (10 m x 10 m, four walls, six pieces of furniture):
    IR-SIM turns an ``obstacle_map`` image into line segments, and on the 500 x 500 small
    house that made one step take ~4 s here, so a grid map would not measure its core.
    """
    import irsim

    tmp = Path(tempfile.mkdtemp(prefix="rldwa-peers-"))
    furniture = "\n".join(
        f"  - shape: {{name: 'rectangle', length: {w}, width: {h}}}\n"
        f"    state: [{x}, {y}, 0]\n    kinematics: {{name: 'static'}}"
        for x, y, w, h in ((2, 2, 1.2, 0.6), (7.5, 2.5, 0.8, 0.8), (5, 5, 2.0, 1.0),
                           (2, 8, 0.6, 1.6), (8, 8, 1.0, 1.0), (5, 8.5, 1.5, 0.5)))
    walls = "\n".join(
        f"  - shape: {{name: 'linestring', vertices: {v}}}\n    kinematics: {{name: 'static'}}"
        for v in ("[[0, 0], [10, 0]]", "[[10, 0], [10, 10]]", "[[10, 10], [0, 10]]",
                  "[[0, 10], [0, 0]]"))
    (tmp / "world.yaml").write_text(f"""
world:
  height: 10
  width: 10
  step_time: 0.05
  sample_time: 0.05
  collision_mode: 'unobstructed'
robot:
  - kinematics: {{name: 'omni'}}
    shape: {{name: 'circle', radius: 0.2}}
    state: [3.5, 3.5, 0]
    goal: [6.5, 6.5, 0]
    behavior: {{name: 'dash'}}
    sensors:
      - name: 'lidar2d'
        range_min: 0.15
        range_max: 12
        angle_range: 6.283185307
        number: 360
obstacle:
{walls}
{furniture}
""")
    env = irsim.make(str(tmp / "world.yaml"), display=False)

    def block() -> float:
        return timed(env.step, steps)

    return block


def rldwa_world_step(steps: int = 600) -> Callable[[], float]:
    """rldwa: seconds per world step (the bench's ``world_steps_per_s`` loop, ideal)."""
    from rldwa.bench.sim import _trivial_runner
    from rldwa.config import Config, merge_config
    from rldwa.sim.simulator import Simulator
    from rldwa.world.registry import load_scenario

    cfg = merge_config(Config(), {"sim": {"perception": "ideal"}})
    sim = Simulator(load_scenario("s1-u-path"), cfg, rng=np.random.default_rng(0))
    runner = _trivial_runner(sim)

    def block() -> float:
        return timed(lambda: runner.run_steps(steps), 1) / steps

    return block


# ------------------------------------------------------------------------ PythonRobotics
def pythonrobotics_dwa(path: Path, cycles: int = 10) -> Callable[[], float]:
    """PythonRobotics ``dwa_control``: seconds per planning cycle (its default config)."""
    f = path / "PathPlanning" / "DynamicWindowApproach" / "dynamic_window_approach.py"
    spec = importlib.util.spec_from_file_location("pr_dwa", f)
    if spec is None or spec.loader is None:
        raise SystemExit(f"peers: cannot load {f}")
    mod = importlib.util.module_from_spec(spec)
    import matplotlib

    matplotlib.use("Agg")
    spec.loader.exec_module(mod)
    config = mod.config
    x = np.array([0.0, 0.0, np.pi / 8.0, 0.0, 0.0])
    goal = np.array([10.0, 10.0])

    def block() -> float:
        return timed(lambda: mod.dwa_control(x, config, goal, config.ob), cycles)

    return block


def rldwa_dwa(cycles: int = 200) -> Callable[[], float]:
    """rldwa: seconds per ``HolonomicDWA.plan`` (the bench's ``dwa_plan_ms`` workload)."""
    import rldwa.bench.planning as bp

    src = bp.bench_planning

    def block() -> float:
        return src(repeats=1)["dwa_plan_ms"] * 1e-3

    return block


# ---------------------------------------------------------------------------------- SORT
def _mot_detections() -> list[list[np.ndarray]]:
    seqs = []
    for f in sorted((SHARED / "mot15").glob("*.det.txt")):
        d = np.loadtxt(f, delimiter=",")
        frames = []
        for k in range(int(d[:, 0].max())):
            rows = d[d[:, 0] == k + 1]
            b = rows[:, 2:7].copy()
            b[:, 2:4] += b[:, 0:2]  # x, y, w, h -> x1, y1, x2, y2
            frames.append(b)
        seqs.append(frames)
    return seqs


def original_sort(path: Path) -> Callable[[], float]:
    """abewley/sort: seconds per frame over the MOT15 detections."""
    sys.path.insert(0, str(path))
    import matplotlib

    matplotlib.use("Agg")
    use, matplotlib.use = matplotlib.use, lambda *a, **k: None  # sort.py asks for TkAgg
    try:
        import sort as peer
    finally:
        matplotlib.use = use

    seqs = _mot_detections()
    n = sum(len(s) for s in seqs)

    def block() -> float:
        t0 = time.perf_counter()
        for frames in seqs:
            peer.KalmanBoxTracker.count = 0
            t = peer.Sort(max_age=1, min_hits=3, iou_threshold=0.3)
            for b in frames:
                t.update(b if len(b) else np.empty((0, 5)))
        return (time.perf_counter() - t0) / n

    return block


def rldwa_sort() -> Callable[[], float]:
    """rldwa: seconds per frame of :class:`SortTracker` (frame mode) on the same detections."""
    from rldwa.perception.sort import SortTracker

    seqs = _mot_detections()
    n = sum(len(s) for s in seqs)

    def block() -> float:
        t0 = time.perf_counter()
        for frames in seqs:
            t = SortTracker(max_age=1, min_hits=3, iou_threshold=0.3)
            for b in frames:
                t.update(b)
        return (time.perf_counter() - t0) / n

    return block


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--irsim", action="store_true", help="time IR-SIM (needs `ir-sim`)")
    ap.add_argument("--pythonrobotics", type=Path, help="a PythonRobotics checkout")
    ap.add_argument("--sort", type=Path, help="an abewley/sort checkout")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    pairs: list[tuple[str, Callable[[], float], Callable[[], float] | None, float, str]] = [
        ("world step (360-beam LiDAR)", rldwa_world_step(),
         irsim_step() if args.irsim else None, 1.0, "steps/s"),
        ("DWA cycle", rldwa_dwa(),
         pythonrobotics_dwa(args.pythonrobotics) if args.pythonrobotics else None, 1e3, "ms"),
        ("SORT on MOT15", rldwa_sort(), original_sort(args.sort) if args.sort else None,
         1.0, "frames/s"),
    ]
    out = {}
    for name, ours, peer, scale, unit in pairs:
        a, b = [], []
        for _ in range(args.rounds):
            a.append(ours())
            if peer is not None:
                b.append(peer())
        mine = statistics.median(a)
        theirs = statistics.median(b) if b else None
        def show(sec: float, unit: str = unit, scale: float = scale) -> float:
            return sec * scale if unit == "ms" else 1.0 / sec

        ratio = (theirs / mine) if theirs else None
        out[name] = {"rldwa": show(mine), "peer": show(theirs) if theirs else None,
                     "unit": unit, "speedup": ratio}
        peer_s = f"{show(theirs):12.4g}" if theirs else "           -"
        ratio_s = f"{ratio:8.1f}x" if ratio else "        -"
        print(f"{name:30s} {show(mine):12.4g} {peer_s} {ratio_s}  ({unit})")
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
