"""How a learned MARL policy holds the goal once it is there: from rest on the goal, for 20 s.

The protocol starts 0.5-1 m off and averages the whole episode, so a final model that reaches the
goal and then loses it looks like a mere offset. Here each model starts at rest on the goal (level,
heading on goal, nominal parameters, the run's own env_kwargs) and flies on:

- ``hold``: ||e_x|| over 10-20 s (rms and peak [cm]), the peak speed, and the integral observation
  I_x it has built up; once as flown and once with the yaw moment M3 held at 0 (the same numbers
  mean the translation loop alone does it);
- ``gains``: the translation agent's tau_1 at the goal and its gains d tau_1 / d e_y [1/m] and
  d tau_1 / d v_y [1/(m/s)] by central differences (+-2 cm, +-2 cm/s), Kd/Kp [s] the damping time;
  the same position gain per axis, of the channel that moves the vehicle along it (tau_2 for x,
  tau_1 for y, f for z), and the whole joint action at the goal;
- ``noisy``: mean ||e_x|| over 5-20 s of 16 vehicles when N(0, sigma), clipped to +-0.5, is added to
  every action each step, as TD3's target smoothing (sigma 0.2) evaluates the policy.

    python benchmarks/hover_hold.py RUN_DIR --which final final_raw best_protocol --json out.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch as th

from steady_state import MODELS, Run, load_run, write_rows
from sb3_quadmarl.envs.vec_env import QuadrotorVecEnv

YAW = 4  # M3 in the MARL joint action (f, tau_1, tau_2, tau_3, M3)
TAU1 = 1
AXIS_CHANNELS = {"x": 2, "y": TAU1, "z": 0}  # the joint action's channel that moves the vehicle along each axis


def _at_rest(run: Run, n: int, x: np.ndarray | None = None, v: np.ndarray | None = None) -> tuple[QuadrotorVecEnv, np.ndarray]:
    """n vehicles level and heading on the goal, at positions x (n, 3) with velocities v (n, 3); both 0 if left out."""
    env = QuadrotorVecEnv(run.task, n, max_episode_steps=10**9, **run.env_kwargs)
    x = np.zeros((n, 3)) if x is None else x
    v = np.zeros((n, 3)) if v is None else v
    env.set_options([{"state": {"x": x[k], "v": v[k], "R": np.eye(3), "W": np.zeros(3)},
                      "goal": {"x": np.zeros(3), "b1": np.array([1.0, 0.0, 0.0])}} for k in range(n)])
    return env, env.reset()


def hold(run: Run, seconds: float = 20.0, yaw_off: bool = False) -> dict:
    env, obs = _at_rest(run, 1)
    steps, tail = int(seconds / env.config.dt), int(10.0 / env.config.dt)
    ex, speed = [], []
    for t in range(steps):
        action, _ = run.model.predict(obs, deterministic=True)
        if yaw_off:
            action[:, YAW] = 0.0
        obs, _, dones, _ = env.step(action)
        if dones.any():
            return {"crashed_s": (t + 1) * env.config.dt}
        if t >= steps - tail:
            ex.append(np.linalg.norm(env.core.true_err.e_x[0]))
            speed.append(np.linalg.norm(env.core.true_err.e_v[0]))
    ex = np.array(ex)
    return {"rms_cm": 100 * float(np.sqrt(np.mean(ex**2))), "peak_cm": 100 * float(ex.max()),
            "peak_speed_cm_s": 100 * float(max(speed)), "I_x_m_s": env.core.true_err.I_x[0].round(3).tolist()}


def gains(run: Run, h: float = 0.02) -> dict:
    ey = np.array([0.0, 1.0, 0.0])
    # on the goal; +-h along x, y, z; +-h/s along y
    env, obs = _at_rest(run, 9, x=np.vstack([np.zeros(3), h * np.eye(3), -h * np.eye(3), np.zeros((2, 3))]),
                        v=np.vstack([np.zeros((7, 3)), h * ey, -h * ey]))
    a, _ = run.model.predict(obs, deterministic=True)
    kp = {axis: float((a[1 + k, channel] - a[4 + k, channel]) / (2 * h)) for k, (axis, channel) in enumerate(AXIS_CHANNELS.items())}
    kd = float((a[7, TAU1] - a[8, TAU1]) / (2 * h))
    return {"tau1_at_goal": float(a[0, TAU1]), "Kp_per_m": kp["y"], "Kd_per_m_s": kd, "Kd_over_Kp_s": kd / kp["y"],
            "action_at_goal": a[0].round(4).tolist(), "Kp_per_m_by_axis": kp}


def noisy(run: Run, sigmas: tuple[float, ...] = (0.0, 0.1, 0.2, 0.3), n: int = 16, seconds: float = 20.0) -> dict:
    rng, out = np.random.default_rng(0), {}
    for sigma in sigmas:
        env, obs = _at_rest(run, n)
        errs = []
        for t in range(int(seconds / env.config.dt)):
            action, _ = run.model.predict(obs, deterministic=True)
            action = np.clip(action + np.clip(sigma * rng.standard_normal(action.shape), -0.5, 0.5), -1.0, 1.0)
            obs, _, _, _ = env.step(action)
            if t * env.config.dt >= 5.0:
                errs.append(np.linalg.norm(env.core.true_err.e_x, axis=1))
        out[f"{sigma:g}"] = 100 * float(np.mean(errs))
    return {"mean_ex_cm_by_sigma": out}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dirs", nargs="+", type=Path, help="CTDE/DTDE run folders of benchmarks/reproduce.py")
    p.add_argument("--which", nargs="+", default=["final", "best_protocol"], choices=MODELS)
    p.add_argument("--no-noise", action="store_true", help="skip the noisy hover (the slowest part)")
    p.add_argument("--json", type=Path, default=None, help="write all rows here")
    args = p.parse_args()
    th.set_num_threads(1)
    rows = []
    for run_dir in args.run_dirs:
        for which in args.which:
            run = load_run(run_dir, which)
            if run.task != "marl":
                raise SystemExit(f"{run_dir}: hover_hold reads the MARL joint action; this run's task is {run.task!r}")
            row = {"run": str(run_dir), "which": which, "hold": hold(run), "hold_yaw_off": hold(run, yaw_off=True), **gains(run)}
            if not args.no_noise:
                row.update(noisy(run))
            print(json.dumps(row), flush=True)
            rows.append(row)
            write_rows(args.json, rows)  # after every row, so that a run cut short keeps what it measured


if __name__ == "__main__":
    main()
