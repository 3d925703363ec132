#!/usr/bin/env python
"""The yaw agent's reward-optimal turn, against the bang-bang turn the heading metric asks for.

At hover the yaw axis is a double integrator, J3 psi_ddot = M3, |M3| <= the motors' yaw moment
(``QuadrotorEnvConfig.yaw_moment_scale``). This optimizes the open-loop M3 sequence of one turn
from rest at ``--yaw0`` (Adam on the clipped sequence, started from bang-bang) for the yaw reward
of the env, r2 = max(0, 1 - (k_b1 |e_b1| + k_W3 e_W3^2) / (k_b1 + k_Ib1 + k_W3)) on the normalized
errors (the integral term left out), discounted by gamma per control period, with a terminal cost
that makes it end at rest on the heading. It prints the turn's mean |e_b1| over the protocol's 7 s
next to bang-bang's, where it starts braking, and the heading at 0.6 / 0.9 / 1.2 s. If the reward's
optimum is bang-bang, a learned turn that brakes early is short of the reward, not of the metric.

    python benchmarks/reward_optimal_turn.py --json docs/results/yaw_turn/reward_optimal_turn.json
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path

import torch as th

from sb3_quadmarl.envs.config import QuadrotorEnvConfig
from sb3_quadmarl.envs.rewards import yaw_reward


def turn(u: th.Tensor, psi0: float, accel: float, dt: float) -> tuple[th.Tensor, th.Tensor]:
    """Heading error and yaw rate after each period (semi-implicit Euler) under u in [-1, 1]."""
    w = th.cumsum(u * accel * dt, 0)
    return psi0 + th.cumsum(w * dt, 0), w


def optimal_turn(cfg: QuadrotorEnvConfig, yaw0_deg: float, gamma: float, k_W3: float, seconds: float = 2.5,
                 iters: int = 4000) -> dict:
    """The reward-optimal turn's figures (see the module docstring)."""
    dt, accel = cfg.dt, cfg.yaw_moment_scale / cfg.nominal.J[2, 2]
    psi0, n = math.radians(yaw0_deg), int(seconds / cfg.dt)
    t_half = math.sqrt(psi0 / accel)  # bang-bang: full moment toward the heading, then full brake
    k = int(round(t_half / dt))
    bang = th.zeros(n, dtype=th.float64)
    bang[:k], bang[k:2 * k] = -1.0, 1.0
    u = bang.clone().requires_grad_(True)
    opt = th.optim.Adam([u], lr=0.01)
    discount = gamma ** th.arange(n, dtype=th.float64)
    weights = yaw_reward(replace(cfg, k_W3=k_W3))  # the env's r2, its normalization included
    k_b1, k_W3, worst = weights.linear["e_b1"], weights.quadratic["e_W3"], weights.worst
    for _ in range(iters):
        psi, w = turn(u.clamp(-1, 1), psi0, accel, dt)
        # e_b1 / pi and e_W3 / W_lim: the observation's normalized errors the reward is taken on
        cost = (k_b1 * th.sqrt(psi**2 + 1e-10) / math.pi + k_W3 * (w / cfg.W_lim) ** 2) / worst
        loss = (discount * cost).sum() + gamma**n / (1 - gamma) * 100 * (psi[-1] ** 2 + w[-1] ** 2)
        opt.zero_grad()
        loss.backward()
        opt.step()
        with th.no_grad():
            u.clamp_(-1, 1)
    with th.no_grad():
        psi, w = turn(u, psi0, accel, dt)
        psi_b, _ = turn(bang, psi0, accel, dt)
        brake = int((u > 0.5).nonzero()[0])
        seven = int(7.0 / dt)
        return {"yaw0_deg": yaw0_deg, "gamma": gamma, "k_W3": k_W3, "accel_rad_s2": accel,
                "eb1_deg_7s": math.degrees(float(psi.abs().sum()) / seven),
                "bang_bang_eb1_deg_7s": math.degrees(float(psi_b.abs().sum()) / seven),
                "brake_from_s": brake * dt, "bang_bang_brake_s": k * dt,
                "heading_deg_at": {f"{t:g}": math.degrees(float(psi[int(t / dt)])) for t in (0.6, 0.9, 1.2)},
                "end_heading_deg": math.degrees(abs(float(psi[-1]))), "peak_rate_rad_s": float(w.abs().max())}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--yaw0", type=float, default=150.0)
    p.add_argument("--gammas", type=float, nargs="+", default=[0.99, 0.995])
    p.add_argument("--k-W3", type=float, nargs="+", default=None, help="yaw-rate weights (default: the env's, and 0)")
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args()
    th.set_num_threads(1)
    cfg = QuadrotorEnvConfig()
    rows = []
    for k_W3 in args.k_W3 or [cfg.k_W3, 0.0]:
        for gamma in args.gammas:
            row = optimal_turn(cfg, args.yaw0, gamma, k_W3)
            rows.append(row)
            print(f"k_W3 {k_W3:g}, gamma {gamma:g}: optimal turn {row['eb1_deg_7s']:.2f} deg over 7 s (bang-bang "
                  f"{row['bang_bang_eb1_deg_7s']:.2f}), brakes from {row['brake_from_s']:.3f} s (bang-bang "
                  f"{row['bang_bang_brake_s']:.3f}); heading at 0.6/0.9/1.2 s "
                  + " / ".join(f"{v:.1f}" for v in row["heading_deg_at"].values()))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
