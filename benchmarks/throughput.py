#!/usr/bin/env python
"""Training throughput: env steps/s with one gradient step per env step (after learning_starts),
for stock SB3 TD3 and our algorithms, interleaved in one run so the ratios are fair; next to the
FLOP ceiling of each from a matmul microbenchmark in the same process, and a floor: the matmuls at
that rate plus what any implementation of the same algorithm pays besides them (optimizer steps,
target update, acting), each timed on the model itself.

    python benchmarks/throughput.py --out docs/benchmarks/throughput.json

Networks and batch are the paper's: critics [512, 512], batch 256, policy delay 3.

``--sizes recipe`` times instead, side by side, stock SB3 TD3, SBX's TD3 (SB3 in JAX, its update
jit-compiled; the row is skipped with a note where ``sbx-rl`` is not installed) and our CAPS-TD3,
all at the recommended recipe's widths (actor [16, 16], critics [128, 128], batch 256, policy
delay 3, ``QuadrotorSARL-v0``), next to the shipped recipes built as train.py builds them
(benchmarks/recipe_speed.py): the SARL and CTDE recommended recipes and the paper's CTDE:

    python benchmarks/throughput.py --sizes recipe --out docs/benchmarks/throughput_recipe.json
"""

from __future__ import annotations

import argparse
import copy
import json
import platform
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.utils import polyak_update

import sb3_quadmarl  # noqa: F401
from sb3_quadmarl import CAPSTD3, MATD3

sys.path.insert(0, str(Path(__file__).resolve().parent))
import recipe_speed  # noqa: E402  the shipped recipes, built as train.py builds them

BATCH, HIDDEN, DELAY, WARMUP = 256, 512, 3, 1000
COMMON = dict(batch_size=BATCH, policy_delay=DELAY, learning_starts=WARMUP, seed=0)
RECIPE_NETS = dict(net_arch=dict(pi=[16, 16], qf=[128, 128]))  # the recommended recipe's widths (copied per model: SBX adds its own keys)
RECIPES = ("SARL recommended", "CTDE recommended", "CTDE paper")  # cases of benchmarks/recipe_speed.py


def critic_step_flops(head_inputs: list[int], actor_heads: int) -> float:
    """FLOPs of one gradient step: every head trained (forward + 2x backward) and run on the
    target, plus the first head of each agent in the actor update every DELAY steps (forward +
    input gradient); the [16, 16] actors are negligible."""
    def forward(n_in: int) -> float:
        return 2.0 * BATCH * (n_in * HIDDEN + HIDDEN * HIDDEN + HIDDEN)
    per_head = [4.0 * forward(n) for n in head_inputs]  # 3x training + 1x target
    actor = sum(2.0 * forward(n) for n in head_inputs[:: len(head_inputs) // actor_heads]) / DELAY
    return sum(per_head) + actor


def cases() -> dict:
    sarl, marl = gym.make("QuadrotorSARL-v0"), gym.make("QuadrotorMARL-v0")
    paper_nets = dict(net_arch=dict(pi=[16, 16], qf=[HIDDEN, HIDDEN]))
    sarl_flops, ctde_flops, dtde_flops = critic_step_flops([27, 27], 1), critic_step_flops([26] * 4, 2), critic_step_flops([19, 19, 7, 7], 2)
    naive = dict(batched_critics=False, optimizer_kwargs={})  # one MLP per head, the unfused optimizer
    return {
        "td3 (SB3, Adam)": (lambda: TD3("MlpPolicy", sarl, policy_kwargs=paper_nets, **COMMON), sarl_flops, False),
        "caps_td3 fp32": (lambda: CAPSTD3("MlpPolicy", sarl, max_grad_norm=100.0, **COMMON), sarl_flops, False),
        "caps_td3 bf16": (lambda: CAPSTD3("MlpPolicy", sarl, max_grad_norm=100.0, mixed_precision=True, **COMMON), sarl_flops, True),
        "matd3 ctde fp32, naive (one net per head, unfused)": (lambda: MATD3("MlpPolicy", marl, max_grad_norm=100.0, policy_kwargs=naive, **COMMON), ctde_flops, False),
        "matd3 ctde fp32": (lambda: MATD3("MlpPolicy", marl, max_grad_norm=100.0, **COMMON), ctde_flops, False),
        "matd3 ctde bf16": (lambda: MATD3("MlpPolicy", marl, max_grad_norm=100.0, mixed_precision=True, **COMMON), ctde_flops, True),
        "matd3 dtde fp32": (lambda: MATD3("MlpPolicy", marl, mode="dtde", max_grad_norm=100.0, **COMMON), dtde_flops, False),
        "matd3 dtde bf16": (lambda: MATD3("MlpPolicy", marl, mode="dtde", max_grad_norm=100.0, mixed_precision=True, **COMMON), dtde_flops, True),
    }


def recipe_cases(folder: Path) -> dict:
    """Name -> builder of the ``--sizes recipe`` rows (the recipes' run files under ``folder``)."""
    def sarl() -> gym.Env:  # an env of its own per model
        return gym.make("QuadrotorSARL-v0")

    cases = {"td3 (SB3)": lambda: TD3("MlpPolicy", sarl(), policy_kwargs=copy.deepcopy(RECIPE_NETS), **COMMON)}
    try:
        import sbx
    except ImportError:
        print("note: sbx-rl is not installed (pip install sbx-rl): the SBX TD3 row is left out")
    else:
        cases["td3 (SBX, JAX)"] = lambda: sbx.TD3("MlpPolicy", sarl(), policy_kwargs=copy.deepcopy(RECIPE_NETS), **COMMON)
    cases["caps_td3 (ours, same sizes)"] = lambda: CAPSTD3("MlpPolicy", sarl(), max_grad_norm=100.0, policy_kwargs=copy.deepcopy(RECIPE_NETS), **COMMON)
    for i, case in enumerate(RECIPES):
        cases[f"{case} (ours)"] = lambda case=case, i=i: recipe_speed.make(case, folder / str(i))
    return cases


def recipe_table(args: argparse.Namespace) -> dict:
    """The ``--sizes recipe`` rows: env steps/s, interleaved repeats, ratios to stock SB3 TD3."""
    with tempfile.TemporaryDirectory() as tmp:
        models = {name: make().learn(WARMUP + 10) for name, make in recipe_cases(Path(tmp)).items()}
        speed = recipe_speed.interleaved_speeds(models, args.steps, args.repeats)
    base = float(np.median(speed["td3 (SB3)"]))
    table = {name: {"env_steps_per_s": float(np.median(v)), "x_sb3_td3": float(np.median(v)) / base, "all_repeats": v} for name, v in speed.items()}
    print(f"{'case':36s} {'steps/s':>8s} {'x SB3 TD3':>10s}")
    for name, row in table.items():
        print(f"{name:36s} {row['env_steps_per_s']:8.1f} {row['x_sb3_td3']:10.2f}")
    return table


def matmul_rate(dtype: th.dtype, repeats: int = 200) -> float:
    """Sustained FLOP/s of a (256 x 512) @ (512 x 512) matmul, the critics' main product."""
    a, b = th.randn(BATCH, HIDDEN), th.randn(HIDDEN, HIDDEN)
    with th.autocast("cpu", dtype=th.bfloat16, enabled=dtype == th.bfloat16):
        for _ in range(20):
            a @ b
        t0 = time.perf_counter()
        for _ in range(repeats):
            a @ b
    return 2.0 * BATCH * HIDDEN * HIDDEN * repeats / (time.perf_counter() - t0)


def fixed_costs(model, repeats: int = 50) -> dict[str, float]:
    """Seconds per env step of what every implementation of the same algorithm pays besides the
    matmuls, timed on this model: its optimizer steps (the critic's every step, the actor's
    every DELAY), the target update (every DELAY) and acting (predict + env step). Run after the
    speed measurement: the optimizer steps move the weights."""
    env, obs = model.env, model._last_obs

    def per_call(fn) -> float:
        fn()
        t0 = time.perf_counter()
        for _ in range(repeats):
            fn()
        return (time.perf_counter() - t0) / repeats

    def act() -> None:
        env.step(model.predict(obs, deterministic=True)[0])

    update_targets = getattr(model, "_update_targets", None)
    if update_targets is None:  # stock TD3 inlines it in train(); these networks have no batch-norm stats
        def update_targets() -> None:
            polyak_update(model.critic.parameters(), model.critic_target.parameters(), model.tau)
            polyak_update(model.actor.parameters(), model.actor_target.parameters(), model.tau)

    return {
        "optimizer_s": per_call(model.critic.optimizer.step) + per_call(model.actor.optimizer.step) / DELAY,
        "target_update_s": per_call(update_targets) / DELAY,
        "acting_s": per_call(act),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=300, help="env steps (each with a gradient step) per measurement")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved repeats; the median is reported")
    parser.add_argument("--sizes", choices=["paper", "recipe"], default="paper",
                        help="paper: the paper's networks with the FLOP analysis; recipe: the recommended recipe's widths, SB3 / SBX / ours")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    if args.sizes == "recipe":  # one torch thread, as the reproduction's runs train
        th.set_num_threads(1)
        table = recipe_table(args)
        if args.out:
            meta = {"date": date.today().isoformat(), "machine": f"{platform.processor() or platform.machine()}, {__import__('os').cpu_count()} cores",
                    "torch": th.__version__, "torch_threads": th.get_num_threads()}
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(json.dumps({"meta": meta, "args": {k: str(v) for k, v in vars(args).items()}, "results": table}, indent=2))
        return
    models, flops, bf16 = {}, {}, {}
    for name, (make, f, mixed) in cases().items():
        models[name], flops[name], bf16[name] = make().learn(WARMUP + 10), f, mixed
    rates = {"fp32": [], "bf16": []}
    speed: dict[str, list[float]] = {name: [] for name in models}
    for _ in range(args.repeats):
        rates["fp32"].append(matmul_rate(th.float32))
        rates["bf16"].append(matmul_rate(th.bfloat16))
        for name, model in models.items():
            t0 = time.perf_counter()
            model.learn(args.steps, reset_num_timesteps=False)
            speed[name].append(args.steps / (time.perf_counter() - t0))
    rate = {k: float(np.median(v)) for k, v in rates.items()}
    fixed = {name: fixed_costs(model) for name, model in models.items()}
    base, naive = float(np.median(speed["td3 (SB3, Adam)"])), float(np.median(speed["matd3 ctde fp32, naive (one net per head, unfused)"]))
    table = {}
    for name in models:
        s = float(np.median(speed[name]))
        ceiling = rate["bf16" if bf16[name] else "fp32"] / flops[name]
        floor = 1.0 / (1.0 / ceiling + sum(fixed[name].values()))  # matmuls at the benchmark rate + the fixed costs
        table[name] = {"env_steps_per_s": s, "x_sb3_td3": s / base, "x_naive_ctde": s / naive, "gflop_per_step": flops[name] / 1e9,
                       "flop_ceiling_steps_per_s": ceiling, "fraction_of_ceiling": s / ceiling,
                       **{f"{k[:-2]}_ms": v * 1e3 for k, v in fixed[name].items()}, "floor_steps_per_s": floor, "fraction_of_floor": s / floor}
    print(f"matmul 256x512x512: fp32 {rate['fp32'] / 1e9:.0f} GFLOP/s, bf16 {rate['bf16'] / 1e9:.0f} GFLOP/s")
    print(f"{'case':52s} {'steps/s':>8s} {'x td3':>6s} {'x naive':>8s} {'ceiling':>8s} {'of ceil':>8s} {'opt ms':>7s} {'tgt ms':>7s} {'act ms':>7s} {'floor':>6s} {'of floor':>8s}")
    for name, row in table.items():
        print(f"{name:52s} {row['env_steps_per_s']:8.1f} {row['x_sb3_td3']:6.2f} {row['x_naive_ctde']:8.2f} {row['flop_ceiling_steps_per_s']:8.0f} {row['fraction_of_ceiling']:8.2f}"
              f" {row['optimizer_ms']:7.2f} {row['target_update_ms']:7.2f} {row['acting_ms']:7.2f} {row['floor_steps_per_s']:6.0f} {row['fraction_of_floor']:8.2f}")
    if args.out:
        meta = {"date": date.today().isoformat(), "machine": f"{platform.processor() or platform.machine()}, {__import__('os').cpu_count()} cores", "torch": th.__version__, "torch_threads": th.get_num_threads()}
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"meta": meta, "args": {k: str(v) for k, v in vars(args).items()}, "matmul_flop_per_s": rate, "results": table}, indent=2))


if __name__ == "__main__":
    main()
