#!/usr/bin/env python
"""What a recipe's network and update choices cost: CTDE env steps/s on one torch thread (as the
reproduction's runs train) for critic widths, fp32 or bf16 autocast, and updates per env step,
interleaved in one process so the ratios are fair on a shared machine.

    python benchmarks/recipe_speed.py --out docs/benchmarks/recipe_speed.json

The paper's recipe is the first case (critics [512, 512], fp32, one update per env step); ``--cases``
times a subset, with its ratios to the first one named:

    python benchmarks/recipe_speed.py --cases "critics 128, fp32" "critics 128, fp32, lambda_sym"
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from datetime import date
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th

import sb3_quadmarl  # noqa: F401
from sb3_quadmarl import MATD3

WARMUP = 500
# name -> (critic width, mixed precision, train_freq, other MATD3 keywords)
CASES = {
    "critics 512, fp32 (paper)": (512, False, 1, {}),
    "critics 512, bf16": (512, True, 1, {}),
    "critics 256, fp32": (256, False, 1, {}),
    "critics 256, bf16": (256, True, 1, {}),
    "critics 128, fp32": (128, False, 1, {}),
    "critics 256, fp32, update every 2nd step": (256, False, 2, {}),
    "critics 128, fp32, lambda_sym": (128, False, 1, {"lambda_sym": [1.0, 0.067]}),
    "critics 128, fp32, lambda_sym, mirror_batch 0.5": (128, False, 1, {"lambda_sym": [1.0, 0.067], "mirror_batch": 0.5}),
    "critics 128, fp32, lambda_sym, mirror_batch 0.5, actor_q_mean": (
        128, False, 1, {"lambda_sym": [1.0, 0.067], "mirror_batch": 0.5, "actor_q_mean": True}),
    "critics 128, fp32, lambda_sym, mirror_batch 0.5, critic_zoom": (
        128, False, 1, {"lambda_sym": [1.0, 0.067], "mirror_batch": 0.5, "critic_zoom": {"e_x": 10, "e_b1": 18}}),
    "critics 128, fp32, lambda_sym, mirror_batch 0.5, critic_zoom, update every 2nd step": (
        128, False, 2, {"lambda_sym": [1.0, 0.067], "mirror_batch": 0.5, "critic_zoom": {"e_x": 10, "e_b1": 18}}),
}


def make(width: int, mixed: bool, train_freq: int, extra: dict) -> MATD3:
    env = gym.make("QuadrotorMARL-v0")
    return MATD3("MlpPolicy", env, learning_starts=WARMUP, batch_size=256, policy_delay=3, max_grad_norm=100.0, mixed_precision=mixed,
                 train_freq=train_freq, policy_kwargs=dict(critic_net_arch=[width, width]), seed=0, **extra)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=600, help="env steps per measurement")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved repeats; the median is reported")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES), metavar="CASE",
                        help=f"the cases to time (default: all); ratios are to the first one. Available: {list(CASES)}")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    models = {name: make(*CASES[name]).learn(WARMUP + 10) for name in args.cases}
    speed: dict[str, list[float]] = {name: [] for name in models}
    for _ in range(args.repeats):
        for name, model in models.items():
            t0 = time.perf_counter()
            model.learn(args.steps, reset_num_timesteps=False)
            speed[name].append(args.steps / (time.perf_counter() - t0))
    base = float(np.median(speed[args.cases[0]]))
    table = {name: {"env_steps_per_s": float(np.median(v)), "ratio_to_first": float(np.median(v)) / base,
                    "h_per_300k_steps": 300_000 / float(np.median(v)) / 3600} for name, v in speed.items()}
    print(f"{'case':50s} {'steps/s':>8s} {'x first':>8s} {'h / 300k':>9s}")
    for name, row in table.items():
        print(f"{name:50s} {row['env_steps_per_s']:8.1f} {row['ratio_to_first']:8.2f} {row['h_per_300k_steps']:9.2f}")
    if args.out:
        meta = {"date": date.today().isoformat(), "machine": f"{platform.processor() or platform.machine()}, {__import__('os').cpu_count()} cores",
                "torch": th.__version__, "torch_threads": th.get_num_threads(), "first_case": args.cases[0]}
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"meta": meta, "args": {k: str(v) for k, v in vars(args).items()}, "results": table}, indent=2))


if __name__ == "__main__":
    main()
