#!/usr/bin/env python
"""What the CAPS terms buy: the same seeds trained with and without L_T, L_S, L_M, then the
smoothness of the learned actions (CAPS Sm and mean |a_t - a_{t-1}|) and the task score.

    python benchmarks/caps_smoothness.py --env Pendulum-v1 --steps 10000 --seeds 0 1 2 \
        --out docs/benchmarks/caps_smoothness_pendulum.json
    python benchmarks/caps_smoothness.py --env QuadrotorSARL-v0 --steps 60000 --seeds 0 1 \
        --out docs/benchmarks/caps_smoothness_sarl.json

Pendulum uses small networks and a quick recipe; QuadrotorSARL-v0 uses the paper's networks
(CAPSTD3Policy defaults) and is scored with the evaluation protocol (psi0 = 30 deg).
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
from stable_baselines3.common.noise import NormalActionNoise

import sb3_quadmarl  # noqa: F401
from sb3_quadmarl import CAPSTD3
from sb3_quadmarl.evaluation import ProtocolConfig, caps_smoothness, run_protocol

CONFIGS = {"td3 (all lambda 0)": dict(lambda_t=0.0, lambda_s=0.0, lambda_m=0.0), "caps (0.6, 0.3, 0.4)": dict(lambda_t=0.6, lambda_s=0.3, lambda_m=0.4)}


def pendulum_model(weights: dict, seed: int) -> CAPSTD3:
    return CAPSTD3(
        "MlpPolicy", gym.make("Pendulum-v1"), learning_rate=1e-3, gamma=0.98, learning_starts=1000, seed=seed,
        action_noise=NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)), policy_kwargs=dict(net_arch=[64, 64]), **weights,
    )


def sarl_model(weights: dict, seed: int) -> CAPSTD3:
    return CAPSTD3(
        "MlpPolicy", gym.make("QuadrotorSARL-v0"), learning_rate=3e-4, sgdr_kwargs={"eta_min": 1e-6}, learning_starts=5000,
        action_noise=NormalActionNoise(np.zeros(4), 0.3 * np.ones(4)), final_action_noise=0.05, policy_delay=3, max_grad_norm=100.0,
        seed=seed, **weights,
    )


def score_pendulum(model: CAPSTD3, episodes: int = 10) -> dict:
    env = gym.make("Pendulum-v1")
    returns, sm, rate = [], [], []
    for ep in range(episodes):
        obs, _ = env.reset(seed=1000 + ep)
        actions, total, done = [], 0.0, False
        while not done:
            a, _ = model.predict(obs, deterministic=True)
            obs, r, terminated, truncated, _ = env.step(a)
            actions.append(a / 2.0)  # to [-1, 1]
            total, done = total + r, terminated or truncated
        actions = np.array(actions)
        returns.append(total)
        sm.append(caps_smoothness(actions, sample_rate=20.0))
        rate.append(np.abs(np.diff(actions, axis=0)).mean())
    return {"return": float(np.mean(returns)), "smoothness": float(np.mean(sm)), "action_rate": float(np.mean(rate))}


def score_sarl(model: CAPSTD3) -> dict:
    (row,) = run_protocol(model, "sarl", ProtocolConfig(n_starts=100, yaw0_deg=(30.0,)))
    lo, hi = 0.5, model.env.get_attr("params")[0].T_max
    return {"ex_cm": row.ex_cm, "eb1_deg": row.eb1_deg, "crashes": row.crashes, "smoothness": row.smoothness,
            "action_rate": row.thrust_rate_N * 2.0 / (hi - lo)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", choices=["Pendulum-v1", "QuadrotorSARL-v0"], default="Pendulum-v1")
    parser.add_argument("--steps", type=int, default=10000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    make, score = (pendulum_model, score_pendulum) if args.env == "Pendulum-v1" else (sarl_model, score_sarl)
    runs = []
    for seed in args.seeds:
        for name, weights in CONFIGS.items():
            t0 = time.perf_counter()
            model = make(weights, seed).learn(args.steps)
            runs.append({"config": name, "seed": seed, "train_s": time.perf_counter() - t0} | score(model))
            print(json.dumps(runs[-1]), flush=True)
    summary = {}
    for name in CONFIGS:
        mine = [r for r in runs if r["config"] == name]
        summary[name] = {k: float(np.mean([r[k] for r in mine])) for k in mine[0] if k not in ("config", "seed")}
    meta = {"date": date.today().isoformat(), "machine": f"{platform.processor() or platform.machine()}, {__import__('os').cpu_count()} cores", "torch_threads": th.get_num_threads()}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"meta": meta, "args": {k: str(v) for k, v in vars(args).items()}, "summary": summary, "runs": runs}, indent=2))
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
