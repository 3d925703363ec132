"""Where a protocol mean comes from: e_x and e_b1 of the protocol's flights split by time window.

The protocol's figures are whole-episode means over 7 s (docs/envs.md), so a slow turn in the
first second and a small offset held for six count alike. This flies the same 100 starts
(training env, no noise, no domain randomization) and splits each mean into the share of every
window, mean-in-window x width / 7 s: the shares add up to the protocol's figure. It also gives
the mean |M3| in each window, and what each agent earns: its reward summed over the window
(mean over starts) and its return discounted from the start, under the reward the runs were
trained on. A policy that turns slower than the geometric controller and earns more of the yaw
reward is where the reward puts the optimum; one that earns less has not learned it. Models are
reproduce.py runs; ``geometric`` is the geometric controller, the reference the paper's targets
sit just above, and ``released`` the authors' released CTDE actors (benchmarks/released_actor.py),
both flown with the env options (so the reward) of the first run named in the call.

    python benchmarks/error_budget.py geometric R/arm/ctde_seed0 --which final --json out.json
    python benchmarks/error_budget.py geometric R/arm/ctde_seed0 --env-kwargs k_W3:0.1   # rescored under another reward
    python benchmarks/error_budget.py R/arm/ctde_seed0 --yaw0 150 --env-kwargs motor_time_constant:0.03   # on motors that lag 30 ms
    python benchmarks/error_budget.py R/arm/ctde_seed0 --mask-integral-after 2   # the actors fed e_Ix = e_Ib1 = 0 from 2 s on

With ``--mask-integral-after S`` each run is flown twice, as trained and with the integral
observations (e_Ix, e_Ib1) fed as 0 from S seconds on: a held offset that vanishes then is the
integrals' memory of the start's transient (windup), not a bias of the actor.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch as th

from released_actor import DEFAULT_MIRROR, ReleasedCTDE, read_weights
from steady_state import MODELS, load_run, parse_marl_args, write_rows
from sb3_quadmarl.controllers import GeometricController
from sb3_quadmarl.envs.vec_env import QuadrotorVecEnv
from sb3_quadmarl.evaluation.protocol import ProtocolConfig, run_protocol
from sb3_quadmarl.zoo import CheckedStoreDict

WINDOWS_S = (0.0, 0.25, 0.5, 1.0, 2.0, 7.0)


class IntegralMasked:
    """``policy`` fed observation ``columns`` as 0 from its ``after_steps``-th call on (the
    protocol flies every start at once, one call per control step); one protocol flight each."""

    def __init__(self, policy, columns: list[int], after_steps: int) -> None:
        self.policy, self.columns, self.after_steps, self.calls = policy, columns, after_steps, 0

    def predict(self, observation: np.ndarray, state=None, episode_start=None, deterministic: bool = True):
        if self.calls >= self.after_steps:
            observation = observation.copy()
            observation[:, self.columns] = 0.0
        self.calls += 1
        return self.policy.predict(observation, state, episode_start, deterministic)


def budget(policy, env_kwargs: dict, yaw0_deg: float = 30.0, windows: tuple[float, ...] = WINDOWS_S, gamma: float = 0.99,
           overrides: dict | None = None) -> dict:
    """Whole-flight means and each window's share of them for ``policy`` on the MARL protocol
    (``run_protocol``, whose per-step errors it reads through ``on_step``).

    :param policy: anything with SB3's ``predict``. :param env_kwargs: the run's env options
        (domain randomization is forced off, as in the protocol). :param yaw0_deg: the initial
        heading error. :param windows: window edges [s], from 0 to the protocol's duration.
        :param gamma: the discount of the returns (the model's own). :param overrides: env options
        laid over the protocol's env, training-only ones included (``motor_time_constant``).
    """
    config = ProtocolConfig(yaw0_deg=(yaw0_deg,))
    if windows[0] != 0.0 or not np.isclose(windows[-1], config.duration_s):
        raise ValueError(f"windows must run from 0 to the protocol's {config.duration_s} s, got {windows}")
    ex, eb1, m3, rewards = [], [], [], []

    def record(yaw0, t, action, ex_t, eb1_t, rewards_t):
        ex.append(ex_t.copy()), eb1.append(eb1_t.copy()), m3.append(np.abs(action[:, 4])), rewards.append(rewards_t)

    (row,) = run_protocol(policy, "marl", config, env_kwargs, on_step=record, overrides=overrides)
    if row.crashes:
        raise RuntimeError(f"{row.crashes} of {config.n_starts} starts crashed: the shares would mix crashed flights in")
    ex, eb1, m3, rewards = np.array(ex), np.array(eb1), np.array(m3), np.array(rewards).mean(axis=1)  # rewards: (steps, agents)
    steps = len(ex)
    t = (np.arange(steps) + 1) * config.duration_s / steps
    rows = []
    for lo, hi in zip(windows[:-1], windows[1:]):
        m = (t > lo) & (t <= hi + 1e-9)
        share = m.sum() / steps
        rows.append({"window_s": [lo, hi], "ex_cm": float(100 * ex[m].mean()), "ex_share_cm": float(100 * ex[m].mean() * share),
                     "eb1_deg": float(np.rad2deg(eb1[m].mean())), "eb1_share_deg": float(np.rad2deg(eb1[m].mean()) * share),
                     "abs_M3": float(m3[m].mean()), "reward_sum": rewards[m].sum(axis=0).tolist()})
    discounted = (gamma ** np.arange(steps))[:, None] * rewards
    return {"yaw0_deg": yaw0_deg, "ex_cm": row.ex_cm, "eb1_deg": row.eb1_deg, "gamma": gamma,
            "discounted_return": discounted.sum(axis=0).tolist(), "windows": rows}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="MARL run folders of benchmarks/reproduce.py, 'geometric' or 'released'")
    p.add_argument("--which", choices=MODELS, default="final")
    p.add_argument("--yaw0", type=float, default=30.0, help="initial heading error [deg]")
    p.add_argument("--gamma", type=float, default=None, help="discount of the returns (default: each model's own; 0.99 for geometric or released alone)")
    p.add_argument("--env-kwargs", nargs="+", action=CheckedStoreDict, default={}, metavar="KEY:VALUE",
                   help="env options laid over every flight's, as train.py's: k_W3:0.1 scores the same flights under another reward, "
                        "motor_time_constant:0.03 flies them on lagging motors")
    p.add_argument("--mask-integral-after", type=float, default=None, metavar="S",
                   help="also fly each run with e_Ix and e_Ib1 fed as 0 from S seconds on (the integrals' memory of the transient)")
    p.add_argument("--gym-rotor", type=Path, default=DEFAULT_MIRROR, help="the gym-rotor repository 'released' reads its actors from")
    p.add_argument("--json", type=Path, default=None, help="write all rows here")
    args = parse_marl_args(p, "error_budget.py")
    if args.mask_integral_after is not None and not 0.0 <= args.mask_integral_after <= ProtocolConfig().duration_s:
        raise SystemExit(f"error_budget.py: error: --mask-integral-after is a time within the protocol's {ProtocolConfig().duration_s} s, "
                         f"got {args.mask_integral_after}")
    if args.gamma is not None and not 0.0 <= args.gamma <= 1.0:
        raise SystemExit(f"error_budget.py: error: --gamma is a discount in [0, 1], got {args.gamma}")
    overrides = args.env_kwargs
    th.set_num_threads(1)
    controllers = ("geometric", "released")  # not runs: flown as they are
    runs = {name: load_run(Path(name), args.which) for name in args.runs if name not in controllers}
    for name, run in runs.items():
        if run.task != "marl":
            raise SystemExit(f"error_budget.py: error: {name} is a {run.task} run; the budget splits M3, a MARL action")
    first = next(iter(runs.values()), None)
    rows = []
    flights = [(name, None) for name in args.runs]
    if args.mask_integral_after is not None:
        flights = [(name, mask) for name in args.runs for mask in ((None,) if name in controllers else (None, args.mask_integral_after))]
    for name, mask in flights:
        if name in controllers:
            env_kwargs, which, gamma = (first.env_kwargs if first else {}), None, (first.model.gamma if first else 0.99)
            env = QuadrotorVecEnv("marl", 1, **env_kwargs)
            policy = GeometricController(env) if name == "geometric" else ReleasedCTDE(read_weights(args.gym_rotor, None), env.config)
            env.close()
        else:
            run = runs[name]
            policy, env_kwargs, which, gamma = run.model, run.env_kwargs, args.which, run.model.gamma
        if mask is not None:
            env = QuadrotorVecEnv("marl", 1, **{**env_kwargs, **overrides})
            policy = IntegralMasked(policy, [*env.observation_columns["e_Ix"], *env.observation_columns["e_Ib1"]], int(round(mask / env.config.dt)))
            env.close()
        row = {"run": name, "which": which, "env_overrides": overrides, "integrals_zero_after_s": mask,
               **budget(policy, env_kwargs, args.yaw0, gamma=gamma if args.gamma is None else args.gamma, overrides=overrides)}
        print(f"{name} ({which or 'controller'}{'' if mask is None else f', e_Ix = e_Ib1 = 0 after {mask:g} s'}): e_x {row['ex_cm']:.2f} cm, e_b1 {row['eb1_deg']:.2f} deg, "
              f"discounted return per agent {np.round(row['discounted_return'], 2).tolist()} (gamma {row['gamma']})")
        for w in row["windows"]:
            print(f"  {w['window_s'][0]:4.2f}-{w['window_s'][1]:4.2f} s  e_x {w['ex_cm']:6.2f} cm (share {w['ex_share_cm']:5.2f})"
                  f"  e_b1 {w['eb1_deg']:6.2f} deg (share {w['eb1_share_deg']:5.2f})  |M3| {w['abs_M3']:.3f}"
                  f"  reward {np.round(w['reward_sum'], 2).tolist()}")
        rows.append(row)
    write_rows(args.json, rows)


if __name__ == "__main__":
    main()
