#!/usr/bin/env python
"""Does a trained MATD3 yaw actor turn faster when trained against its own frozen critic on the
states it flies itself?

TD3 trains the actor on replay-buffer states, flown by older actors with exploration noise. This
takes a finished run's model and, for ``--rounds`` rounds, flies its deterministic policy from
the protocol's starts at 150, -150, 90 and 30 deg (16 each, 3 s, the run's evaluation env), then
takes ``--updates`` Adam steps on the yaw actor alone toward the yaw critic's first head (``--mean``:
its heads' mean) at those states, the translation action held fixed; the critic does not change.
After each round it flies the protocol (``run_protocol``, 20 starts) from 150 and from 30 deg and
prints the mean |e_b1| and ||e_x||. If the turn gets faster, the actor's data (not its critic) held it back.

    python benchmarks/yaw_actor_refit.py R/arm/ctde_seed1 --which final_raw --json out.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch as th

from sb3_quadmarl.envs.vec_env import QuadrotorVecEnv
from sb3_quadmarl.evaluation.protocol import ProtocolConfig, protocol_starts, run_protocol
from steady_state import MODELS, Run, load_run

YAW_AGENT = 1


def flown_states(run: Run, yaw0_deg: float, n: int, seconds: float) -> np.ndarray:
    """Every observation of the deterministic policy's flights from ``n`` protocol starts."""
    env = QuadrotorVecEnv(run.task, n, max_episode_steps=10**9, **run.env_kwargs)
    env.set_options(protocol_starts(ProtocolConfig(n_starts=n, yaw0_deg=(yaw0_deg,)), yaw0_deg)[:n])
    obs, seen = env.reset(), []
    for _ in range(int(seconds / env.config.dt)):
        seen.append(obs.copy())
        with th.no_grad():
            action = run.model.actor(th.as_tensor(obs, dtype=th.float32)).numpy()
        obs, _, _, _ = env.step(action)
    return np.concatenate(seen)


def score(run: Run) -> dict:
    """The protocol (20 starts, 7 s) from 150 and 30 deg: mean |e_b1| and ||e_x||, and crashes."""
    rows = run_protocol(run.model, run.task, ProtocolConfig(n_starts=20, yaw0_deg=(150.0, 30.0)), run.env_kwargs)
    out = {f"{key}_{r.yaw0_deg:.0f}": getattr(r, key) for r in rows for key in ("eb1_deg", "ex_cm")}
    return {"eb1_deg_150": out["eb1_deg_150"], "ex_cm_150": out["ex_cm_150"], "eb1_deg_30": out["eb1_deg_30"],
            "ex_cm_30": out["ex_cm_30"], "crashes": sum(r.crashes for r in rows)}


def refit(run: Run, rounds: int, updates: int, lr: float, mean: bool, batch: int = 256) -> list[dict]:
    model, actor = run.model, run.model.actor
    optimizer = th.optim.Adam(actor.agents[YAW_AGENT].parameters(), lr=lr)
    rows = [{"round": 0, **score(run)}]
    print(rows[-1], flush=True)
    for r in range(1, rounds + 1):
        states = th.as_tensor(np.concatenate([flown_states(run, y, 16, 3.0) for y in (150.0, -150.0, 90.0, 30.0)]), dtype=th.float32)
        for _ in range(updates):
            s = states[th.randint(len(states), (batch,))]
            a = actor(s)
            a = th.cat([a[:, :-1].detach(), a[:, -1:]], dim=1)  # (f, tau) of the translation agent, then M3
            q = model.critic(s, a)[YAW_AGENT]
            loss = -(q.mean(0) if mean else q[0]).mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        rows.append({"round": r, "states": len(states), **score(run)})
        print(rows[-1], flush=True)
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run", type=Path)
    p.add_argument("--which", choices=MODELS, default="final")
    p.add_argument("--rounds", type=int, default=8)
    p.add_argument("--updates", type=int, default=300)
    p.add_argument("--lr", type=float, default=1e-4)
    p.add_argument("--mean", action="store_true", help="the yaw critic's heads' mean instead of its first head")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args()
    th.set_num_threads(1)
    th.manual_seed(args.seed)
    run = load_run(args.run, args.which)
    if run.task != "marl":
        raise SystemExit(f"yaw_actor_refit.py: error: {args.run} is a {run.task} run; the yaw actor is MATD3's")
    rows = refit(run, args.rounds, args.updates, args.lr, args.mean)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"run": str(args.run), "which": args.which, "lr": args.lr, "updates": args.updates,
                                         "mean": args.mean, "rounds": rows}, indent=1))


if __name__ == "__main__":
    main()
