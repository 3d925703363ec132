#!/usr/bin/env python
"""The arms of a study against its baseline, with rliable: per arm and metric the number of seeds, the
mean and the interquartile mean (IQM) with stratified-bootstrap 95 % intervals, the range over seeds,
the delta of means, the paired delta over the seeds both ran (the seed's luck held fixed) and the
probability that the baseline (the arm ``recipe``) beats the arm. After

    python benchmarks/reproduce.py --plan zoo_configs/leave_one_out.yml --budget screen --methods ctde --runs-dir logs/leave_one_out

run

    python benchmarks/compare_arms.py --runs-dir logs/leave_one_out --out logs/leave_one_out/comparison

to write comparison.md, comparison.json and intervals.png there, and print the arms whose mean
interval of ē_x (ode, ψ0 = 30°) or of ē_b1 (PyBullet, ψ0 = 150°) overlaps the recipe's, with the
command that trains their next seeds. ``--runs-json`` reads published runs.json files instead (or
as well); a record without an arm counts under its recipe's name (``--baseline recommended`` for
docs/results/recommended/runs.json). Metrics are lower-is-better: ē_x (cm) and ē_b1 (deg) of the
protocol's rows, and crashes summed over every condition of a run. An arm with fewer than 2 seeds
in a metric is listed with its n and point estimates but no interval (a bootstrap of one run is that
run), and has no overlap verdict. The bootstrap is seeded (``--seed``), so the outputs reproduce.
The study's published comparison and the ablation summary's leave-one-out rows:

    python benchmarks/compare_arms.py --runs-dir docs/results/leave_one_out/arms --out docs/results/leave_one_out \\
        --ablation docs/results/ablation.md

Needs the stats extra: pip install -e ".[stats]".
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # rliable's plot draws through pyplot

from sb3_quadmarl.experiments.compare import (MAIN, MIN_RUNS, CompareError, compare_arms, interval_figure, markdown, read_runs_dir, read_runs_json,
                                              replace_block, summary_markdown)
from sb3_quadmarl.experiments.plan import load_plan
from sb3_quadmarl.zoo import CONFIG_DIR, ConfigError

PLAN = CONFIG_DIR / "leave_one_out.yml"
PUBLISHED = Path(__file__).resolve().parents[1] / "docs" / "results"  # result.json copies, not a folder to train in
TRAIN_RUNS = "logs/leave_one_out"  # where the printed command trains when the results read are the published ones


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """The command line (``argv``; None: ``sys.argv``)."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs-dir", type=Path, default=None, help="runs folder of reproduce.py: <runs-dir>/<arm>/<method>_seed<k>/result.json")
    p.add_argument("--runs-json", type=Path, nargs="+", default=None, help="published runs.json file(s) (lists of result records)")
    p.add_argument("--method", default="ctde", help="the method whose runs are compared")
    p.add_argument("--model", default="final", choices=("final", "best", "best_protocol"), help="which model's protocol")
    p.add_argument("--baseline", default="recipe", help="the arm every other is compared with")
    p.add_argument("--plan", type=Path, default=PLAN, help="plan file: the arms' descriptions and order, and the printed command's --plan")
    p.add_argument("--budget", default="screen", help="the plan's budget, for the printed command")
    p.add_argument("--reps", type=int, default=2000, help="bootstrap replications (about 3 s per arm and metric at 2000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the bootstraps")
    p.add_argument("--next-seeds", type=int, nargs="+", default=[103, 104], help="the seeds the printed command trains")
    p.add_argument("--out", type=Path, default=None, help="output folder (default <runs-dir>/comparison)")
    p.add_argument("--ablation", type=Path, default=None,
                   help="a markdown file whose leave-one-out block (between its two marker lines) gets the summary table")
    return p.parse_args(argv)


def next_command(args: argparse.Namespace, arms: list[str]) -> str:
    """The reproduce.py command that trains the next seeds of ``arms`` and of the baseline (every
    comparison is against it) into the same runs folder."""
    arms = [args.baseline, *[a for a in arms if a != args.baseline]]
    plan = args.plan.resolve()
    plan = plan.relative_to(Path.cwd()) if plan.is_relative_to(Path.cwd()) else plan  # zoo_configs/... from the checkout
    words = ["python", "benchmarks/reproduce.py", "--plan", str(plan), "--budget", args.budget, "--methods", args.method,
             "--seeds", *map(str, args.next_seeds), "--arms", *arms]
    if args.runs_dir is None:
        return shlex.join(words)
    if not args.runs_dir.resolve().is_relative_to(PUBLISHED):
        return shlex.join(words + ["--runs-dir", str(args.runs_dir)])
    # the published copies: train in a runs folder that starts from them (their runs are skipped, not retrained)
    copy = f"mkdir -p {TRAIN_RUNS} && cp -r {shlex.quote(str(args.runs_dir))}/. {TRAIN_RUNS}/"
    return f"{copy} && {shlex.join(words + ['--runs-dir', TRAIN_RUNS])}"


def main(argv: list[str] | None = None) -> int:
    """Compare, write the outputs and print them; 2 with a one-line error where an input cannot be used."""
    args = parse_args(argv)
    try:
        if args.runs_dir is None and args.runs_json is None:
            raise CompareError("give --runs-dir or --runs-json")
        out = args.out or (args.runs_dir / "comparison" if args.runs_dir else None)
        if out is None:
            raise CompareError("give --out with --runs-json alone")
        results = read_runs_dir(args.runs_dir, args.method) if args.runs_dir else []
        for path in args.runs_json or []:
            results += read_runs_json(path, args.method)
        arms = load_plan(args.budget, args.plan, [args.method]).arms
        comparison = compare_arms(results, args.baseline, args.model, args.reps, args.seed, {a.name: a.description for a in arms})
        comparison["command"] = next_command(args, comparison["more_seeds"]) if comparison["more_seeds"] else None
        ablation = replace_block(args.ablation.read_text(), summary_markdown(comparison)) if args.ablation else None
        out.mkdir(parents=True, exist_ok=True)
        if ablation is not None:
            args.ablation.write_text(ablation)
        (out / "comparison.md").write_text(markdown(comparison))
        (out / "comparison.json").write_text(json.dumps(comparison, indent=1))
        figure = interval_figure(comparison, out / "intervals.png")
    except (CompareError, ConfigError, ImportError, OSError) as exc:
        print(f"compare_arms.py: error: {exc}", file=sys.stderr)
        return 2
    print(markdown(comparison))
    for name in ("comparison.md", "comparison.json"):
        print(f"wrote {out / name}")
    if args.ablation:
        print(f"wrote the leave-one-out block of {args.ablation}")
    print(f"wrote {figure}" if figure else f"no intervals.png: no arm has {MIN_RUNS} runs or more in {', '.join(MAIN)}")
    print(f"overlapping {args.baseline!r} ({', '.join(MAIN)}): {', '.join(comparison['more_seeds']) or 'none'}")
    if comparison["command"]:
        print(comparison["command"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
