#!/usr/bin/env python
"""Reproduce Yu & Lee: train SARL, DTDE and CTDE over seeds, evaluate, publish the table and figures.

    python benchmarks/reproduce.py --budget quick                 # 3 seeds x 300k steps, local pool
    python benchmarks/reproduce.py --budget quick --hours 2.5     # checkpoint and stop after 2.5 h
    python benchmarks/reproduce.py --budget paper --jobs 5 --threads 4
    python benchmarks/reproduce.py --budget quick --list          # the runs, by index, and their state
    python benchmarks/reproduce.py --budget quick --run-index 4   # one run (a cluster array task)
    python benchmarks/reproduce.py --budget quick --report        # outputs from the runs done so far

Resumable: every run checkpoints (model + replay buffer) every `checkpoint_freq` steps and writes
`result.json` when evaluated; re-running skips finished runs and resumes the others. Runs go to
`--runs-dir` (default logs/reproduce/<budget>), outputs to `--out` (default docs/results for
quick, docs/results/<budget> otherwise; <runs-dir>/results when the plan is changed on the
command line, so a variant never replaces the published outputs). The plan (methods, budgets, evaluation) is
zoo_configs/reproduce.yml; each method's hyperparameters are its zoo config.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from rl_zoo3.utils import StoreDict

from sb3_quadmarl import zoo
from sb3_quadmarl.experiments.plan import PLAN_FILE, Plan, RunSpec, load_plan
from sb3_quadmarl.experiments.runs import RESTORED, RESULT, eval_curve, run_hyperparams, run_job
from sb3_quadmarl.resume import checkpoint_info
from sb3_quadmarl.zoo import ConfigError

zoo.register()  # the runs go through rl_zoo3's experiment manager, with our algorithms and hooks


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--budget", default="quick", help="a budget of the plan file (quick, paper)")
    p.add_argument("--plan", type=Path, default=PLAN_FILE, help="plan file")
    p.add_argument("--methods", nargs="+", default=None, help="subset of methods (sarl dtde ctde)")
    p.add_argument("--seeds", nargs="+", type=int, default=None, help="override the budget's seeds")
    p.add_argument("--arms", nargs="+", default=None, help="subset of the plan's arms (a plan file with an arms: section)")
    p.add_argument("--steps", type=int, default=None, help="override the budget's steps per run")
    p.add_argument("-params", "--hyperparams", nargs="+", action=StoreDict, default=None, help="hyperparameter overrides, key:value")
    p.add_argument("--eval", nargs="+", action=StoreDict, default=None, help="evaluation overrides, key:value")
    p.add_argument("--runs-dir", type=Path, default=None)
    p.add_argument("--out", type=Path, default=None)
    p.add_argument("--jobs", type=int, default=2, help="runs trained at once (local process pool)")
    p.add_argument("--threads", type=int, default=1, help="torch threads per run")
    p.add_argument("--hours", type=float, default=None, help="checkpoint and stop every run after this long")
    p.add_argument("--run-index", type=int, default=None, help="do only this run (e.g. $SLURM_ARRAY_TASK_ID); no report")
    p.add_argument("--list", action="store_true", help="list the runs and their state, then exit")
    p.add_argument("--report", action="store_true", help="write the outputs from the finished runs (no training)")
    return p.parse_args(argv)


def default_runs_dir(budget: str) -> Path:
    return Path("logs/reproduce") / budget


def output_dirs(args: argparse.Namespace) -> tuple[Path, Path]:
    """(runs folder, outputs folder) that the arguments select."""
    root = args.runs_dir or default_runs_dir(args.budget)
    return root, args.out or default_out(args, root)


def default_out(args: argparse.Namespace, root: Path) -> Path:
    """docs/results[/<budget>] for a budget run as the plan file has it; a plan changed on the
    command line (methods, seeds, steps, overrides, another plan or runs folder) is a different
    experiment and writes next to its runs, so it never replaces the published outputs."""
    changed = any(v is not None for v in (args.methods, args.seeds, args.arms, args.steps, args.hyperparams, args.eval))
    if changed or Path(args.plan).resolve() != PLAN_FILE.resolve() or root.resolve() != default_runs_dir(args.budget).resolve():
        return root / "results"
    return Path("docs/results") if args.budget == "quick" else Path("docs/results") / args.budget


def state_of(run_dir: Path) -> str:
    """done / checkpoint at N steps / not started, with the latest eval return."""
    if (run_dir / RESULT).exists():
        state = "done"
    elif (info := checkpoint_info(run_dir)) is not None:
        state = f"checkpoint at {info['num_timesteps']} steps"
    else:
        state = "not started"
    curve = eval_curve(run_dir)
    if curve is not None:
        state += f" (eval return {curve['mean_return'][-1]:.0f} at {curve['timesteps'][-1]} steps)"
    return state


def unwritable(folder: Path) -> str | None:
    """Why ``folder`` cannot take outputs (None if it can): it is a file, or it or its first
    existing parent is not writable."""
    if folder.exists() and not folder.is_dir():
        return "is a file, not a folder"
    parent = folder
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        return f"cannot be created: {parent} is a file"
    return None if os.access(parent, os.W_OK) else f"{parent} is not writable"


def restore_published(runs: list[RunSpec], root: Path, out: Path) -> list[str]:
    """Runs missing from ``root`` whose results are published in ``out`` (``runs.json``, per arm in
    ``out/<arm>/``): write their ``result.json`` (and the eval curve as ``evaluations.npz``), so a
    fresh checkout goes on from the committed results instead of training them again. A result
    counts only if its method, arm, seed, steps and overrides are the run's; returns their names."""
    restored = []
    for spec in runs:
        run_dir = root / spec.name
        published = out / (spec.arm or "") / "runs.json"
        if (run_dir / RESULT).exists() or not published.exists():
            continue
        key = (spec.method.name, spec.arm, spec.seed, spec.n_timesteps, json.loads(json.dumps(spec.hyperparams)))  # as JSON has it
        match = [r for r in json.loads(published.read_text())
                 if (r["method"], r.get("arm"), r["seed"], r["train_steps"], r["hyperparams"]) == key]
        if not match:
            continue
        run_dir.mkdir(parents=True, exist_ok=True)
        curve = match[0].get("eval_curve")
        if curve and not (run_dir / "evaluations.npz").exists():  # per-eval means: what the learning curves draw
            np.savez(run_dir / "evaluations.npz", timesteps=np.array(curve["timesteps"]),
                     results=np.array(curve["mean_return"])[:, None], ep_lengths=np.zeros((len(curve["timesteps"]), 1)))
        (run_dir / RESULT).write_text(json.dumps({**match[0], RESTORED: str(published)}, indent=1))
        restored.append(spec.name)
    return restored


def _job(spec: RunSpec, root: Path, plan: Plan, deadline: float | None, threads: int) -> tuple[str, bool]:
    if deadline is not None and time.time() >= deadline:
        return spec.name, False
    return spec.name, run_job(spec, root, plan.evaluation, deadline, threads) is not None


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        plan = load_plan(args.budget, args.plan, args.methods, args.seeds, args.steps, args.hyperparams, args.eval, args.arms)
        for spec in {(spec.arm, spec.method.name): spec for spec in plan.runs}.values():  # each arm's and method's, before any training
            run_hyperparams(spec)
    except ConfigError as exc:
        print(f"reproduce.py: error: {exc}", file=sys.stderr)
        return 2
    root, out = output_dirs(args)
    for folder, what in ((root, "--runs-dir"), (out, "--out")):  # before hours of training, not after
        problem = unwritable(folder)
        if problem:
            print(f"reproduce.py: error: {what} {folder}: {problem}", file=sys.stderr)
            return 2
    restored = restore_published(plan.runs, root, out)
    if restored:
        print(f"{len(restored)} run(s) restored from the published results in {out}: {', '.join(restored)}")
    if args.list:
        for i, spec in enumerate(plan.runs):
            print(f"{i:3d}  {spec.name:30s} {spec.n_timesteps:>8d} steps  {state_of(root / spec.name)}")
        return 0
    deadline = None if args.hours is None else time.time() + 3600.0 * args.hours
    if args.run_index is not None:
        if not 0 <= args.run_index < len(plan.runs):
            print(f"reproduce.py: error: --run-index {args.run_index} out of range 0..{len(plan.runs) - 1}", file=sys.stderr)
            return 2
        _job(plan.runs[args.run_index], root, plan, deadline, args.threads)
        return 0
    if not args.report:
        todo = [s for s in plan.runs if not (root / s.name / RESULT).exists()]
        print(f"{len(plan.runs) - len(todo)} of {len(plan.runs)} runs done; training {len(todo)} with {args.jobs} job(s) x {args.threads} thread(s) -> {root}")
        if args.jobs <= 1:
            for spec in todo:
                print(*_job(spec, root, plan, deadline, args.threads), flush=True)
        elif todo:
            with ProcessPoolExecutor(args.jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
                futures = [pool.submit(_job, spec, root, plan, deadline, args.threads) for spec in todo]
                for f in futures:
                    print(*f.result(), flush=True)
    from sb3_quadmarl.experiments.report import write_outputs

    results = [json.loads((root / s.name / RESULT).read_text()) for s in plan.runs if (root / s.name / RESULT).exists()]
    if len(results) < len(plan.runs) and not args.report:
        print(f"{len(results)} of {len(plan.runs)} runs done: run again to resume (or --report for partial outputs)")
        return 0
    if not results:
        print("reproduce.py: error: no finished runs to report", file=sys.stderr)
        return 2
    for name, path in write_outputs(results, root, out, plan.evaluation).items():
        print(f"wrote {path}")
    for arm in plan.arms or [None]:
        print((out / (arm.name if arm else "") / "table.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
