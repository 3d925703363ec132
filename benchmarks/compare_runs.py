#!/usr/bin/env python
"""Runs of benchmarks/reproduce.py side by side, step for step, finished or not.

For each run folder it prints the eval return (noiseless episodes, ``evaluations.npz``) and the
short protocol that training logs to TensorBoard (``eval/ex_cm_30deg``, ``eval/eb1_deg_30deg``,
``eval/crashes_30deg`` and the 150 deg start's ``eval/eb1_deg_150deg``; ProtocolEvalCallback, every
50k steps in the paper's zoo configs, 10k in the recommended recipe's) at the steps
where both exist, and the full protocol of ``result.json`` where the run is done. Eval returns
of runs trained on different rewards are not comparable; the protocol's errors are.

    python benchmarks/compare_runs.py logs/reproduce/quick/ctde_seed0 logs/reproduce/recommended/ctde_seed0 \
        --json compare.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from sb3_quadmarl.experiments.runs import eval_curve

TAGS = {"ex_cm": "eval/ex_cm_30deg", "eb1_deg": "eval/eb1_deg_30deg", "crashes": "eval/crashes_30deg",
        "eb1_deg_150": "eval/eb1_deg_150deg"}


def protocol_curve(run_dir: Path) -> dict[int, dict[str, float]]:
    """{step: {ex_cm, eb1_deg, crashes}} from every TensorBoard file of the run (resumed runs
    write several)."""
    curve: dict[int, dict[str, float]] = {}
    for events in sorted(run_dir.glob("tb/**/events.out.tfevents.*")):
        acc = EventAccumulator(str(events), size_guidance={"scalars": 0})
        acc.Reload()
        for key, tag in TAGS.items():
            if tag in acc.Tags()["scalars"]:
                for e in acc.Scalars(tag):
                    curve.setdefault(int(e.step), {})[key] = float(e.value)
    return dict(sorted(curve.items()))


def summary(run_dir: Path) -> dict:
    curve = eval_curve(run_dir)
    if curve is None:
        raise SystemExit(f"compare_runs.py: error: {run_dir} has no evaluations.npz yet")
    returns = dict(zip(curve["timesteps"], curve["mean_return"]))
    rows = [{"step": step, "eval_return": returns.get(step), **p} for step, p in protocol_curve(run_dir).items()]
    out = {"run": str(run_dir), "curve": rows, "best_eval_return": max(returns.values()), "last_step": max(returns)}
    result = run_dir / "result.json"
    if result.exists():
        out["protocol"] = json.loads(result.read_text())["protocol"]
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dirs", nargs="+", type=Path)
    p.add_argument("--json", type=Path, default=None, help="write the rows here")
    args = p.parse_args()
    rows = [summary(d) for d in args.run_dirs]
    for r in rows:
        print(f"{r['run']}  (eval return: best {r['best_eval_return']:.0f}, last step {r['last_step']})")
        for c in r["curve"]:
            ret = "" if c["eval_return"] is None else f"{c['eval_return']:6.0f}"
            print(f"  {c['step']:>7d}  return {ret:>6s}  30 deg: e_x {c.get('ex_cm', np.nan):5.1f} cm  e_b1 {c.get('eb1_deg', np.nan):5.1f} deg  crashes {c.get('crashes', np.nan):.0f}"
                  f"  150 deg: e_b1 {c.get('eb1_deg_150', np.nan):5.1f} deg")
        for which, by_physics in r.get("protocol", {}).items():
            for physics, cells in by_physics.items():
                print(f"  {which:5s} {physics:8s} " + "  ".join(f"{c['yaw0_deg']:.0f} deg: {c['ex_cm']:.1f} cm / {c['eb1_deg']:.1f} deg / {c['crashes']} crashed" for c in cells))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
