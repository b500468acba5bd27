"""Would a feed-forward term let a smooth law reach the tuned gain's MAE? Fixed laws, no training.

On the yaw task of ``heading_checks.py`` (four paper scenarios, seed 0, perceived estimate
under ``real``), each gain ``K`` as the heuristic ``omega = clip(K dtheta)`` and with the two
terms the ``latency`` / ``latency_rate`` observations carry:

- ``p+ff:K``: ``omega = clip(K dtheta + los_rate)`` (the line-of-sight rate of the estimate,
  rad/s: turning at it keeps the bearing constant, so the feedback only corrects the error);
- ``pc+ff:K``: ``omega = clip(K (dtheta - placement_yaw) + los_rate)`` (the bearing corrected by
  the rotation the placement missed: 0 with ``capture``).

Printed per condition: mean |dtheta| (deg, ground truth), mean |d omega| (rad/s per step) and
the training reward per step::

    python benchmarks/feedforward_laws.py [--gains 2 4 6 10 20] [--conditions capture latest@0.25s]
"""

from __future__ import annotations

import argparse

from heading_checks import CONDITIONS

from rldwa.config import RobotConfig, load_config
from rldwa.control.heading import HeadingInput, ProportionalHeading
from rldwa.eval.sweep import set_key
from rldwa.rl.evaluate_heading import evaluate_heading


class FeedForwardHeading(ProportionalHeading):
    """``omega = clip(K (dtheta - c * placement_yaw) + los_rate)``, rad/s (``c`` 0 or 1)."""

    def __init__(self, gain: float, correct_placement: bool) -> None:
        super().__init__(gain=gain)
        self.correct = bool(correct_placement)

    def __call__(self, inp: HeadingInput) -> float:
        err = float(inp.dtheta) - (float(inp.placement_yaw) if self.correct else 0.0)
        m = RobotConfig().max_omega
        omega = min(m, max(-m, self.gain * err + float(inp.los_rate)))
        self.last_omega = omega
        return omega


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--gains", type=float, nargs="+", default=[2.0, 4.0, 6.0, 10.0, 20.0])
    ap.add_argument("--conditions", nargs="+", choices=tuple(CONDITIONS),
                    default=["capture", "latest@0.25s"])
    args = ap.parse_args()
    ctrls = {}
    for k in args.gains:
        ctrls[f"p:{k:g}"] = ProportionalHeading(gain=k)
        ctrls[f"p+ff:{k:g}"] = FeedForwardHeading(k, False)
        ctrls[f"pc+ff:{k:g}"] = FeedForwardHeading(k, True)
    for cond in args.conditions:
        cfg = load_config({}, profile="real")
        for key, value in CONDITIONS[cond].items():
            cfg = set_key(cfg, key, value)
        summary = evaluate_heading(ctrls, config=cfg, perceive=True)["summary"]
        print(cond)
        for name, row in summary.items():
            per = " / ".join(f"{v['dtheta_mae_deg']:.2f}" for v in row["per_scenario"].values())
            print(f"  {name:<10s} MAE {row['dtheta_mae_deg']:5.2f} deg ({per})  |d omega| "
                  f"{row['domega_abs_mean']:.4f}  reward {row['reward_mean']:.4f}", flush=True)


if __name__ == "__main__":
    main()
