"""Is the training's validation able to choose? Re-score a run's validated policies elsewhere.

Every validation of ``rldwa train`` keeps its policy (``OUT/checkpoints/validated/step_N.npz``)
and its score (``state.json`` ``val_history``, on the run's apartments, set A). This script
scores the same policies with the run's validation rule on a disjoint set of apartments (set B:
``validation_worlds`` drawn with another seed) and prints both scores per step, the rank
correlation between them, and which step each set would export::

    python benchmarks/validation_noise.py runs/p3 [--seed-b 1] [--json out.json]
        [--reference src/rldwa/policies/omni_yaw_sac.npz ...] [--steps 5000 30000]

``--reference``: other policies (e.g. the shipped one) scored on both sets, for scale;
``--steps``: only these validated steps.

The score is the preset's (``val_worlds``, ``val_steps``, ``val_conditions``, ``val_paired``,
``val_min_view``) under the ``real`` profile.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from rldwa.config import load_config
from rldwa.control.policy import NumpyPolicy
from rldwa.rl.checkpoint import read_state
from rldwa.rl.presets import preset_from_dict
from rldwa.rl.validation import validation_configs, validation_score, validation_worlds


def _ranks(x: list[float]) -> np.ndarray:
    return np.argsort(np.argsort(np.asarray(x)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path, help="the training's --out folder")
    ap.add_argument("--seed-b", type=int, default=1, help="seed of the apartments of set B")
    ap.add_argument("--json", type=Path, help="write the scores here")
    ap.add_argument("--reference", type=Path, nargs="*", default=[],
                    help="other policies to score on both sets")
    ap.add_argument("--steps", type=int, nargs="*", help="only these validated steps")
    args = ap.parse_args()
    state = read_state(args.out)
    p = preset_from_dict(state["preset"])
    hist = {int(s): float(v) for s, v in state["val_history"]}
    cfg = load_config({}, profile="real")

    class _Env:
        config, perceive = cfg, True

    configs = validation_configs(_Env(), True, p.val_conditions)
    t = time.perf_counter()
    worlds = validation_worlds(args.seed_b, p.val_worlds, p.val_min_view, p.val_steps)
    print(f"set B: {len(worlds)} apartments (seed {args.seed_b}) in "
          f"{time.perf_counter() - t:.1f} s", flush=True)
    refs = {}
    if args.reference:
        world_a = validation_worlds(int(state["seed"]), p.val_worlds, p.val_min_view,
                                    p.val_steps)
        for ref in args.reference:
            pol = NumpyPolicy.load(ref)
            sa, sb = (validation_score(pol, w, p.val_steps, None, configs, p.val_paired)
                      for w in (world_a, worlds))
            refs[str(ref)] = {"a": round(sa["score"], 5), "b": round(sb["score"], 5),
                              "a_conditions": sa["conditions"],
                              "b_conditions": sb["conditions"]}
            print(f"  reference {ref}: A {sa['score']:.4f}  B {sb['score']:.4f}", flush=True)
    rows = []
    for step in sorted(hist):
        if args.steps and step not in args.steps:
            continue
        f = args.out / "checkpoints" / "validated" / f"step_{step:09d}.npz"
        if not f.is_file():
            continue
        t = time.perf_counter()
        res = validation_score(NumpyPolicy.load(f), worlds, p.val_steps, None, configs,
                               p.val_paired)
        rows.append({"step": step, "a": hist[step], "b": round(res["score"], 5),
                     "b_conditions": res["conditions"]})
        c = res["conditions"]
        print(f"  step {step:6d}  A {hist[step]:.4f}  B {res['score']:.4f}  "
              + "  ".join(f"[{k}] {v['dtheta_mae_deg']:.2f} deg {v['domega_abs_mean']:.4f}"
                          for k, v in c.items())
              + f"  ({time.perf_counter() - t:.1f} s)", flush=True)
    a, b = [r["a"] for r in rows], [r["b"] for r in rows]
    rho = float(np.corrcoef(_ranks(a), _ranks(b))[0, 1]) if len(rows) > 2 else float("nan")
    best_a, best_b = rows[int(np.argmax(a))]["step"], rows[int(np.argmax(b))]["step"]
    diff = np.asarray(a) - np.asarray(b)
    print(f"Spearman rank correlation A vs B: {rho:.3f} over {len(rows)} policies")
    print(f"A - B: mean {diff.mean():.4f}, sd {diff.std(ddof=1):.4f} (the set offset and its "
          "noise); spread of A over the policies: sd "
          f"{np.std(a, ddof=1):.4f}; of B: {np.std(b, ddof=1):.4f}")
    print(f"best on A: step {best_a}; best on B: step {best_b}")
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, "spearman": rho, "best_a": best_a,
                                         "best_b": best_b, "references": refs}, indent=1))


if __name__ == "__main__":
    main()
