"""Geometric controller on SE(3) (Lee, Leok & McClamroch 2010) with the decoupled yaw of Gamagedara
et al. (2019), reading a policy's observations and evaluated like a trained model."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from sb3_quadmarl.dynamics.mixer import allocate_thrusts
from sb3_quadmarl.envs.config import QuadrotorEnvConfig
from sb3_quadmarl.envs.observations import decode_physical
from sb3_quadmarl.envs.tasks import TASKS, QuadrotorTask, decoupled_moments


@dataclass(frozen=True)
class GeometricGains:
    """Gains (SI units) of the three loops: by default position at 5 rad/s, thrust direction at
    20 rad/s (it tolerates PyBullet's "realistic" lag), heading at 6 rad/s, for the nominal vehicle.

    :param k_x: position gain [N/m]. :param k_v: velocity gain [N s/m].
    :param k_i: gain on the leaky position integral e_Ix [N/(m s)].
    :param k_b: thrust-direction gain [N m]. :param k_w: its rate gain [N m s].
    :param k_y: heading gain [N m/rad]. :param k_wy: yaw-rate gain [N m s/rad].
    :param k_yi: gain on the heading integral e_Ib1 [N m/(rad s)].
    :param max_tilt_rate: cap on the commanded rate of b3 [rad/s].
    :param max_yaw_rate: cap on the commanded yaw rate [rad/s].
    """

    k_x: float = 54.0
    k_v: float = 18.3
    k_i: float = 1.0
    k_b: float = 8.8
    k_w: float = 0.88
    k_y: float = 1.26
    k_wy: float = 0.378
    k_yi: float = 0.0
    max_tilt_rate: float = 4.0
    max_yaw_rate: float = 4.0


def _cap(a: np.ndarray, limit: float) -> np.ndarray:
    """Scale rows of ``a`` down to norm ``limit`` where they exceed it."""
    norm = np.linalg.norm(a, axis=-1, keepdims=True)
    return a * np.minimum(1.0, limit / np.maximum(norm, 1e-12))


def _unit(a: np.ndarray) -> np.ndarray:
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


class GeometricController:
    """Model-based baseline for ``QuadrotorSARL-v0`` and ``QuadrotorMARL-v0``.

    :param env: the env (gymnasium env, its wrappers, or a VecEnv) whose observations it reads.
    :param gains: loop gains; the defaults are tuned for the paper's nominal vehicle.
    """

    def __init__(self, env: Any, gains: GeometricGains | None = None) -> None:
        core = env.get_attr("_core")[0] if hasattr(env, "get_attr") else env.unwrapped._core  # VecEnv or gym env
        self.config: QuadrotorEnvConfig = core.cfg
        self.task: QuadrotorTask = TASKS[core.task.name](core.cfg)
        self.gains = gains or GeometricGains()

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None, deterministic: bool = True) -> tuple[np.ndarray, None]:
        """Actions for one observation (obs_dim,) or a batch (N, obs_dim), as SB3's ``predict``."""
        obs = np.asarray(observation, dtype=np.float64)
        if obs.shape[-1] != self.task.obs_dim or obs.ndim not in (1, 2):
            raise ValueError(f"observation must have shape ({self.task.obs_dim},) or (N, {self.task.obs_dim}), got {obs.shape}")
        batch = obs.reshape(-1, self.task.obs_dim)
        action = np.clip(self.task.physical_to_action(self._control(batch)), -1.0, 1.0).astype(np.float32)
        return (action[0] if obs.ndim == 1 else action), None

    def _control(self, obs: np.ndarray) -> np.ndarray:
        """Physical command: (f, tau, M3) for MARL, motor thrusts for SARL."""
        k, p, s = self.gains, self.config.nominal, decode_physical(obs, self.task.layouts)
        e3 = np.array([0.0, 0.0, 1.0])
        # translation: the force the thrust must supply, A = -f b3c (e3 down, thrust along -b3)
        A = -k.k_x * s["e_x"] - k.k_v * s["e_v"] - k.k_i * s["e_Ix"] - p.m * p.g * e3
        b3, b3c = s["b3"], _unit(-A)
        f = -_dot(A, b3)
        # thrust direction (decoupled b3 dynamics): e_b = b3c x b3, rate error on omega_12
        W = s["W"]
        w12 = W[:, :1] * s["b1"] + W[:, 1:2] * s["b2"]
        w12_cmd = _cap(-(k.k_b / k.k_w) * np.cross(b3c, b3), k.max_tilt_rate)
        tau = -k.k_w * (w12 - w12_cmd)
        tau -= _dot(tau, b3)[:, None] * b3  # tau . b3 = 0
        # heading (lowest priority): double integrator in e_b1
        W3_cmd = np.clip(-(k.k_y / k.k_wy) * s["e_b1"], -k.max_yaw_rate, k.max_yaw_rate)
        M3 = -k.k_wy * (W[:, 2] - W3_cmd) - k.k_yi * s["e_Ib1"]
        if self.task.name == "marl":
            return np.concatenate([f[:, None], tau, M3[:, None]], axis=1)
        R = np.ascontiguousarray(np.stack([s["b1"], s["b2"], b3], axis=2))
        wrench = decoupled_moments(f, np.ascontiguousarray(tau), np.ascontiguousarray(M3), R, np.ascontiguousarray(W), p.J[2, 2])
        return allocate_thrusts(wrench, p.d, p.c_tf, p.T_min, p.T_max)

