#!/usr/bin/env python
"""Run the evaluation protocol and print the paper-style table.

    python evaluate.py                                   # geometric controller, SARL env
    python evaluate.py --env QuadrotorMARL-v0 --yaw0 30 150 --n-starts 100 --json out.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import gymnasium as gym

import sb3_quadmarl  # noqa: F401  (registers the envs)
from sb3_quadmarl.controllers import GeometricController
from sb3_quadmarl.evaluation import ProtocolConfig, format_table, run_protocol

TASK_OF_ENV = {"QuadrotorSARL-v0": "sarl", "QuadrotorMARL-v0": "marl"}
BASELINES = {"geometric": GeometricController}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline", choices=sorted(BASELINES), default="geometric", help="classical controller to evaluate")
    parser.add_argument("--env", choices=sorted(TASK_OF_ENV), default="QuadrotorSARL-v0", help="env whose observations and actions are used")
    parser.add_argument("--physics", choices=["ode", "pybullet"], default="ode", help="physics backend")
    parser.add_argument("--preset", choices=["realistic", "matched"], default="realistic", help="PyBullet gap preset (with --physics pybullet)")
    parser.add_argument("--yaw0", type=float, nargs="+", default=[30.0, 150.0], help="initial heading errors [deg]")
    parser.add_argument("--n-starts", type=int, default=100, help="starts per initial heading error")
    parser.add_argument("--duration", type=float, default=7.0, help="episode length [s]")
    parser.add_argument("--seed", type=int, default=0, help="seed of the starts")
    parser.add_argument("--json", type=Path, default=None, help="write the rows to this JSON file")
    parser.add_argument("--overwrite", action="store_true", help="allow --json to replace an existing file")
    args = parser.parse_args(argv)
    if args.n_starts < 1:
        parser.error(f"--n-starts must be >= 1, got {args.n_starts}")
    if args.json is not None and args.json.exists() and not args.overwrite:
        parser.error(f"{args.json} exists; pass --overwrite to replace it")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    env_kwargs = {"physics": args.physics}
    if args.physics == "pybullet":
        env_kwargs["physics_kwargs"] = {"preset": args.preset, "seed": args.seed}
    policy = BASELINES[args.baseline](gym.make(args.env, **env_kwargs))
    config = ProtocolConfig(n_starts=args.n_starts, yaw0_deg=tuple(args.yaw0), duration_s=args.duration, seed=args.seed)
    rows = run_protocol(policy, TASK_OF_ENV[args.env], config, env_kwargs=env_kwargs)
    physics = args.physics if args.physics == "ode" else f"pybullet {args.preset}"
    print(format_table(rows, f"{args.baseline} ({args.env}, {physics})"))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        record = {"method": args.baseline, "env": args.env, "physics": physics, "rows": [r.to_dict() for r in rows]}
        args.json.write_text(json.dumps(record, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
