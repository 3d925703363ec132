"""The paper's rewards on normalized errors as weight tables, each mapped to [0, 1] per step."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sb3_quadmarl.envs.config import QuadrotorEnvConfig

# The paper's weights (sec. "Hyperparameters"), on the normalized errors (angles over pi).
K_X = 7.0  # ||e_x||^2, SARL and translation agent
K_IX = 0.04  # ||e_Ix||^2, SARL and translation agent
K_V = 0.25  # ||e_v||^2, SARL and translation agent
K_B1 = 2.0  # |e_b1|, SARL and yaw agent
K_IB1 = 0.06  # |e_Ib1|, SARL and yaw agent
K_B3 = 3.5  # |e_b3|, SARL and translation agent
K_W = 0.25  # ||e_W||^2, SARL
K_W3 = 0.25  # e_W3^2, yaw agent
K_W12 = 0.25  # ||e_w12||^2, translation agent
CRASH_PENALTY = 1.0  # the step that leaves the flight bounds earns -CRASH_PENALTY and ends the episode


@dataclass(frozen=True)
class RewardWeights:
    """r = -sum_q k_q ||q||^2 - sum_l k_l |l|, normalized as max(0, 1 + r / sum k).

    :param quadratic: weight of each squared field. :param linear: weight of each absolute field.
    """

    quadratic: dict[str, float]
    linear: dict[str, float]

    @property
    def worst(self) -> float:
        return sum(self.quadratic.values()) + sum(self.linear.values())


def _position_l1(cfg: QuadrotorEnvConfig) -> dict[str, float]:
    """-k_x_abs |e_x|_1, beyond the paper; absent at its default of 0."""
    return {"e_x": cfg.k_x_abs} if cfg.k_x_abs else {}


def sarl_reward(cfg: QuadrotorEnvConfig) -> RewardWeights:
    """r = -k_x|e_x|^2 - k_Ix|e_Ix|^2 - k_b1|e_b1| - k_Ib1|e_Ib1| - k_b3|e_b3| - k_v|e_v|^2 - k_W|e_W|^2 (paper, SARL)
    [- k_x_abs |e_x|_1]."""
    return RewardWeights(
        quadratic={"e_x": K_X, "e_Ix": K_IX, "e_v": K_V, "e_W": K_W},
        linear={"e_b1": K_B1, "e_Ib1": K_IB1, "e_b3": K_B3, **_position_l1(cfg)},
    )


def translation_reward(cfg: QuadrotorEnvConfig) -> RewardWeights:
    """r1 = -k_x|e_x|^2 - k_Ix|e_Ix|^2 - k_v|e_v|^2 - k_b3|e_b3| - k_w12|e_w12|^2 (paper, DTDE) [- k_x_abs |e_x|_1]."""
    return RewardWeights(
        quadratic={"e_x": K_X, "e_Ix": K_IX, "e_v": K_V, "e_w12": K_W12},
        linear={"e_b3": K_B3, **_position_l1(cfg)},
    )


def yaw_reward() -> RewardWeights:
    """r2 = -k_b1|e_b1| - k_Ib1|e_Ib1| - k_W3 e_W3^2 (paper, DTDE)."""
    return RewardWeights(quadratic={"e_W3": K_W3}, linear={"e_b1": K_B1, "e_Ib1": K_IB1})


class RewardMatrix:
    """Every agent's reward over a feature matrix, as two matrix products.

    :param weights: one table per agent. :param columns: each field's columns. :param n_features: the matrix's width.
    """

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
