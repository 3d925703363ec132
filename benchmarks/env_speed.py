#!/usr/bin/env python
"""Env steps/s: one gymnasium env, and the batched QuadrotorVecEnv (ODE and PyBullet physics,
1 kHz Bullet steps under 200 Hz control), side by side in one run
with a reference step that integrates the same EOM with scipy's DOP853 per 5 ms step (the
released gym-rotor env's integrator), so the ratios are fair on a noisy shared machine.

    python benchmarks/env_speed.py --out docs/benchmarks/env_speed.json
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

import sb3_quadmarl  # noqa: F401
from sb3_quadmarl.dynamics import QuadrotorParams
from sb3_quadmarl.dynamics.eom import derivatives_numpy
from sb3_quadmarl.envs import QuadrotorVecEnv


def _actions(nominal: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return (nominal + rng.uniform(-0.05, 0.05, (n,) + nominal.shape)).astype(np.float32)


def single_env(env_id: str, steps: int, **kwargs) -> float:
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    actions = _actions(env.unwrapped.nominal_action, steps)
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - t0)


def vec_env(task: str, n_envs: int, steps: int, **kwargs) -> float:
    env = QuadrotorVecEnv(task, n_envs, **kwargs)
    env.seed(0)
    env.reset()
    nominal = env.core.task.nominal_action
    actions = _actions(np.tile(nominal, (n_envs, 1)), steps)
    t0 = time.perf_counter()
    for a in actions:
        env.step(a)
    return n_envs * steps / (time.perf_counter() - t0)


def scipy_reference(steps: int) -> float:
    from scipy.integrate import solve_ivp

    p = QuadrotorParams()
    y = np.concatenate([np.zeros(6), np.eye(3).ravel(), np.zeros(3)])
    T = np.full(4, p.hover_thrust)
    t0 = time.perf_counter()
    for _ in range(steps):
        y = solve_ivp(lambda t, s: derivatives_numpy(s, T, p), (0.0, 0.005), y, method="DOP853").y[:, -1]
    return steps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=20000, help="steps per single-env measurement")
    parser.add_argument("--n-envs", type=int, default=1024, help="envs in the batched VecEnv")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved repeats; the median is reported")
    parser.add_argument("--out", type=Path, default=None, help="JSON output file")
    args = parser.parse_args()
    vec_env("sarl", 8, 5)  # compile/warm up
    single_env("QuadrotorSARL-v0", 100)
    results: dict[str, list[float]] = {}
    for _ in range(args.repeats):
        for name, fn in (
            ("scipy_dop853_reference", lambda: scipy_reference(args.steps // 10)),
            ("QuadrotorSARL-v0", lambda: single_env("QuadrotorSARL-v0", args.steps)),
            ("QuadrotorMARL-v0", lambda: single_env("QuadrotorMARL-v0", args.steps)),
            (f"QuadrotorVecEnv(sarl, {args.n_envs})", lambda: vec_env("sarl", args.n_envs, 200)),
            (f"QuadrotorVecEnv(marl, {args.n_envs})", lambda: vec_env("marl", args.n_envs, 200)),
            ("QuadrotorSARL-v0, pybullet matched", lambda: single_env("QuadrotorSARL-v0", args.steps // 4, physics="pybullet", physics_kwargs={"preset": "matched"})),
            ("QuadrotorSARL-v0, pybullet realistic", lambda: single_env("QuadrotorSARL-v0", args.steps // 4, physics="pybullet", physics_kwargs={"preset": "realistic"})),
            ("QuadrotorVecEnv(sarl, 100), pybullet realistic", lambda: vec_env("sarl", 100, 50, physics="pybullet", physics_kwargs={"preset": "realistic"})),
        ):
            results.setdefault(name, []).append(fn())
    ref = float(np.median(results["scipy_dop853_reference"]))
    table = {k: {"steps_per_s": float(np.median(v)), "ratio_to_scipy_reference": float(np.median(v)) / ref} for k, v in results.items()}
    meta = {"date": date.today().isoformat(), "machine": f"{platform.processor() or platform.machine()}, {__import__('os').cpu_count()} cores", "python": platform.python_version()}
    print(f"{'case':36s} {'steps/s':>12s} {'x scipy ref':>12s}")
    for k, v in table.items():
        print(f"{k:36s} {v['steps_per_s']:12,.0f} {v['ratio_to_scipy_reference']:12.1f}")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"meta": meta, "args": vars(args) | {"out": str(args.out)}, "results": table}, indent=2))


if __name__ == "__main__":
    main()
