"""Every scenario file x seeds under ``real`` for one yaw policy: which runs fail the issue-10
acceptance (a wall collision, a person contact, or ending >= 1.5 m from the person).

The same runs as ``tests/eval/test_home_scenarios.py::test_every_scenario_file[omni-rl]``, but
all of them, one line each, with the policy as an argument (to triage a candidate)::

    python benchmarks/scenario_files_check.py [--policy P.npz] [--seeds 7]
"""

from __future__ import annotations

import argparse

from rldwa.config import load_config
from rldwa.eval.runner import run_episode
from rldwa.world.registry import list_scenarios, load_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--policy", help="yaw policy .npz (default: the shipped one)")
    ap.add_argument("--seeds", type=int, default=7)
    args = ap.parse_args()
    real = load_config({}, profile="real")
    bad = 0
    for name in list_scenarios():
        for seed in range(args.seeds):
            m = run_episode(load_scenario(name), "omni-rl", seed, real, policy=args.policy).metrics
            ok = (m.wall_collisions == 0 and m.person_contacts == 0
                  and m.final_person_distance_m < 1.5)
            bad += not ok
            print(f"{name} {seed} {'OK' if ok else 'FAIL'} wall {m.wall_collisions:g} contacts "
                  f"{m.person_contacts:g} mae {m.dtheta_mae_deg:.2f} deg final distance "
                  f"{m.final_person_distance_m:.2f} m", flush=True)
    print(f"failures {bad}")


if __name__ == "__main__":
    main()
