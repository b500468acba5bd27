"""The yaw task's closed-loop checks for a policy beside proportional gains (issue 9).

The shipped policy as it runs (mirror-symmetric inference), its raw actor, and the heuristic
``omega = clip(K dtheta, 1.5)`` for several gains ``K``, on the yaw task of the policy card's
perceived check (:func:`rldwa.rl.validation.evaluate_policy_latency`: the four paper
scenarios, seed 0, the person estimate as the robot makes it under ``real``), once with the
profile's capture-stamp placement and once with the latest pose at 0.2 s. Each controller is
ranked by the training reward per step (``r_yaw + r_smooth``: the paper's objective), with its
mean |dtheta| (deg, ground truth) and mean |d omega| (rad/s per step)::

    python benchmarks/heading_checks.py [--policy P.npz] [--gains 1.3 4 10 20] [--json out.json]
        [--conditions capture latest@0.2s latest@0s latest@0.25s] [--no-raw]
        [--feedforward K]

``--feedforward K`` adds each gain with the line-of-sight rate fed forward (``p:G+ff``,
``omega = clip(G dtheta + K ff_rate)``, :func:`rldwa.control.target.feedforward_rate`). A
policy whose card has ``inference.feedforward`` applies its own.

With both ``latest@0s`` and ``latest@0.25s`` it also prints each controller's mean |d omega|
at 0.25 s over its value at 0 (the issue's smoothness limit is 2x).
"""

from __future__ import annotations

import argparse
import json

from rldwa.config import load_config
from rldwa.control.heading import ProportionalHeading, SacHeading
from rldwa.control.policy import NumpyPolicy, default_policy_path
from rldwa.eval.sweep import set_key
from rldwa.rl.evaluate_heading import evaluate_heading

CONDITIONS = {"capture": {}, "latest@0.2s": {"perception.sync": "latest",
                                             "perception.latency_s": 0.2},
              "latest@0s": {"perception.sync": "latest", "perception.latency_s": 0.0},
              "latest@0.25s": {"perception.sync": "latest", "perception.latency_s": 0.25}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--policy", default=str(default_policy_path()))
    ap.add_argument("--gains", type=float, nargs="+", default=[1.3, 4.0, 10.0, 20.0])
    ap.add_argument("--json", help="write the summaries here")
    ap.add_argument("--conditions", nargs="+", choices=tuple(CONDITIONS),
                    default=["capture", "latest@0.2s"])
    ap.add_argument("--no-raw", action="store_true", help="skip the raw actor")
    ap.add_argument("--feedforward", type=float, default=0.0,
                    help="also run each gain with this feedforward gain (p:G+ff)")
    args = ap.parse_args()
    pol = NumpyPolicy.load(args.policy)
    ctrls = {"sac mirrored": SacHeading(pol, mirror=True)}
    if not args.no_raw:
        ctrls["sac raw"] = SacHeading(pol, mirror=False)
    ctrls.update({f"p:{k:g}": ProportionalHeading(gain=k) for k in args.gains})
    if args.feedforward:
        ctrls.update({f"p:{k:g}+ff": ProportionalHeading(gain=k, feedforward=args.feedforward)
                      for k in args.gains})
    out = {}
    for cond in args.conditions:
        changes = CONDITIONS[cond]
        cfg = load_config({}, profile="real")
        for key, value in changes.items():
            cfg = set_key(cfg, key, value)
        summary = evaluate_heading(ctrls, config=cfg, perceive=True)["summary"]
        out[cond] = summary
        print(cond)
        for name, row in sorted(summary.items(), key=lambda kv: -kv[1]["reward_mean"]):
            per = " / ".join(f"{v['dtheta_mae_deg']:.2f}" for v in row["per_scenario"].values())
            print(f"  {name:<13s} reward {row['reward_mean']:.4f}  MAE {row['dtheta_mae_deg']:.2f}"
                  f" deg ({per})  |d omega| {row['domega_abs_mean']:.4f}", flush=True)
    if "latest@0s" in out and "latest@0.25s" in out:
        print("mean |d omega| at latest@0.25s / latest@0s")
        for name in ctrls:
            a, b = (out[c][name]["domega_abs_mean"] for c in ("latest@0s", "latest@0.25s"))
            print(f"  {name:<13s} {b:.4f} / {a:.4f} = {b / a:.2f}x" if a > 0 else
                  f"  {name:<13s} {b:.4f} / 0")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
