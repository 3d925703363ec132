"""The evaluation protocol of every method: 100 seeded starts in a 0.5 m cube around the goal, at
rest and level, heading error psi0 against b1d; 7 s at 200 Hz; no domain randomization."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from sb3_quadmarl import validation
from sb3_quadmarl.dynamics.so3 import rotation_z
from sb3_quadmarl.envs.config import evaluation_env_kwargs
from sb3_quadmarl.envs.vec_env import QuadrotorVecEnv
from sb3_quadmarl.evaluation.metrics import caps_smoothness


class Predictor(Protocol):
    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None, deterministic: bool = True): ...


@dataclass(frozen=True)
class ProtocolConfig:
    """The protocol's settings.

    :param n_starts: starts per psi0. :param yaw0_deg: initial heading errors [deg].
    :param duration_s: episode length [s]. :param cube: edge of the start cube [m].
    :param seed: seed of the starts, of the random restarts that follow a crash (whose sensor noise
        PyBullet draws from the stream every start shares), and of that noise unless ``physics_kwargs`` names one.
    :param goal_x: goal position x_d [m]; the start cube is centred on it.
    :param goal_heading_deg: commanded heading b1d about e3 from e1 [deg]; psi0 is measured from it.
    """

    n_starts: int = 100
    yaw0_deg: tuple[float, ...] = (30.0, 150.0)
    duration_s: float = 7.0
    cube: float = 0.5
    seed: int = 0
    goal_x: tuple[float, float, float] = (0.0, 0.0, 0.0)
    goal_heading_deg: float = 0.0

    def __post_init__(self) -> None:
        validation.check_fields("protocol", self)


@dataclass
class ProtocolRow:
    """Result for one psi0, means over all flown steps of all starts: ex_cm (||e_x|| [cm]), eb1_deg
    (|e_b1| [deg]), crashes, smoothness (CAPS Sm of the thrusts scaled to [-1, 1]), thrust_rate_N
    (mean |dT| [N]); ex_final_cm, eb1_final_deg at the last step over the survivors (None if none);
    trajectory (``record_start``): t, e_x, R, e_b1, thrusts per flown step and crash_t;
    per_start (``per_start``): per start, in start order, ex_cm and eb1_deg (means over its flown
    steps), steps (flown), crashed, ex_final_cm and eb1_final_deg (None where it crashed).
    """

    yaw0_deg: float
    ex_cm: float
    eb1_deg: float
    crashes: int
    n_starts: int
    smoothness: float
    thrust_rate_N: float
    ex_final_cm: float | None = None
    eb1_final_deg: float | None = None
    trajectory: dict[str, list] | None = field(default=None, repr=False)
    per_start: dict[str, list] | None = field(default=None, repr=False)

    def to_dict(self, with_trajectory: bool = False) -> dict:
        """The row as a dict: the trajectory only ``with_trajectory``, the per-start values where recorded."""
        d = asdict(self)
        if not with_trajectory:
            d.pop("trajectory")
        if d["per_start"] is None:
            d.pop("per_start")
        return d


def protocol_starts(config: ProtocolConfig, yaw0_deg: float) -> list[dict]:
    """Reset options of the protocol's starts for one psi0 (same positions for every psi0)."""
    rng = np.random.default_rng(config.seed)
    offsets = rng.uniform(-config.cube / 2, config.cube / 2, size=(config.n_starts, 3))
    heading = np.deg2rad(config.goal_heading_deg)
    R_goal, x_goal = rotation_z(heading), np.asarray(config.goal_x, dtype=float)
    R0 = rotation_z(heading + np.deg2rad(yaw0_deg))
    goal = {"x": x_goal, "b1": R_goal[:, 0]}
    return [{"state": {"x": x_goal + R_goal @ dx, "v": np.zeros(3), "R": R0, "W": np.zeros(3)}, "goal": goal} for dx in offsets]


def protocol_steps(config: ProtocolConfig, dt: float) -> int:
    """Control steps of one protocol episode at period ``dt`` [s]; ``ValueError`` under one step."""
    steps = int(round(config.duration_s / dt))
    if steps < 1:
        raise ValueError(f"protocol duration_s = {config.duration_s} s is shorter than one control step (dt = {dt} s)")
    return steps


def run_protocol(policy: Predictor, task: str, config: ProtocolConfig = ProtocolConfig(), env_kwargs: dict | None = None,
                 record_start: int | None = None, on_step: Callable[..., None] | None = None, overrides: dict | None = None,
                 per_start: bool = False) -> list[ProtocolRow]:
    """Fly ``policy`` (SB3's ``predict``) through the protocol in the ``task`` env (``"sarl"`` or ``"marl"``).

    :param policy: a model or controller. :param task: the env's task. :param config: the protocol.
    :param env_kwargs: the training env's options; domain randomization is forced off.
    :param record_start: index of a start whose trajectory is kept.
    :param on_step: called after every step as ``on_step(yaw0_deg, t, action, ex, eb1, rewards)``
        with every start's ||e_x|| [m], |e_b1| [rad] and agent rewards.
    :param overrides: env options laid over the evaluation env's (another physics, say).
    :param per_start: also keep each start's own values (:attr:`ProtocolRow.per_start`).
    """
    kwargs = {**evaluation_env_kwargs(env_kwargs), **(overrides or {})}  # its own window, a fixed goal, the nominal vehicle
    if kwargs.get("physics") == "pybullet":  # seeded noise: the same numbers on every run
        kwargs["physics_kwargs"] = {"seed": config.seed, **kwargs.get("physics_kwargs", {})}
    n = config.n_starts
    env = QuadrotorVecEnv(task, n, **kwargs)
    env.seed_resets(config.seed)  # a crashed start's restart draws noise from PyBullet's shared stream: the same restarts every run
    dt = env.config.dt  # the env's own period: an override may change it (dt)
    steps = protocol_steps(config, dt)
    env.max_episode_steps = steps + 1  # one step of slack: no episode is truncated (and auto-reset) inside the window
    core = env.core
    lo, hi = env.config.nominal.T_min, env.config.nominal.T_max
    rows = []
    try:
        for yaw0 in config.yaw0_deg:
            env.set_options(protocol_starts(config, yaw0))
            obs = env.reset()
            alive = np.ones(n, dtype=bool)
            ex, eb1 = np.zeros((steps, n)), np.zeros((steps, n))
            thrusts = np.zeros((steps, n, 4))
            flown = np.zeros((steps, n), dtype=bool)
            episode_start = np.ones(n, dtype=bool)  # SB3's flag, for a predictor with memory of its own
            traj: dict[str, Any] = {"t": [], "e_x": [], "R": [], "e_b1": [], "thrusts": [], "crash_t": None}
            for t in range(steps):
                action, _ = policy.predict(obs, episode_start=episode_start, deterministic=True)
                obs, reward, dones, infos = env.step(action)
                episode_start = dones  # a crashed start was reset by the env
                flown[t] = alive
                ex[t], eb1[t], thrusts[t] = np.linalg.norm(core.true_err.e_x, axis=1), np.abs(core.true_err.e_b1), core.thrusts
                for k in np.flatnonzero(dones):  # a crash: the env has already been reset
                    ex[t, k], eb1[t, k] = np.linalg.norm(infos[k]["e_x"]), abs(infos[k]["e_b1"])
                if on_step is not None:
                    rewards = np.array([info.get("agent_rewards", [r]) for info, r in zip(infos, reward)])
                    on_step(yaw0, t, action, ex[t], eb1[t], rewards)
                if record_start is not None and alive[record_start] and dones[record_start]:
                    traj["crash_t"] = (t + 1) * dt
                elif record_start is not None and alive[record_start]:
                    e, k = core.true_err, record_start
                    for key, value in (("t", (t + 1) * dt), ("e_x", e.e_x[k].tolist()), ("R", e.R_rel[k].tolist()),
                                       ("e_b1", float(e.e_b1[k])), ("thrusts", core.thrusts[k].tolist())):
                        traj[key].append(value)
                alive &= ~dones
            scaled = 2.0 * (thrusts - lo) / (hi - lo) - 1.0
            smooth = [caps_smoothness(scaled[flown[:, k], k], 1.0 / dt) for k in range(n)]
            survivors = np.flatnonzero(alive)
            rates = [np.abs(np.diff(thrusts[flown[:, k], k], axis=0)).mean() for k in range(n) if flown[:, k].sum() > 1]
            rows.append(ProtocolRow(
                yaw0_deg=float(yaw0), ex_cm=float(100.0 * ex[flown].mean()), eb1_deg=float(np.rad2deg(eb1[flown].mean())),
                crashes=int((~alive).sum()), n_starts=n, smoothness=float(np.mean(smooth)),
                thrust_rate_N=float(np.mean(rates)) if rates else 0.0,
                ex_final_cm=float(100.0 * ex[-1, survivors].mean()) if len(survivors) else None,
                eb1_final_deg=float(np.rad2deg(eb1[-1, survivors].mean())) if len(survivors) else None,
                trajectory=traj if record_start is not None else None,
                per_start=_per_start(ex, eb1, flown, alive) if per_start else None,
            ))
    finally:
        env.close()
    return rows


def _per_start(ex: np.ndarray, eb1: np.ndarray, flown: np.ndarray, alive: np.ndarray) -> dict[str, list]:
    """Each start's values from the (steps, n) errors [m, rad] and flown mask, and who survived."""
    steps = flown.sum(axis=0)
    return {
        "ex_cm": [float(100.0 * ex[flown[:, k], k].mean()) for k in range(ex.shape[1])],
        "eb1_deg": [float(np.rad2deg(eb1[flown[:, k], k].mean())) for k in range(ex.shape[1])],
        "steps": steps.astype(int).tolist(), "crashed": (~alive).tolist(),
        "ex_final_cm": [float(100.0 * ex[-1, k]) if alive[k] else None for k in range(ex.shape[1])],
        "eb1_final_deg": [float(np.rad2deg(eb1[-1, k])) if alive[k] else None for k in range(ex.shape[1])],
    }


def format_table(rows: list[ProtocolRow], name: str = "") -> str:
    """Markdown table in the paper's layout, one line per psi0."""
    lines = ["| method | psi0 [deg] | e_x [cm] | e_b1 [deg] | crashes | smoothness Sm | mean dT [N] |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {name} | {r.yaw0_deg:.0f} | {r.ex_cm:.2f} | {r.eb1_deg:.2f} | {r.crashes}/{r.n_starts} | {r.smoothness:.4f} | {r.thrust_rate_N:.4f} |")
    return "\n".join(lines)
