"""Every scenario file x seeds under ``real`` for one yaw policy: which runs fail the issue-10
acceptance (a wall collision, a person contact, or ending >= 1.5 m from the person).

The same runs as ``tests/eval/test_home_scenarios.py::test_every_scenario_file[omni-rl]``, but
all of them, one line each, with the policy as an argument (to triage a candidate)::

    python benchmarks/scenario_files_check.py [--policy P.npz] [--seeds 7] [--first 0]
        [--scenarios h1-corridor-turn-back ...] [--jobs 2]

Lines come in the order of the runs whatever ``--jobs``; each run is seeded, so the result does
not depend on it.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

from rldwa.cli_args import check_policy_arg
from rldwa.config import load_config
from rldwa.eval.runner import run_episode
from rldwa.world.registry import list_scenarios, load_scenario


def _run(job: tuple[str, int, str | None]) -> tuple[bool, str]:
    name, seed, policy = job
    real = load_config({}, profile="real")
    m = run_episode(load_scenario(name), "omni-rl", seed, real, policy=policy).metrics
    ok = m.wall_collisions == 0 and m.person_contacts == 0 and m.final_person_distance_m < 1.5
    return ok, (f"{name} {seed} {'OK' if ok else 'FAIL'} wall {m.wall_collisions:g} contacts "
                f"{m.person_contacts:g} min distance {m.min_person_distance_m:.2f} m mae "
                f"{m.dtheta_mae_deg:.2f} deg final distance {m.final_person_distance_m:.2f} m")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--policy", help="yaw policy .npz (default: the shipped one)")
    ap.add_argument("--seeds", type=int, default=7, help="how many seeds (default 7)")
    ap.add_argument("--first", type=int, default=0, help="first seed (default 0)")
    ap.add_argument("--scenarios", nargs="+", help="scenario names (default: every file)")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    args = ap.parse_args(argv)
    if args.seeds < 1 or args.first < 0 or args.jobs < 1:
        ap.error("--seeds and --jobs must be >= 1 and --first >= 0")
    check_policy_arg(ap, args.policy)  # a bad file fails here, before any run
    known = list_scenarios()
    unknown = [n for n in args.scenarios or () if n not in known]
    if unknown:
        ap.error(f"--scenarios: unknown {', '.join(unknown)} (known: {', '.join(known)})")
    names = args.scenarios or known
    jobs = [(n, s, args.policy) for n in names
            for s in range(args.first, args.first + args.seeds)]
    bad = 0
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as pool:
            results = pool.map(_run, jobs)
            for ok, line in results:
                bad += not ok
                print(line, flush=True)
    else:
        for job in jobs:
            ok, line = _run(job)
            bad += not ok
            print(line, flush=True)
    print(f"failures {bad} of {len(jobs)}")


if __name__ == "__main__":
    main()
