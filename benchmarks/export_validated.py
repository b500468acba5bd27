"""Export one validated policy of a training run with a full card (a choice made after the run).

``rldwa train`` keeps every validated policy (``OUT/checkpoints/validated/step_N.npz``) and the
run's card (``OUT/omni_yaw_sac.json``: training settings, the validation record). This script
takes the policy of ``--step``, the run card's ``training``/``reward``/``description``, writes the
``selection`` the caller states (``--rule``, with the run's validation history and details), re-runs
the card's checks on it (:func:`rldwa.rl.validation.evaluate_policy_card`,
:func:`~rldwa.rl.validation.evaluate_policy_latency` under ``real``) and saves ``--to``::

    python benchmarks/export_validated.py runs/p3 --step 18000 --rule "..." \\
        --to src/rldwa/policies/omni_yaw_sac.npz [--made "command" ...] [--notes "..."]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from rldwa.config import load_config
from rldwa.control.policy import NumpyPolicy
from rldwa.rl.checkpoint import read_state
from rldwa.rl.validation import evaluate_policy_card, evaluate_policy_latency


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path, help="the training's --out folder")
    ap.add_argument("--step", type=int, required=True)
    ap.add_argument("--rule", required=True, help="how this step was chosen (for the card)")
    ap.add_argument("--to", type=Path, required=True, help="the .npz to write")
    ap.add_argument("--made", nargs="*", default=[], help="commands that made it (card)")
    ap.add_argument("--machine", default="", help="where it was trained (card made.machine)")
    ap.add_argument("--notes", default="", help="card notes")
    args = ap.parse_args()
    run_card = json.loads((args.out / "omni_yaw_sac.json").read_text())
    state = read_state(args.out)
    pol = NumpyPolicy.load(args.out / "checkpoints" / "validated" / f"step_{args.step:09d}.npz")
    hist = dict((int(s), v) for s, v in state["val_history"])
    card = {k: run_card[k] for k in ("name", "description", "obs", "inference", "reward",
                                     "training") if k in run_card}
    card["selection"] = {
        "rule": args.rule, "step": args.step, "reward": hist.get(args.step),
        "run_rule": run_card.get("selection", {}).get("rule"),
        "run_rule_step": run_card.get("selection", {}).get("step"),
        "history": state["val_history"], "detail": state.get("val_detail", []),
    }
    pol.card = {"obs": card["obs"], "inference": card["inference"]}
    card["evaluation"] = evaluate_policy_card(pol)
    card["evaluation"]["perceived"] = evaluate_policy_latency(pol, load_config({},
                                                                              profile="real"))
    if args.made:
        card["made"] = {"commands": args.made, "machine": args.machine,
                        "wall_time_s": run_card.get("training", {}).get("wall_time_s")}
    if args.notes:
        card["notes"] = args.notes
    out = pol.save(args.to, card)
    ev = card["evaluation"]
    checks = ev["perceived"]["checks"]
    print(f"wrote {out}: ground truth {ev['summary']['sac']['dtheta_mae_deg']:.2f} deg, "
          + ", ".join(f"{k} {v['summary']['sac']['dtheta_mae_deg']:.2f}"
                      for k, v in checks.items())
          + f"; beats proportional {ev['beats_proportional']} / "
          + " ".join(str(v["beats_proportional"]) for v in checks.values()))


if __name__ == "__main__":
    main()
