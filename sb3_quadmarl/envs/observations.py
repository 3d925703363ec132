"""Normalized observations: SARL's (e_x, e_Ix, e_v, R, e_W) and the decoupled o1, o2.

Layouts, scales and the feature matrix are those of the standalone ``observation_builder``
(what a deployed vehicle runs); here they are read from the env's configuration.
"""

from __future__ import annotations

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


__all__ = [
    "BOUNDED_FIELDS", "FIELD_SIZES", "FeatureMatrix", "ObservationConfig", "ObservationLayout",
    "agent_layouts", "observation_config", "sarl_layout", "translation_layout", "yaw_layout",
]
