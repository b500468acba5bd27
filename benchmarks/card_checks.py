"""The policy card's three checks for any policy file, beside each other (one line per policy).

Ground truth (:func:`rldwa.rl.validation.evaluate_policy_card`) and the perceived checks under
``real`` (:func:`rldwa.rl.validation.evaluate_policy_latency`: the profile's capture placement
and ``latest``@0.2 s), four paper scenarios, seed 0, the policy as its card says it runs
(``inference.mirror``); mean |dtheta| deg and mean |d omega| rad/s per step::

    python benchmarks/card_checks.py A.npz [B.npz ...] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from rldwa.config import load_config
from rldwa.control.policy import NumpyPolicy
from rldwa.rl.validation import evaluate_policy_card, evaluate_policy_latency


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("policies", type=Path, nargs="+")
    ap.add_argument("--json", type=Path, help="write the summaries here")
    args = ap.parse_args()
    cfg = load_config({}, profile="real")
    out = {}
    for f in args.policies:
        pol = NumpyPolicy.load(f)
        gt = evaluate_policy_card(pol)["summary"]["sac"]
        per = evaluate_policy_latency(pol, cfg)["checks"]
        cap, lat = per["profile"]["summary"]["sac"], per["latest@0.2s"]["summary"]["sac"]
        out[str(f)] = {"ground_truth": gt, "real": cap, "latest@0.2s": lat}
        print(f"{f}: ground truth {gt['dtheta_mae_deg']:.2f} deg ({gt['domega_abs_mean']:.4f})"
              f"  real {cap['dtheta_mae_deg']:.2f} ({cap['domega_abs_mean']:.4f})"
              f"  latest@0.2s {lat['dtheta_mae_deg']:.2f} ({lat['domega_abs_mean']:.4f})",
              flush=True)
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
