"""CAPS-TD3 policy: SB3's TD3 policy with the paper's networks and optimizer as defaults."""

from __future__ import annotations

from typing import Any

import torch as th
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.td3.policies import TD3Policy

from sb3_quadmarl.common.optim import CachedTrainingMode, optimizer_defaults
from sb3_quadmarl.common.precision import check_q_offset, with_fp32_output
from sb3_quadmarl.common.zoom import Zoom, ZoomExtractor

PAPER_NET_ARCH = {"pi": [16, 16], "qf": [512, 512]}


class CAPSTD3Policy(CachedTrainingMode, TD3Policy):
    """``TD3Policy`` with the paper's defaults: actor [16, 16], twin critics [512, 512], ReLU, tanh
    output, AdamW (fused where torch has it and no ``optimizer_kwargs`` are given); the critics'
    output layers compute in fp32 under mixed precision. Every ``TD3Policy`` argument is accepted.

    :param net_arch: as ``TD3Policy``'s; ``None``: the paper's.
    :param optimizer_class: as ``TD3Policy``'s (AdamW).
    :param optimizer_kwargs: as ``TD3Policy``'s.
    :param critic_zoom: (observation column, factor) pairs the critics also read at a finer scale,
        through their own features extractor (the algorithm's ``critic_zoom`` fills it).
    :param q_offset: a constant added to every Q-head's output outside the weights (not trained,
        not weight-decayed; 0 as in the paper).
    """

    def __init__(self, *args: Any, net_arch: list[int] | dict[str, list[int]] | None = None,
                 optimizer_class: type[th.optim.Optimizer] = th.optim.AdamW, optimizer_kwargs: dict[str, Any] | None = None,
                 critic_zoom: Zoom | None = None, q_offset: float = 0.0, **kwargs: Any) -> None:
        self.q_offset = check_q_offset(q_offset)
        self.critic_zoom = [(int(c), float(k)) for c, k in (critic_zoom or [])]
        if self.critic_zoom and kwargs.get("share_features_extractor"):
            raise ValueError("critic_zoom gives the critics their own features extractor: it needs share_features_extractor=False")
        super().__init__(*args, net_arch=PAPER_NET_ARCH if net_arch is None else net_arch, optimizer_class=optimizer_class,
                         optimizer_kwargs=optimizer_defaults(optimizer_class, optimizer_kwargs), **kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "critic_zoom": self.critic_zoom, "q_offset": self.q_offset}

    def make_critic(self, features_extractor=None) -> ContinuousCritic:
        if self.critic_zoom and features_extractor is None:
            features_extractor = ZoomExtractor(self.observation_space, self.critic_zoom)
        critic = super().make_critic(features_extractor)
        for q_net in critic.q_networks:
            with_fp32_output(q_net, self.q_offset)
        return critic


MlpPolicy = CAPSTD3Policy
