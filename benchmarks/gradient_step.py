#!/usr/bin/env python
"""Time of one gradient step (batch 256, critics [512, 512]) for SARL and the two MARL
schemes, interleaved in one run so the ratios are fair:

    python benchmarks/gradient_step.py --out docs/benchmarks/gradient_step.json

Cases: stock SB3 TD3 and CAPSTD3 on QuadrotorSARL-v0; MATD3 CTDE/DTDE on QuadrotorMARL-v0
with batched critics (default) and with one small network per head.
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
from stable_baselines3 import TD3

import sb3_quadmarl  # noqa: F401
from sb3_quadmarl import CAPSTD3, MATD3

PAPER = dict(batch_size=256, policy_delay=3, learning_starts=1000, seed=0)


def cases() -> dict:
    sarl, marl = gym.make("QuadrotorSARL-v0"), gym.make("QuadrotorMARL-v0")
    return {
        "td3 (SB3, SARL)": lambda: TD3("MlpPolicy", sarl, policy_kwargs=dict(net_arch=dict(pi=[16, 16], qf=[512, 512])), **PAPER),
        "caps_td3 (SARL)": lambda: CAPSTD3("MlpPolicy", sarl, max_grad_norm=100.0, **PAPER),
        "caps_td3 (SARL), fused AdamW": lambda: CAPSTD3("MlpPolicy", sarl, max_grad_norm=100.0, policy_kwargs=dict(optimizer_kwargs=dict(fused=True)), **PAPER),
        "matd3 ctde, batched, fused AdamW": lambda: MATD3("MlpPolicy", marl, mode="ctde", max_grad_norm=100.0, policy_kwargs=dict(optimizer_kwargs=dict(fused=True)), **PAPER),
        "matd3 ctde, batched critics": lambda: MATD3("MlpPolicy", marl, mode="ctde", max_grad_norm=100.0, **PAPER),
        "matd3 ctde, one net per head": lambda: MATD3("MlpPolicy", marl, mode="ctde", max_grad_norm=100.0, policy_kwargs=dict(batched_critics=False), **PAPER),
        "matd3 dtde, batched critics": lambda: MATD3("MlpPolicy", marl, mode="dtde", max_grad_norm=100.0, **PAPER),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=150, help="gradient steps per measurement")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    models = {}
    for name, make in cases().items():
        model = make()
        model.learn(PAPER["learning_starts"])  # fill the buffer
        model.train(gradient_steps=5, batch_size=256)  # warm up
        models[name] = model
    times: dict[str, list[float]] = {name: [] for name in models}
    for _ in range(args.repeats):
        for name, model in models.items():
            t0 = time.perf_counter()
            model.train(gradient_steps=args.steps, batch_size=256)
            times[name].append((time.perf_counter() - t0) / args.steps)
    ref = float(np.median(times["caps_td3 (SARL)"]))
    table = {k: {"ms_per_step": 1e3 * float(np.median(v)), "ratio_to_caps_td3": float(np.median(v)) / ref} for k, v in times.items()}
    print(f"{'case':32s} {'ms/step':>9s} {'x caps_td3':>11s}")
    for k, v in table.items():
        print(f"{k:32s} {v['ms_per_step']:9.2f} {v['ratio_to_caps_td3']:11.2f}")
    if args.out:
        meta = {"date": date.today().isoformat(), "machine": f"{platform.processor() or platform.machine()}, {__import__('os').cpu_count()} cores", "torch": th.__version__, "torch_threads": th.get_num_threads()}
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"meta": meta, "args": {k: str(v) for k, v in vars(args).items()}, "results": table}, indent=2))


if __name__ == "__main__":
    main()
