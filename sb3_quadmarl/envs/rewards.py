"""Rewards of the paper, on normalized errors, each mapped to [0, 1] per step."""

from __future__ import annotations

import numpy as np

from sb3_quadmarl.envs.config import QuadrotorEnvConfig


def _sq(a: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, a)


def _normalized(r: np.ndarray, worst: float) -> np.ndarray:
    """Map r in [-worst, 0] to [0, 1] (clamped below): each step's reward in [0, 1]."""
    return np.maximum(1.0 + r / worst, 0.0)


def sarl_reward(n: dict[str, np.ndarray], cfg: QuadrotorEnvConfig) -> np.ndarray:
    """r = -k_x|e_x|^2 - k_Ix|e_Ix|^2 - k_b1|e_b1| - k_Ib1|e_Ib1| - k_b3|e_b3| - k_v|e_v|^2 - k_W|e_W|^2 (paper, SARL)."""
    r = -(
        cfg.k_x * _sq(n["e_x"])
        + cfg.k_Ix * _sq(n["e_Ix"])
        + cfg.k_b1 * np.abs(n["e_b1"][:, 0])
        + cfg.k_Ib1 * np.abs(n["e_Ib1"][:, 0])
        + cfg.k_b3 * n["e_b3"][:, 0]
        + cfg.k_v * _sq(n["e_v"])
        + cfg.k_W * _sq(n["e_W"])
    )
    return _normalized(r, cfg.k_x + cfg.k_Ix + cfg.k_b1 + cfg.k_Ib1 + cfg.k_b3 + cfg.k_v + cfg.k_W)


def translation_reward(n: dict[str, np.ndarray], cfg: QuadrotorEnvConfig) -> np.ndarray:
    """r1 = -k_x|e_x|^2 - k_Ix|e_Ix|^2 - k_v|e_v|^2 - k_b3|e_b3| - k_w12|e_w12|^2 (paper, DTDE)."""
    r = -(
        cfg.k_x * _sq(n["e_x"])
        + cfg.k_Ix * _sq(n["e_Ix"])
        + cfg.k_v * _sq(n["e_v"])
        + cfg.k_b3 * n["e_b3"][:, 0]
        + cfg.k_w12 * _sq(n["e_w12"])
    )
    return _normalized(r, cfg.k_x + cfg.k_Ix + cfg.k_v + cfg.k_b3 + cfg.k_w12)


def yaw_reward(n: dict[str, np.ndarray], cfg: QuadrotorEnvConfig) -> np.ndarray:
    """r2 = -k_b1|e_b1| - k_Ib1|e_Ib1| - k_W3 e_W3^2 (paper, DTDE)."""
    r = -(cfg.k_b1 * np.abs(n["e_b1"][:, 0]) + cfg.k_Ib1 * np.abs(n["e_Ib1"][:, 0]) + cfg.k_W3 * n["e_W3"][:, 0] ** 2)
    return _normalized(r, cfg.k_b1 + cfg.k_Ib1 + cfg.k_W3)


def out_of_bounds(n: dict[str, np.ndarray]) -> np.ndarray:
    """Crash: some normalized position, velocity or body-rate error reaches its bound."""
    worst = np.maximum(np.abs(n["e_x"]).max(axis=1), np.abs(n["e_v"]).max(axis=1))
    return np.maximum(worst, np.abs(n["e_W"]).max(axis=1)) >= 1.0
