"""Normalized observations: SARL's (e_x, e_Ix, e_v, R, e_W) and the decoupled o1, o2.

Layouts, scales and the feature matrix are those of the standalone ``observation_builder``
(what a deployed vehicle runs); here they are read from the env's configuration.
"""

from __future__ import annotations

import math

import numpy as np

from sb3_quadmarl.envs import observation_builder as builder
from sb3_quadmarl.envs.config import QuadrotorEnvConfig
from sb3_quadmarl.envs.observation_builder import BOUNDED_FIELDS, FIELD_SIZES, FeatureMatrix, ObservationConfig, ObservationLayout


def sarl_layout(cfg: QuadrotorEnvConfig) -> ObservationLayout:
    """o = (e_x, e_Ix, e_v, R, e_W) in R^12 x SO(3) (paper, SARL framework) [+ (e_b1, e_Ib1)]."""
    return builder.sarl_layout(cfg.heading_error_obs)


def translation_layout(cfg: QuadrotorEnvConfig) -> ObservationLayout:
    """o1 = (e_x, e_Ix, e_v, b3, e_w12) in R^15 (paper, DTDE structure)."""
    return builder.translation_layout()


def yaw_layout(cfg: QuadrotorEnvConfig) -> ObservationLayout:
    """o2 = (b1, e_W3) in R^4 (paper, DTDE structure) [+ (e_b1, e_Ib1)]."""
    return builder.yaw_layout(cfg.heading_error_obs)


def agent_layouts(task: str, cfg: QuadrotorEnvConfig) -> dict[str, ObservationLayout]:
    """Each agent's layout by name, in joint-observation order.

    :param task: ``"sarl"`` or ``"marl"``. :param cfg: the env's configuration.
    """
    return builder.agent_layouts(task, cfg.heading_error_obs)


def observation_config(task: str, cfg: QuadrotorEnvConfig) -> ObservationConfig:
    """What the observation of ``task`` depends on in ``cfg``: the standalone builder's settings.

    :param task: ``"sarl"`` or ``"marl"``. :param cfg: the env's configuration.
    """
    return ObservationConfig(task, cfg.heading_error_obs, cfg.x_lim, cfg.v_lim, cfg.W_lim, cfg.I_lim, cfg.alpha, cfg.dt, cfg.alpha_b1)


def decode_physical(obs: np.ndarray, layouts: tuple[ObservationLayout, ...], cfg: QuadrotorEnvConfig) -> dict[str, np.ndarray]:
    """The physical errors a batch of observations (N, obs_dim) encodes, in the goal frame (b1d = e1, x_d = 0).

    Returns e_x [m], e_v [m/s], e_Ix [m s], the body axes b1, b2, b3, the body rates W [rad/s] and
    e_b1 [rad], e_Ib1 [rad s] (recomputed from b1, b3 with a zero integral when the layout lacks them).
    :param layouts: the agents' layouts in joint-observation order. :param cfg: the env's configuration.
    """
    parts, start = {}, 0
    for layout in layouts:
        parts.update(layout.decode(obs[:, start : start + layout.size]))
        start += layout.size
    out = {"e_x": parts["e_x"] * cfg.x_lim, "e_v": parts["e_v"] * cfg.v_lim, "e_Ix": parts["e_Ix"] * cfg.I_lim}
    if "R" in parts:
        R = parts["R"].reshape(-1, 3, 3).transpose(0, 2, 1)  # columns b1, b2, b3
        b1, b2, b3 = R[:, :, 0], R[:, :, 1], R[:, :, 2]
        W = parts["e_W"] * cfg.W_lim
    else:
        b1, b3 = parts["b1"], parts["b3"]
        b2 = np.cross(b3, b1)
        w12 = parts["e_w12"] * cfg.W_lim  # = W1 b1 + W2 b2
        W = np.stack([np.einsum("ij,ij->i", w12, b1), np.einsum("ij,ij->i", w12, b2), parts["e_W3"][:, 0] * cfg.W_lim], axis=1)
    out.update(b1=b1, b2=b2, b3=b3, W=W)
    if "e_b1" in parts:
        out["e_b1"], out["e_Ib1"] = parts["e_b1"][:, 0] * math.pi, parts["e_Ib1"][:, 0] * cfg.I_lim
    else:
        b1c = np.array([1.0, 0.0, 0.0]) - b3[:, :1] * b3  # (I - b3 b3^T) e1
        out["e_b1"] = np.arctan2(np.einsum("ij,ij->i", np.cross(b1c, b1), b3), np.einsum("ij,ij->i", b1c, b1))
        out["e_Ib1"] = np.zeros(len(b1))
    return out


__all__ = [
    "BOUNDED_FIELDS", "FIELD_SIZES", "FeatureMatrix", "ObservationConfig", "ObservationLayout",
    "agent_layouts", "decode_physical", "observation_config", "sarl_layout", "translation_layout", "yaw_layout",
]
