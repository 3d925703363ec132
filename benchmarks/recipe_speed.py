#!/usr/bin/env python
"""What a recipe's network and update choices cost: env steps/s while training, on one torch thread
(as the reproduction's runs train), of the shipped recipes and of variants of them, interleaved in
one process so the ratios are fair on a shared machine.

Each case is a shipped zoo config (zoo_configs/), built as train.py builds it (rl_zoo3's experiment
manager, seed 0), with a few hyperparameters laid over it; every case updates from env step 500 on,
so the time measured is training time, whatever the config's ``learning_starts``.

    python benchmarks/recipe_speed.py --out docs/benchmarks/recipe_speed.json

The paper's CTDE recipe (zoo_configs/matd3.yml: critics [512, 512], fp32, one update per env step)
is the first case; ``--cases`` times a subset, with its ratios to the first one named:

    python benchmarks/recipe_speed.py --cases "CTDE paper" "CTDE recommended"

``--profile`` instead profiles each case's training (cProfile over ``--steps`` env steps, then
torch's profiler over a tenth of them) and prints where the time goes, by function and by torch op:

    python benchmarks/recipe_speed.py --profile --cases "CTDE recommended" --steps 2000

``--against REV`` times the same cases on this tree and on git revision REV (a temporary worktree),
each measurement a fresh process, the two trees alternating ``--repeats`` times, and reports each
tree's median env steps per wall second and per second of the process's CPU time (with one torch
thread the CPU time is the work, whatever else the machine runs) and their ratio:

    python benchmarks/recipe_speed.py --against 824884c --cases "CTDE recommended" --steps 1000 --repeats 5
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import io
import json
import os
import platform
import pstats
import re
import shutil
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

import numpy as np
import torch as th

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "zoo_configs"
WARMUP = 500
# name -> (algorithm, env id, zoo config in zoo_configs/, hyperparameters laid over it); "critic_width"
# sets the width of both hidden layers in the config's critic_net_arch
CASES = {
    "CTDE paper": ("matd3", "QuadrotorMARL-v0", "matd3.yml", {}),
    "CTDE paper, bf16": ("matd3", "QuadrotorMARL-v0", "matd3.yml", {"mixed_precision": True}),
    "CTDE paper, critics 256": ("matd3", "QuadrotorMARL-v0", "matd3.yml", {"critic_width": 256}),
    "CTDE paper, critics 128": ("matd3", "QuadrotorMARL-v0", "matd3.yml", {"critic_width": 128}),
    "CTDE paper, update every 2nd step": ("matd3", "QuadrotorMARL-v0", "matd3.yml", {"train_freq": 2}),
    "CTDE recommended": ("matd3", "QuadrotorMARL-v0", "matd3_recommended.yml", {}),
    "CTDE recommended, bf16": ("matd3", "QuadrotorMARL-v0", "matd3_recommended.yml", {"mixed_precision": True}),
    "CTDE recommended, update every 2nd step": ("matd3", "QuadrotorMARL-v0", "matd3_recommended.yml", {"train_freq": 2}),
    "DTDE recommended": ("matd3", "QuadrotorMARL-v0", "matd3_recommended.yml", {"mode": "dtde"}),
    "SARL paper": ("caps_td3", "QuadrotorSARL-v0", "caps_td3.yml", {}),
    "SARL recommended": ("caps_td3", "QuadrotorSARL-v0", "caps_td3_recommended.yml", {}),
}


def hyperparams_of(case: str, configs: Path = CONFIGS) -> dict:
    """The hyperparameters laid over ``case``'s zoo config (in ``configs``): its own, and updates from
    env step :data:`WARMUP`."""
    algo, env_id, conf, extra = CASES[case]
    extra = dict(extra)
    width = extra.pop("critic_width", None)
    if width is not None:
        from sb3_quadmarl import zoo

        policy_kwargs = zoo.load_config(configs / conf, env_id).get("policy_kwargs", "")
        policy_kwargs, n = re.subn(r"critic_net_arch=\[\d+, \d+\]", f"critic_net_arch=[{width}, {width}]", policy_kwargs)
        if n != 1:
            raise ValueError(f"{case}: {conf} names no critic_net_arch=[w, w] in its policy_kwargs to widen")
        extra["policy_kwargs"] = policy_kwargs
    return {**extra, "learning_starts": WARMUP}


def make(case: str, folder: Path, configs: Path = CONFIGS):
    """``case``'s model as train.py would build it (the zoo's experiment manager, seed 0) from its config
    in ``configs``, its run files written under ``folder``; trained up to the first updates."""
    from rl_zoo3.exp_manager import ExperimentManager

    from sb3_quadmarl import zoo

    zoo.register()
    algo, env_id, conf, _ = CASES[case]
    hyperparams = hyperparams_of(case, configs)
    args = argparse.Namespace(algo=algo, env=env_id, seed=0, conf_file=str(configs / conf), hyperparams=hyperparams)
    exp = ExperimentManager(args, algo, env_id, str(folder), eval_freq=-1, hyperparams=hyperparams, seed=0, verbose=0,
                            config=str(configs / conf))
    with contextlib.redirect_stdout(io.StringIO()):  # the zoo prints the env options
        model, _ = exp.setup_experiment()
    return model.learn(WARMUP + 10)


def interleaved_speeds(models: dict, steps: int, repeats: int, cpu: dict | None = None) -> dict[str, list[float]]:
    """Env steps/s of each model's training in each of ``repeats`` rounds; a round trains every
    model ``steps`` steps in turn, so a change of the machine's load falls on all of them alike.
    ``cpu``, where given, receives the same rounds in env steps per second of process CPU time."""
    speed: dict[str, list[float]] = {name: [] for name in models}
    for _ in range(repeats):
        for name, model in models.items():
            t0, c0 = time.perf_counter(), time.process_time()
            model.learn(steps, reset_num_timesteps=False)
            speed[name].append(steps / (time.perf_counter() - t0))
            if cpu is not None:
                cpu.setdefault(name, []).append(steps / (time.process_time() - c0))
    return speed


def tree_speeds(root: Path, cases: list[str], steps: int, threads: int) -> dict[str, dict[str, float]]:
    """One measurement of ``cases`` on the tree at ``root``: a fresh interpreter running this script
    with ``root`` first on its path (its package and its zoo_configs/), each case timed once; per case
    its env steps per wall second and per CPU second."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep),
           "OMP_NUM_THREADS": str(threads)}
    command = [sys.executable, __file__, "--print-json", "--root", str(root), "--steps", str(steps), "--threads", str(threads),
               "--repeats", "1", "--cases", *cases]
    out = subprocess.run(command, capture_output=True, text=True, env=env, cwd=root)
    if out.returncode != 0:
        last = (out.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise SystemExit(f"recipe_speed.py: timing on {root} failed: {last}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def against(rev: str, cases: list[str], steps: int, repeats: int, threads: int) -> dict:
    """``cases`` timed on this tree and on git revision ``rev``, alternating fresh processes
    ``repeats`` times; per tree and case the medians, and the ratios this tree / ``rev``."""
    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--verify", "--short", f"{rev}^{{commit}}"], capture_output=True, text=True)
    if sha.returncode != 0:
        raise SystemExit(f"recipe_speed.py: --against {rev!r} names no commit of {ROOT}")
    here = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    dirty = bool(subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True).stdout.strip())
    trees = {"this tree": here + (" (with uncommitted changes)" if dirty else ""), rev: sha.stdout.strip()}
    tmp = Path(tempfile.mkdtemp(prefix="recipe_speed_"))
    other = tmp / "tree"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "--quiet", str(other), trees[rev]], check=True)
    runs: dict[str, dict[str, dict[str, list[float]]]] = {t: {c: {"wall": [], "cpu": []} for c in cases} for t in trees}
    try:
        for _ in range(repeats):
            for tree, root in (("this tree", ROOT), (rev, other)):
                for case, speed in tree_speeds(root, cases, steps, threads).items():
                    for clock in ("wall", "cpu"):
                        runs[tree][case][clock].append(speed[clock])
    finally:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(other)], capture_output=True)
        shutil.rmtree(tmp, ignore_errors=True)
    median = {t: {c: {k: float(np.median(v)) for k, v in clocks.items()} for c, clocks in per_case.items()} for t, per_case in runs.items()}
    ratio = {c: {k: median["this tree"][c][k] / median[rev][c][k] for k in ("wall", "cpu")} for c in cases}
    return {"trees": trees, "runs": runs, "median_env_steps_per_s": median, "ratio_this_to_rev": ratio}


def profile(model, steps: int, top: int = 25) -> dict:
    """Where ``steps`` env steps of ``model``'s training spend their time: cProfile's functions
    (own time) and torch's ops (self CPU time, over a tenth of the steps)."""
    profiler = cProfile.Profile()
    profiler.enable()
    model.learn(steps, reset_num_timesteps=False)
    profiler.disable()
    stats = pstats.Stats(profiler)
    total = stats.total_tt
    rows = sorted(stats.stats.items(), key=lambda kv: -kv[1][2])[:top]  # (file, line, name) -> (cc, nc, tt, ct, callers)
    functions = [{"function": f"{Path(f).name}:{line}({name})", "calls": nc, "own_s": tt, "own_share": tt / total, "cumulative_s": ct}
                 for (f, line, name), (cc, nc, tt, ct, _) in rows]
    with th.profiler.profile(activities=[th.profiler.ProfilerActivity.CPU]) as prof:
        model.learn(max(steps // 10, 1), reset_num_timesteps=False)
    events = sorted(prof.key_averages(), key=lambda e: -e.self_cpu_time_total)[:top]
    torch_total = sum(e.self_cpu_time_total for e in prof.key_averages())
    ops = [{"op": e.key, "calls": e.count, "self_ms": e.self_cpu_time_total / 1000, "self_share": e.self_cpu_time_total / torch_total}
           for e in events]
    return {"steps": steps, "total_s": total, "functions": functions, "torch_ops": ops}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=600, help="env steps per measurement")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved repeats; the median is reported")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (the reproduction's runs: 1)")
    parser.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES), metavar="CASE",
                        help=f"the cases to time (default: all); ratios are to the first one. Available: {list(CASES)}")
    parser.add_argument("--profile", action="store_true", help="profile each case's training instead of timing it")
    parser.add_argument("--against", metavar="REV", default=None,
                        help="time the cases on this tree and on git revision REV, alternating fresh processes (see above)")
    parser.add_argument("--out", type=Path, default=None, help="write the table (and the machine it ran on) here as JSON")
    parser.add_argument("--print-json", action="store_true",
                        help="print each case's env steps per wall and per CPU second as one JSON line (what --against reads)")
    parser.add_argument("--root", type=Path, default=ROOT, help="the tree whose zoo_configs/ the cases read (default: this script's)")
    args = parser.parse_args()
    for flag in ("steps", "repeats", "threads"):
        if getattr(args, flag) < 1:
            parser.error(f"--{flag} must be >= 1, got {getattr(args, flag)}")
    configs = args.root.resolve() / "zoo_configs"
    missing = sorted({CASES[name][2] for name in args.cases if not (configs / CASES[name][2]).exists()})
    if missing:
        parser.error(f"{configs} has no {', '.join(missing)}")
    if args.against and (args.profile or args.print_json):
        parser.error("--against times whole trees; it does not go with --profile or --print-json")
    th.set_num_threads(args.threads)
    meta = {"date": date.today().isoformat(), "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
            "torch": th.__version__, "torch_threads": th.get_num_threads(), "first_case": args.cases[0]}
    if args.profile:
        with tempfile.TemporaryDirectory() as tmp:
            profiles = {}
            for i, name in enumerate(args.cases):
                model = make(name, Path(tmp) / str(i), configs)
                profiles[name] = profile(model, args.steps)
                model.env.close()
                print(f"== {name}: {args.steps / profiles[name]['total_s']:.1f} env steps/s under cProfile")
                for row in profiles[name]["functions"]:
                    print(f"  {row['own_share']:6.1%} {row['own_s']:8.3f} s {row['calls']:8d}  {row['function']}")
                print("  torch ops (self CPU):")
                for row in profiles[name]["torch_ops"]:
                    print(f"  {row['self_share']:6.1%} {row['self_ms']:9.1f} ms {row['calls']:7d}  {row['op']}")
        if args.out:
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(json.dumps({"meta": meta, "args": {k: str(v) for k, v in vars(args).items()}, "profiles": profiles}, indent=2))
        return
    if args.against:
        table = against(args.against, args.cases, args.steps, args.repeats, args.threads)
        rev = args.against
        print(f"this tree: {table['trees']['this tree']}; {rev}: {table['trees'][rev]}; medians of {args.repeats} alternating processes")
        print(f"{'case':42s} {'tree':>10s} {'wall steps/s':>13s} {'CPU steps/s':>12s}")
        for case in args.cases:
            for tree in table["trees"]:
                m = table["median_env_steps_per_s"][tree][case]
                print(f"{case:42s} {tree[:10]:>10s} {m['wall']:13.1f} {m['cpu']:12.1f}")
            r = table["ratio_this_to_rev"][case]
            print(f"{case:42s} {'ratio':>10s} {r['wall']:13.2f} {r['cpu']:12.2f}")
        if args.out:
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(json.dumps({"meta": meta, "args": {k: str(v) for k, v in vars(args).items()}, **table}, indent=2))
        return
    cpu: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        models = {name: make(name, Path(tmp) / str(i), configs) for i, name in enumerate(args.cases)}
        speed = interleaved_speeds(models, args.steps, args.repeats, cpu)
        for model in models.values():
            model.env.close()
    if args.print_json:
        import sb3_quadmarl

        if not Path(sb3_quadmarl.__file__).resolve().is_relative_to(args.root.resolve()):
            raise SystemExit(f"recipe_speed.py: imported {sb3_quadmarl.__file__}, not the package under {args.root}")
        print(json.dumps({name: {"wall": speed[name][0], "cpu": cpu[name][0]} for name in speed}))
        return
    base = float(np.median(speed[args.cases[0]]))
    table = {name: {"config": CASES[name][2], "overrides": hyperparams_of(name, configs), "env_steps_per_s": float(np.median(v)),
                    "ratio_to_first": float(np.median(v)) / base, "h_per_300k_steps": 300_000 / float(np.median(v)) / 3600}
             for name, v in speed.items()}
    print(f"{'case':42s} {'steps/s':>8s} {'x first':>8s} {'h / 300k':>9s}")
    for name, row in table.items():
        print(f"{name:42s} {row['env_steps_per_s']:8.1f} {row['ratio_to_first']:8.2f} {row['h_per_300k_steps']:9.2f}")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"meta": meta, "args": {k: str(v) for k, v in vars(args).items()}, "results": table}, indent=2))


if __name__ == "__main__":
    main()
