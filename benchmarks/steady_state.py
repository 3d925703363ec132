"""Why a learned policy stops short of the goal: its fixed point, and what actor and critic see there.

Flies a trained model from the evaluation protocol's starts (psi0 = 30 deg, or ``--yaw0``; training env, no noise)
for longer than the protocol, then, at each start's final state o*:

- where it settled: e_x* (mean over the last 2 s), the spread of e_x* over the starts, how fast it
  still moves, and the integral observation e_Ix it has built up;
- the actor's translation action a(o*) and its bias at the goal, a(o* with e_x = e_Ix = 0) - a_bar;
  its gains d(a_f, tau_1, tau_2)/d(e_x) and /d(e_Ix) on the normalized scales (central
  differences; the four motor thrusts for SARL);
- the reward the offset costs: the translation agent's (or SARL's) per-step deficit at e_x*
  against e_x = 0, and that deficit over the discounted horizon, d / (1 - gamma), next to the
  critic's own uncertainty there, |Q1 - Q2|;
- whether the critic can lead the actor off that point: its action gradient dQ1/da against the
  policy's true one, measured by perturbing one step's action and flying on (3 starts); with
  ``--along``, the same comparison at earlier times of the flight, where the vehicle is still
  on its way.
- with ``--yaw`` (MARL), the same for the yaw agent's M3 at its settled heading (4 starts), and
  with ``--along`` also at those times of the turn; beside the critic's dQ1/dM3 that of its twins'
  mean, of the target critic and of the target's twins' mean, at the points' mirror images and the
  drive (c(o) - c(g o)) / 2 an equivariant yaw actor follows, and with ``--target-noise`` the
  true one of the policy flown on with TD3's target-smoothing noise (the Q its critic bootstraps).

A start that crashes within ``--seconds`` is counted (with its crash time) and left out of the
rest. The protocol flies 7 s; training episodes last 10 s. The env takes the run's own
``env_kwargs`` (from the zoo's saved config.yml) as an evaluation env takes them (domain
randomization and the training-only options off: ``envs.config.evaluation_env_kwargs``), so a run trained
with other rewards is measured against its own; the run need not be finished.

Example (a run of benchmarks/reproduce.py):
    python benchmarks/steady_state.py logs/reproduce/quick/ctde_seed0 --which best \
        --json docs/results/steady_state/ctde_seed0_best.json
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch as th

from sb3_quadmarl.callbacks import BEST_PROTOCOL_MODEL, RAW_FINAL_MODEL
from sb3_quadmarl.common.zoo_files import read_zoo_yaml, saved_zoo_file
from sb3_quadmarl.envs.config import evaluation_env_kwargs
from sb3_quadmarl.envs.observations import translation_layout, sarl_layout
from sb3_quadmarl.envs.rewards import sarl_reward, translation_reward
from sb3_quadmarl.envs.vec_env import QuadrotorVecEnv
from sb3_quadmarl.evaluation.protocol import ProtocolConfig, protocol_starts
from sb3_quadmarl.experiments.runs import CHECKPOINT
from sb3_quadmarl.zoo import OUR_ALGOS, TASK_OF_ENV, ConfigError, check_env_kwargs


@dataclass
class Run:
    """A trained model, its task and the env options it was trained with."""

    model: Any
    task: str
    env_kwargs: dict
    yaw0_deg: float = 30.0  # the protocol's initial heading error the flights start from


def _zoo_saved(run_dir: Path, name: str) -> dict:
    """args.yml / config.yml that rl_zoo3 saved next to the run."""
    try:
        return read_zoo_yaml(saved_zoo_file(run_dir, name))
    except (FileNotFoundError, ValueError) as exc:
        raise SystemExit(f"steady_state.py: error: {exc}") from exc


MODELS = ("final", "final_raw", "best", "best_protocol")  # what load_run can read


def load_run(run_dir: Path, which: str) -> Run:
    """The final (or latest checkpoint), raw final (before ActorAveragingCallback's swap), best-return
    or best-protocol model of a reproduce.py run."""
    args = _zoo_saved(run_dir, "args.yml")
    env_kwargs = evaluation_env_kwargs(_zoo_saved(run_dir, "config.yml").get("env_kwargs"))
    if which == "best":
        path = run_dir / "best_model.zip"
    elif which == "best_protocol":
        path = run_dir / BEST_PROTOCOL_MODEL
    elif which == "final_raw":
        path = run_dir / RAW_FINAL_MODEL
    elif (run_dir / f"{args['env']}.zip").exists():
        path = run_dir / f"{args['env']}.zip"
    else:
        path = run_dir / CHECKPOINT / "model.zip"
    if not path.exists():
        raise SystemExit(f"no {which} model in {run_dir}: {path} does not exist")
    return Run(OUR_ALGOS[args["algo"]].load(path, device="cpu"), TASK_OF_ENV[args["env"]], env_kwargs)


def fly(run: Run, n_starts: int, seconds: float, copies_of: int | None = None) -> tuple[QuadrotorVecEnv, np.ndarray, np.ndarray, np.ndarray]:
    """Observations at the end, e_x over the last 2 s (steps, n, 3) and each start's crash time
    [s] (NaN if it stayed up). With ``copies_of=k``, every vehicle flies the protocol's start k."""
    model = run.model
    env = QuadrotorVecEnv(run.task, n_starts, max_episode_steps=10**9, **run.env_kwargs)
    starts = protocol_starts(ProtocolConfig(n_starts=max(n_starts, (copies_of or 0) + 1), yaw0_deg=(run.yaw0_deg,)), run.yaw0_deg)
    env.set_options([starts[copies_of]] * n_starts if copies_of is not None else starts[:n_starts])
    obs = env.reset()
    steps, tail = int(seconds / env.config.dt), int(2.0 / env.config.dt)
    alive = np.ones(n_starts, dtype=bool)
    crash_s = np.full(n_starts, np.nan)
    ex_tail = np.zeros((tail, n_starts, 3))
    for t in range(steps):
        action, _ = model.predict(obs, deterministic=True)
        obs, _, dones, _ = env.step(action)
        crash_s[alive & dones] = (t + 1) * env.config.dt
        alive &= ~dones
        if t >= steps - tail:
            ex_tail[t - (steps - tail)] = env.core.true_err.e_x
    return env, obs, ex_tail, crash_s


def actor(model, obs: np.ndarray) -> np.ndarray:
    with th.no_grad():
        return model.actor(th.as_tensor(obs, dtype=th.float32)).numpy()


def discount(model, agent: int = 0) -> float:
    """The discount agent ``agent``'s critic learns with: MATD3's ``agent_gamma`` where set, else ``gamma``."""
    return model.agent_gammas()[agent] if hasattr(model, "agent_gammas") else model.gamma


def agent_q(model, obs: np.ndarray, act: np.ndarray, agent: int = 0, critic: str = "critic",
            twin_mean: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(Q1, Q2) of MATD3 agent ``agent`` (0: translation, 1: yaw) or of SARL's single agent,
    (2, n), and dQ1/da, (n, action_dim); ``critic="critic_target"`` reads the target critic (the
    Polyak average of the critic), ``twin_mean`` differentiates the twins' mean instead of Q1."""
    a = th.as_tensor(act, dtype=th.float32).requires_grad_(True)
    q = getattr(model, critic)(th.as_tensor(obs, dtype=th.float32), a)
    q = th.stack(q) if isinstance(q, tuple) else q[agent]
    (grad,) = th.autograd.grad((q[:2].mean(0) if twin_mean else q[0]).sum(), a)
    return q[:2, :, 0].detach().numpy(), grad.numpy()


def rollout_action_gradient(run: Run, start: int, seconds: float, eps: float = 0.05, horizon: int = 1000,
                            agent: int = 0, dims: tuple[int, ...] = (0, 1, 2, 3), noise_std: float = 0.0,
                            noise_clip: float = 0.5, draws: int = 8, seed: int = 0) -> tuple[np.ndarray, np.ndarray, float, float]:
    """The true dQ1/da of the policy at its settled state o* after ``seconds`` from protocol start
    ``start``, by central differences over rollouts: action component j of ``dims`` is changed
    by +-eps for one step, then the policy flies on; Q is the discounted return of agent
    ``agent``'s reward over ``horizon`` steps. The defaults are the translation (or SARL) agent's
    four components; ``agent=1, dims=(4,)`` the yaw agent's M3. With ``noise_std``, the policy
    flies on with TD3's target-smoothing noise on every action, clip(N(0, noise_std), +-noise_clip),
    the Q its critic's bootstrap targets: the mean over ``draws`` noise sequences, each shared by
    the +-eps pair. Returns (true gradient, the critic's), each (len(dims),), ||e_x(o*)|| [cm] and
    |e_b1(o*)| [deg]."""
    n_dirs, model = len(dims), run.model
    draws = draws if noise_std else 1
    width = 2 * n_dirs + 1  # copies per draw: unperturbed, then +eps / -eps for each component
    env, obs, _, crash_s = fly(run, width * draws, seconds, copies_of=start)
    if not np.isnan(crash_s).all():
        raise RuntimeError(f"start {start} crashed before {seconds} s")
    dist_cm = 100 * float(np.linalg.norm(env.core.true_err.e_x[0]))
    heading_deg = float(np.rad2deg(abs(env.core.true_err.e_b1[0])))
    action = actor(model, obs)
    _, critic_grad = agent_q(model, obs[:1], action[:1], agent)
    for j, d in enumerate(dims):
        action[1 + 2 * j :: width, d] += eps
        action[2 + 2 * j :: width, d] -= eps
    rng = np.random.default_rng(seed)
    ret = np.zeros(len(obs))
    for t in range(horizon):
        obs, _, agent_rewards, crashed = env.core.step(np.clip(action, -1.0, 1.0))
        if crashed.any():
            raise RuntimeError(f"a perturbed rollout from start {start} crashed")
        ret += discount(model, agent)**t * agent_rewards[:, agent]
        action = actor(model, obs.astype(np.float32))
        if noise_std:
            action += np.repeat(np.clip(noise_std * rng.standard_normal((draws, action.shape[1])), -noise_clip, noise_clip), width, axis=0)
    ret = ret.reshape(draws, width)
    true_grad = np.array([np.mean(ret[:, 1 + 2 * j] - ret[:, 2 + 2 * j]) / (2 * eps) for j in range(n_dirs)])
    return true_grad, critic_grad[0, list(dims)], dist_cm, heading_deg


def gradients_at(run: Run, seconds: float, starts, limit: int | None = None, **agent) -> list[dict]:
    """:func:`rollout_action_gradient` (``agent`` and ``dims`` passed on) from each of ``starts``
    whose flights stay up, at most ``limit`` of them: {"start", "ex_cm", "eb1_deg", "true", "critic",
    "cosine"} each (for one component the cosine is the agreement in sign, +-1)."""
    out = []
    for k in starts:
        try:
            true_g, critic_g, dist_cm, heading_deg = rollout_action_gradient(run, int(k), seconds, **agent)
        except RuntimeError:
            continue
        cosine = float(true_g @ critic_g / (np.linalg.norm(true_g) * np.linalg.norm(critic_g)))
        out.append({"start": int(k), "ex_cm": dist_cm, "eb1_deg": heading_deg, "true": true_g, "critic": critic_g, "cosine": cosine})
        if limit is not None and len(out) == limit:
            break
    return out


def mirror_drive(model, obs: np.ndarray, act: np.ndarray) -> dict:
    """The critic's dQ1/dM3 at the mirror images (g o, g a) of the points (the mirror that holds
    for every agent, through the b1d-e3 plane: e_b1 and M3 change sign) and the drive
    (c(o) - c(g o)) / 2: what an equivariant yaw actor (M3(g o) = -M3(o)) trained on a batch
    that holds both images (``mirror_batch``) follows. A critic invariant under g, as the true Q
    is, has c(g o) = -c(o) and a drive of c(o); the part of c it shares with its mirror cancels
    in the actor. Empty for a model without such a mirror."""
    mirrors = getattr(model, "_joint_mirrors", None)
    if not mirrors:
        return {}
    g = mirrors[0]
    with th.no_grad():
        g_obs = g.obs(th.as_tensor(obs, dtype=th.float32)).numpy()
        g_act = g.action(th.as_tensor(act, dtype=th.float32)).numpy()
    c, c_mirror = agent_q(model, obs, act, 1)[1][:, 4], agent_q(model, g_obs, g_act, 1)[1][:, 4]
    return {"mirror_dq_dM3": c_mirror.astype(float).round(4).tolist(), "drive_dq_dM3": ((c - c_mirror) / 2).astype(float).round(4).tolist()}


def yaw_gradients(run: Run, seconds: float, n_starts: int = 4, target_noise: float = 0.0) -> dict:
    """The yaw agent's dQ/dM3 at its settled heading, the critic's against the true one, from
    the first ``n_starts`` protocol starts, with its M3 there and its twins' gap; also the
    dQ/dM3 of the twins' mean, of the target critic and of its twins' mean, the critic's at the
    points' mirror images and the drive an equivariant yaw actor follows (:func:`mirror_drive`),
    and with ``target_noise`` the true one of the policy flown on with TD3's target-smoothing noise."""
    g = gradients_at(run, seconds, range(n_starts), agent=1, dims=(4,))
    _, obs, _, _ = fly(run, n_starts, seconds)
    action = actor(run.model, obs)
    q, _ = agent_q(run.model, obs, action, agent=1)
    kept = [r["start"] for r in g]  # the starts whose flights stayed up
    other = {f"{name}_dq_dM3": agent_q(run.model, obs[kept], action[kept], 1, critic, mean)[1][:, 4].astype(float).round(4).tolist()
             for name, critic, mean in (("twin_mean", "critic", True), ("target", "critic_target", False), ("target_twin_mean", "critic_target", True))}
    other.update(mirror_drive(run.model, obs[kept], action[kept]))
    noisy = {}
    if target_noise:  # the true dQ/dM3 of the policy flown on with TD3's target-smoothing noise
        noise = dict(noise_std=target_noise, noise_clip=run.model.target_noise_clip)  # clipped as the model's targets
        noisy["true_noisy_dq_dM3"] = [round(float(rollout_action_gradient(run, k, seconds, agent=1, dims=(4,), **noise)[0][0]), 4) for k in kept]
    return {"eb1_deg": [round(r["eb1_deg"], 3) for r in g], "true_dq_dM3": [round(float(r["true"][0]), 4) for r in g],
            "critic_dq_dM3": [round(float(r["critic"][0]), 4) for r in g], "sign_agrees": [r["cosine"] > 0 for r in g],
            **other, **noisy,
            "M3": action[:, 4].round(4).tolist(), "q_twin_gap": float(np.abs(q[0] - q[1]).mean()),
            # L_M's per-sample pull on M3 toward 0, 2 lambda_M,yaw M3 (one action component): the
            # dQ/dM3 the critic must show for the actor to hold this M3
            "lm_dq_dM3": (2 * _lambda_m(run.model, 1) * action[:, 4]).round(4).tolist()}


def gradients_along_flight(run: Run, times: list[float], n_starts: int = 4) -> list[dict]:
    """The critic's against the true dQ1/da at several times of the flight (transient to settled),
    from the first ``n_starts`` protocol starts that stay up."""
    rows = []
    for seconds in times:
        g = gradients_at(run, seconds, range(n_starts))
        rows.append({"seconds": seconds, "ex_cm": [r["ex_cm"] for r in g], "true_norm": [float(np.linalg.norm(r["true"])) for r in g],
                     "critic_norm": [float(np.linalg.norm(r["critic"])) for r in g], "cosine": [r["cosine"] for r in g]})
    return rows


def _lambda_m(model, agent: int = 0) -> float:
    lam = model.lambda_m
    return float(lam[agent] if isinstance(lam, (list, tuple)) else lam)


def gains(model, obs: np.ndarray, cols: slice, out: slice, eps: float = 0.02) -> np.ndarray:
    """d a[out] / d obs[cols] per start by central differences: (n, len(out), len(cols))."""
    n_in = cols.stop - cols.start
    jac = []
    for j in range(n_in):
        hi, lo = obs.copy(), obs.copy()
        hi[:, cols.start + j] += eps
        lo[:, cols.start + j] -= eps
        jac.append((actor(model, hi)[:, out] - actor(model, lo)[:, out]) / (2 * eps))
    return np.stack(jac, axis=-1)


def analyse(run: Run, n_starts: int = 20, seconds: float = 20.0) -> dict:
    model, task = run.model, run.task
    env, obs, ex_tail, crash_s = fly(run, n_starts, seconds)
    alive = np.isnan(crash_s)
    cfg = env.config
    layout = translation_layout(cfg) if task == "marl" else sarl_layout(cfg)
    weights = translation_reward(cfg) if task == "marl" else sarl_reward(cfg)
    sl = layout.slices()
    obs, ex_tail = obs[alive], ex_tail[:, alive]
    crashes = {"crashed": int((~alive).sum()), "crash_s_median": float(np.nanmedian(crash_s)) if (~alive).any() else None}
    if not alive.any():
        return {"n_starts": n_starts, "seconds": seconds, **crashes}
    ex_star = ex_tail.mean(axis=0)  # (n, 3) [m]
    drift = np.linalg.norm(ex_tail[-1] - ex_tail[0], axis=1) / 2.0  # [m/s]
    nominal = env.nominal_action
    a_star = actor(model, obs)
    at_goal = obs.copy()
    at_goal[:, sl["e_x"]] = 0.0
    at_goal[:, sl["e_Ix"]] = 0.0
    bias = actor(model, at_goal) - nominal
    # MARL: (a_f, tau_1, tau_2); tau_3 lies along b3 when level and moves nothing.
    # SARL: the four motor thrusts.
    out = slice(0, 3) if task == "marl" else slice(0, 4)
    k_x = gains(model, obs, sl["e_x"], out)
    k_i = gains(model, obs, sl["e_Ix"], out)
    e = ex_star / cfg.x_lim
    deficit = (cfg.k_x * np.sum(e**2, axis=1) + cfg.k_x_abs * np.abs(e).sum(axis=1)) / weights.worst  # per step, in [0, 1]
    q, dq_da = agent_q(model, obs, a_star)
    e_ix = obs[:, sl["e_Ix"]]
    grads = gradients_at(run, seconds, np.flatnonzero(alive)[:6], limit=3)
    dq_da_norm = float(np.linalg.norm(dq_da[:, out], axis=1).mean())
    return {
        "n_starts": n_starts,
        "seconds": seconds,
        "true_dq_da": [g["true"].round(4).tolist() for g in grads],
        "critic_dq_da": [g["critic"].round(4).tolist() for g in grads],
        "critic_true_gradient_cosine": [g["cosine"] for g in grads],
        **crashes,
        "ex_star_cm_mean": (100 * ex_star.mean(axis=0)).round(2).tolist(),
        "ex_star_norm_cm": float(100 * np.linalg.norm(ex_star, axis=1).mean()),
        "ex_star_spread_cm": float(100 * np.linalg.norm(ex_star - ex_star.mean(axis=0), axis=1).mean()),
        "drift_cm_per_s": float(100 * drift.mean()),
        "e_Ix_obs_norm": float(np.linalg.norm(e_ix, axis=1).mean()),
        "action_minus_nominal_norm": float(np.linalg.norm(a_star[:, out] - nominal[out], axis=1).mean()),
        "bias_at_goal": bias[:, out].mean(axis=0).round(4).tolist(),
        "bias_at_goal_norm": float(np.linalg.norm(bias[:, out], axis=1).mean()),
        "gain_e_x_norm": float(np.linalg.norm(k_x, axis=(1, 2)).mean()),
        "gain_e_Ix_norm": float(np.linalg.norm(k_i, axis=(1, 2)).mean()),
        "reward_deficit_per_step": float(deficit.mean()),
        "discounted_deficit": float(deficit.mean() / (1.0 - discount(model))),
        "q1": float(q[0].mean()),
        "q_twin_gap": float(np.abs(q[0] - q[1]).mean()),
        "dq1_da_norm": dq_da_norm,
        # L_M's per-sample gradient, 2 lambda_M (a - a_bar) / n_a (n_a = 4 for the translation
        # agent and for SARL), balances dQ/da at this distance from a_bar
        "lm_balanced_deviation": dq_da_norm * 4 / (2 * _lambda_m(model)),
    }


def parse_marl_args(p: argparse.ArgumentParser, prog: str) -> argparse.Namespace:
    """``p``'s arguments with its ``--env-kwargs`` checked as the MARL env's options (train.py's
    check); a malformed or unknown one exits naming ``prog``."""
    try:
        args = p.parse_args()
        check_env_kwargs("QuadrotorMARL-v0", args.env_kwargs, "--env-kwargs")
    except ConfigError as exc:
        raise SystemExit(f"{prog}: error: {exc}") from exc
    return args


def write_rows(path: Path | None, rows: list[dict]) -> None:
    """The diagnostics' rows as one JSON list at ``path`` (its folder made), when one is given."""
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(rows, indent=1))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dirs", nargs="+", type=Path, help="run folders of benchmarks/reproduce.py (finished or checkpointed)")
    p.add_argument("--which", choices=MODELS, default="best")
    p.add_argument("--starts", type=int, default=20)
    p.add_argument("--seconds", type=float, default=20.0, help="flight time (the protocol flies 7 s)")
    p.add_argument("--along", type=float, nargs="*", default=[], help="also compare the gradients at these flight times [s]")
    p.add_argument("--yaw", action="store_true", help="also the yaw agent's dQ/dM3 at its settled heading (MARL)")
    p.add_argument("--yaw0", type=float, default=30.0, help="the protocol's initial heading error [deg] to fly from (30 or 150)")
    p.add_argument("--target-noise", type=float, default=0.0,
                   help="with --yaw, also the true dQ/dM3 when the policy flies on with this target-smoothing noise (TD3: 0.2)")
    p.add_argument("--json", type=Path, default=None, help="write all rows here")
    args = p.parse_args()
    if args.target_noise < 0:
        p.error(f"--target-noise must be >= 0 (a standard deviation), got {args.target_noise}")
    th.set_num_threads(1)
    rows = []
    for run_dir in args.run_dirs:
        run = replace(load_run(run_dir, args.which), yaw0_deg=args.yaw0)
        row = {"run": str(run_dir), "which": args.which, "yaw0_deg": args.yaw0, **analyse(run, args.starts, args.seconds)}
        if args.along:
            row["along_flight"] = gradients_along_flight(run, args.along)
        if args.yaw and run.task == "marl":
            row["yaw"] = yaw_gradients(run, args.seconds, target_noise=args.target_noise)
            if args.along:
                row["yaw_along_flight"] = [{"seconds": t, **yaw_gradients(run, t, target_noise=args.target_noise)} for t in args.along]
        print(json.dumps(row), flush=True)
        rows.append(row)
    write_rows(args.json, rows)


if __name__ == "__main__":
    main()
