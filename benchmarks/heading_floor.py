#!/usr/bin/env python
"""How fast a model-based controller turns from the protocol's heading error, and what it costs
the position: the geometric controller with its position loop softened and a time-optimal yaw.

The issue's hardest target is PyBullet's 150 deg heading (16.0 deg, realistic preset). The stock
geometric controller turns there in about 20 deg: its position loop tilts the vehicle hard in the
first half second (20-30 deg in realistic PyBullet), which takes the motors' headroom the yaw moment,
the mixer's lowest priority, needs, and its linear heading law overshoots on 30 ms motors. This
sweeps two things on the MARL protocol (f, tau, M3 actions, as the CTDE actors fly):

- ``--position-scales s``: k_x and k_i times s, k_v times sqrt(s) (the same damping, the loop's
  bandwidth times sqrt(s)), so a softer position loop leaves the yaw more of the motors;
- ``--brakes b``: ``GeometricGains.yaw_brake`` at b times the motors' yaw acceleration at hover
  (``yaw_moment_scale / J3``; ``none``: the linear law), the commanded rate capped at
  sqrt(2 yaw_brake |e_b1|), which brakes late and stops on the heading;

at each ``--yaw-rate-gains`` k_wy (k_y scaled with it, the same heading bandwidth). Each setting is
flown through the protocol (``--starts`` starts at each ``--yaw0``) in the training env and in
realistic PyBullet, with the env options the precise recipes train with unless ``--env-kwargs``.
A setting that meets PyBullet's 10.1 cm / 16.0 deg at 150 deg says the target is not the
vehicle's floor; where it sits next to the learned policies says what is left to learn.

    python benchmarks/heading_floor.py --json docs/results/yaw_turn/heading_floor.json
    python benchmarks/heading_floor.py --starts 20 --position-scales 1 0.25 --brakes none 0.7   # a quick look
"""

from __future__ import annotations

import argparse
import itertools
import math
import time
from dataclasses import asdict, replace
from pathlib import Path

from steady_state import parse_marl_args, write_rows
from sb3_quadmarl.controllers import GeometricController, GeometricGains
from sb3_quadmarl.envs.config import evaluation_env_kwargs
from sb3_quadmarl.envs.vec_env import QuadrotorVecEnv
from sb3_quadmarl.evaluation.protocol import ProtocolConfig, run_protocol
from sb3_quadmarl.experiments.runs import protocol_kwargs
from sb3_quadmarl.zoo import CheckedStoreDict, load_config

RECIPE_CONFIG = Path(__file__).resolve().parents[1] / "zoo_configs" / "matd3_precise_150k_g97yaw.yml"


def floor_gains(position_scale: float, brake: float | None, k_wy: float, yaw_accel: float, base: GeometricGains = GeometricGains()) -> GeometricGains:
    """``base`` with its position loop scaled by ``position_scale`` (damping kept), the yaw-rate gain
    ``k_wy`` (k_y scaled with it) and ``yaw_brake = brake * yaw_accel`` (None: the linear law)."""
    if not position_scale > 0 or not k_wy > 0 or (brake is not None and not brake > 0):
        raise ValueError(f"position scale, yaw-rate gain and brake must be positive, got {position_scale}, {k_wy}, {brake}")
    return replace(base, k_x=base.k_x * position_scale, k_v=base.k_v * math.sqrt(position_scale), k_i=base.k_i * position_scale,
                   k_wy=k_wy, k_y=base.k_y * k_wy / base.k_wy, yaw_brake=None if brake is None else brake * yaw_accel)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--starts", type=int, default=100, help="protocol starts per heading")
    p.add_argument("--yaw0", type=float, nargs="+", default=[30.0, 150.0], help="initial heading errors [deg]")
    p.add_argument("--position-scales", type=float, nargs="+", default=[1.0, 0.5, 0.25, 0.1])
    p.add_argument("--brakes", nargs="+", default=["none", "0.5", "0.7", "0.85"],
                   help="yaw_brake as fractions of the motors' yaw acceleration at hover, or 'none'")
    p.add_argument("--yaw-rate-gains", type=float, nargs="+", default=[GeometricGains().k_wy, 0.6], help="k_wy [N m s/rad]")
    p.add_argument("--physics", nargs="+", choices=["ode", "pybullet"], default=["ode", "pybullet"])
    recipe_env = evaluation_env_kwargs(load_config(RECIPE_CONFIG, "QuadrotorMARL-v0").get("env_kwargs"))
    p.add_argument("--env-kwargs", nargs="+", action=CheckedStoreDict, default=recipe_env, metavar="KEY:VALUE",
                   help=f"the env options flown (default: those {RECIPE_CONFIG.name} evaluates with)")
    p.add_argument("--json", type=Path, default=None, help="write all rows here")
    args = parse_marl_args(p, "heading_floor.py")
    try:
        brakes = [None if b == "none" else float(b) for b in args.brakes]
    except ValueError:
        raise SystemExit(f"heading_floor.py: error: --brakes takes fractions > 0 or 'none', got {args.brakes}") from None
    if args.starts < 1:
        raise SystemExit(f"heading_floor.py: error: --starts must be at least 1, got {args.starts}")
    env = QuadrotorVecEnv("marl", 1, **args.env_kwargs)
    yaw_accel = env.config.yaw_moment_scale / env.config.nominal.J[2, 2]
    try:
        settings = [(s, b, k, floor_gains(s, b, k, yaw_accel)) for s, b, k in itertools.product(args.position_scales, brakes, args.yaw_rate_gains)]
    except ValueError as exc:
        raise SystemExit(f"heading_floor.py: error: {exc}") from exc
    config = ProtocolConfig(n_starts=args.starts, yaw0_deg=tuple(args.yaw0))
    rows = []
    for physics in args.physics:
        for scale, brake, k_wy, gains in settings:
            t0 = time.perf_counter()
            result = run_protocol(GeometricController(env, gains), "marl", config, env_kwargs=protocol_kwargs(physics, args.env_kwargs))
            row = {"physics": physics, "position_scale": scale, "brake": brake, "k_wy": k_wy, "yaw_accel": yaw_accel,
                   "gains": asdict(gains), "rows": [r.to_dict() for r in result], "wall_s": time.perf_counter() - t0}
            cells = "  ".join(f"{r.yaw0_deg:g} deg: {r.ex_cm:6.2f} cm / {r.eb1_deg:6.2f} deg ({r.crashes} crashes)" for r in result)
            print(f"{physics:8s} position x{scale:<5g} brake {'none' if brake is None else f'{brake:g}':>5s} k_wy {k_wy:.3f}  {cells}", flush=True)
            rows.append(row)
    env.close()
    write_rows(args.json, rows)


if __name__ == "__main__":
    main()
