"""The others' walking model alone, over random apartments: overlaps, arrivals, delays.

No robot and no follower: the followed person walks its scripted route and the apartment's
other walkers walk theirs with ``--model`` (``person.others_behaviour``). Per apartment with
others it records whether two others' bodies ever overlapped (centres closer than two radii),
whether an other and the person did, each other's arrival time against its scripted walk time,
and the wall clearance (a body closer than its radius to a wall is reported)::

    python benchmarks/others_check.py --seeds 0 192 --model avoiding
    python benchmarks/others_check.py --seeds 0 192 --model scripted

Prints one summary line; ``--json FILE`` writes the per-apartment records.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

from rldwa.config import PersonConfig
from rldwa.sim.pedestrians import make_walker
from rldwa.sim.people import People, walk_alone
from rldwa.world.registry import load_scenario

DT = 0.05
ROBOT_RADIUS = 0.2


def check(seed: int, model: str) -> dict[str, object] | None:
    """One apartment's record, or None when it has no others."""
    sc = load_scenario("random", seed=seed)
    if not sc.others:
        return None
    r = PersonConfig().radius
    people = People(make_walker(sc.person, r, "scripted", sc.grid),
                    [make_walker(o, r, model, sc.grid) for o in sc.others], ROBOT_RADIUS)
    people.reset(np.random.default_rng(seed))
    n = len(people.walkers)
    walk = walk_alone(people, sc.grid, sc.duration, DT)
    closest, wall, arrived = walk.closest, walk.wall_clearance, walk.arrived
    return {
        "seed": seed,
        "others": n - 1,
        "closest_others_m": float(closest[1:, 1:].min()) if n > 2 else None,
        "closest_to_person_m": float(closest[0, 1:].min()),
        "least_wall_clearance_m": wall,
        "delay_s": [None if math.isnan(a) else a - o.walk_time
                    for a, o in zip(arrived[1:], sc.others, strict=True)],
        "duration_s": sc.duration,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs=2, default=(0, 64), metavar=("FIRST", "END"))
    ap.add_argument("--model", choices=("avoiding", "scripted", "yielding"), default="avoiding")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    t0 = time.process_time()
    rows = [r for s in range(*args.seeds) if (r := check(s, args.model)) is not None]
    cpu = time.process_time() - t0
    body = 2 * PersonConfig().radius
    ov = [r["seed"] for r in rows if r["closest_others_m"] is not None
          and r["closest_others_m"] < body - 1e-6]
    tov = [r["seed"] for r in rows if r["closest_to_person_m"] < body - 1e-6]
    wall = [r["seed"] for r in rows if r["least_wall_clearance_m"] < PersonConfig().radius - 1e-6]
    delays = [d for r in rows for d in r["delay_s"] if d is not None]
    never = [r["seed"] for r in rows for d in r["delay_s"] if d is None]
    deep = sorted((round(min(r["closest_to_person_m"], r["closest_others_m"] or math.inf), 3),
                   r["seed"]) for r in rows if r["seed"] in ov + tov)
    print(f"{args.model}, seeds {args.seeds[0]}-{args.seeds[1] - 1}: {len(rows)} apartments "
          f"with others ({sum(r['others'] for r in rows)} others); others overlapping each "
          f"other: {len(ov)}; an other overlapping the person: {len(tov)}; closest (m, seed): "
          f"{deep[:8]}; walls touched: {len(wall)}; others not arrived: {len(never)} {never}; "
          f"arrival delay vs the script: median {np.median(delays):.2f} s, p90 "
          f"{np.percentile(delays, 90):.2f} s, max {max(delays):.2f} s; {cpu:.0f} s CPU")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
