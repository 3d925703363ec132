"""Rewards of the paper on normalized errors, each mapped to [0, 1] per step.

Each reward is a weight table: ``quadratic`` terms penalize ||field||^2, ``linear`` terms
|field|. The core evaluates every agent's table at once as two matrix products.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sb3_quadmarl.envs.config import QuadrotorEnvConfig


@dataclass(frozen=True)
class RewardWeights:
    """r = -sum_q k_q ||q||^2 - sum_l k_l |l|, normalized as max(0, 1 + r / sum k)."""

    quadratic: dict[str, float]
    linear: dict[str, float]

    @property
    def worst(self) -> float:
        return sum(self.quadratic.values()) + sum(self.linear.values())


def _position_l1(cfg: QuadrotorEnvConfig) -> dict[str, float]:
    """-k_x_abs |e_x|_1, beyond the paper; absent at its default of 0."""
    return {"e_x": cfg.k_x_abs} if cfg.k_x_abs else {}


def sarl_reward(cfg: QuadrotorEnvConfig) -> RewardWeights:
    """r = -k_x|e_x|^2 - k_Ix|e_Ix|^2 - k_b1|e_b1| - k_Ib1|e_Ib1| - k_b3|e_b3| - k_v|e_v|^2 - k_W|e_W|^2 (paper, SARL)."""
    return RewardWeights(
        quadratic={"e_x": cfg.k_x, "e_Ix": cfg.k_Ix, "e_v": cfg.k_v, "e_W": cfg.k_W},
        linear={"e_b1": cfg.k_b1, "e_Ib1": cfg.k_Ib1, "e_b3": cfg.k_b3, **_position_l1(cfg)},
    )


def translation_reward(cfg: QuadrotorEnvConfig) -> RewardWeights:
    """r1 = -k_x|e_x|^2 - k_Ix|e_Ix|^2 - k_v|e_v|^2 - k_b3|e_b3| - k_w12|e_w12|^2 (paper, DTDE)."""
    return RewardWeights(
        quadratic={"e_x": cfg.k_x, "e_Ix": cfg.k_Ix, "e_v": cfg.k_v, "e_w12": cfg.k_w12},
        linear={"e_b3": cfg.k_b3, **_position_l1(cfg)},
    )


def yaw_reward(cfg: QuadrotorEnvConfig) -> RewardWeights:
    """r2 = -k_b1|e_b1| - k_Ib1|e_Ib1| - k_W3 e_W3^2 (paper, DTDE)."""
    return RewardWeights(quadratic={"e_W3": cfg.k_W3}, linear={"e_b1": cfg.k_b1, "e_Ib1": cfg.k_Ib1})


class RewardMatrix:
    """Every agent's reward over a feature matrix whose columns are given by ``columns``."""

    def __init__(self, weights: tuple[RewardWeights, ...], columns: dict[str, slice], n_features: int) -> None:
        self.quadratic = np.zeros((n_features, len(weights)))
        self.linear = np.zeros((n_features, len(weights)))
        for i, w in enumerate(weights):
            for name, k in w.quadratic.items():
                self.quadratic[columns[name], i] = k
            for name, k in w.linear.items():
                self.linear[columns[name], i] = k
        self.worst = np.array([w.worst for w in weights])

    def __call__(self, features: np.ndarray) -> np.ndarray:
        """Per-agent normalized rewards (N, n_agents) in [0, 1]."""
        penalty = (features * features) @ self.quadratic + np.abs(features) @ self.linear
        return np.maximum(1.0 - penalty / self.worst, 0.0)
