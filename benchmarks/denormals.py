#!/usr/bin/env python
"""Long-run training speed: Adam's moment estimates drift into denormal floats, and flush-to-zero.

    python benchmarks/denormals.py --out docs/benchmarks/denormals.json
    python benchmarks/denormals.py --checkpoint logs/reproduce/quick/ctde_seed0/checkpoint

With a checkpoint (a reproduce.py run's ``checkpoint/`` folder: model.zip + replay_buffer.pkl),
the real optimizer state is measured and trained on; without one, a fresh CTDE model (bf16, paper
networks) gets ``--fraction`` of its critic's Adam state set to denormal values, the share
measured in a 60k-step CTDE run. Each repeat times ``--steps`` env steps with flush-to-zero off,
then on (on turns the denormals into zeros for good, so every repeat re-creates them first),
after timing the critic's AdamW step alone in the same state;
with ``--threads`` above 1 also with torch's own switch alone, which sets the calling thread only.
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

from sb3_quadmarl import MATD3, zoo
from sb3_quadmarl.common.denormals import set_flush_denormal_all_threads

TINY = th.finfo(th.float32).tiny
OPTIMIZER_STEPS = 10  # timed before each measurement, with the last batch's gradients


def denormal_fraction(optimizer: th.optim.Optimizer) -> float:
    total = den = 0
    for state in optimizer.state.values():
        for key in ("exp_avg", "exp_avg_sq"):
            t = state[key]
            total += t.numel()
            den += int(((t != 0) & (t.abs() < TINY)).sum())
    return den / max(total, 1)


def inject(optimizer: th.optim.Optimizer, fraction: float, rng: np.random.Generator) -> None:
    """Set ``fraction`` of every Adam moment entry to a denormal value (as idle weights reach)."""
    for state in optimizer.state.values():
        for key in ("exp_avg", "exp_avg_sq"):
            t = state[key]
            mask = th.from_numpy(rng.random(t.shape) < fraction)
            t[mask] = 1e-39


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", type=Path, default=None)
    parser.add_argument("--fraction", type=float, default=0.042)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    env = gym.make("QuadrotorMARL-v0")
    if args.checkpoint is not None:
        zoo.register()
        model = MATD3.load(args.checkpoint / "model.zip", env=env, device="cpu")
        model.load_replay_buffer(args.checkpoint / "replay_buffer.pkl")
    else:
        model = MATD3("MlpPolicy", env, batch_size=256, policy_delay=3, learning_starts=1000, seed=0,
                      max_grad_norm=100.0, mixed_precision=True, flush_denormal=False)
        model.learn(1100)
    model.flush_denormal = False  # this script switches it itself
    rng = np.random.default_rng(0)
    modes = ("flush off", "main thread only", "flush on") if args.threads > 1 else ("flush off", "flush on")
    speed: dict[str, list[float]] = {mode: [] for mode in modes}
    adamw_ms: dict[str, list[float]] = {mode: [] for mode in modes}  # the critic's optimizer step alone
    fractions = []
    for _ in range(args.repeats):
        if args.checkpoint is None:
            inject(model.critic.optimizer, args.fraction, rng)
        fractions.append(denormal_fraction(model.critic.optimizer))
        for mode in modes:
            set_flush_denormal_all_threads(mode == "flush on")
            if mode == "main thread only":  # torch's own switch: the calling thread's register only
                th.set_flush_denormal(True)
            t0 = time.perf_counter()
            for _ in range(OPTIMIZER_STEPS):
                model.critic.optimizer.step()
            adamw_ms[mode].append((time.perf_counter() - t0) / OPTIMIZER_STEPS * 1e3)
            t0 = time.perf_counter()
            model.learn(args.steps, reset_num_timesteps=False)
            speed[mode].append(args.steps / (time.perf_counter() - t0))
        if args.checkpoint is not None:
            break  # the real denormals are gone after the first "on"
    result = {k: float(np.median(v)) for k, v in speed.items()}
    adamw = {k: float(np.median(v)) for k, v in adamw_ms.items()}
    print(f"denormal fraction of the critic's Adam state: {np.mean(fractions):.3f}")
    print("env steps/s: " + ", ".join(f"{mode} {result[mode]:.1f} ({result[mode] / result['flush off']:.2f}x)" for mode in modes))
    print("critic AdamW step [ms]: " + ", ".join(f"{mode} {adamw[mode]:.2f}" for mode in modes))
    if args.out:
        meta = {"date": date.today().isoformat(), "machine": f"{platform.processor() or platform.machine()}, {__import__('os').cpu_count()} cores", "torch": th.__version__, "torch_threads": args.threads}
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"meta": meta, "args": {k: str(v) for k, v in vars(args).items()}, "denormal_fraction": float(np.mean(fractions)), "env_steps_per_s": result, "critic_adamw_step_ms": adamw, "runs": speed}, indent=2))


if __name__ == "__main__":
    main()
