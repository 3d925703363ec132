"""CAPS-TD3 policy: SB3's TD3 policy with the paper's networks and optimizer as defaults."""

from __future__ import annotations

from typing import Any

import torch as th
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.td3.policies import TD3Policy

from sb3_quadmarl.common.optim import CachedTrainingMode, optimizer_defaults
from sb3_quadmarl.common.precision import with_fp32_output

PAPER_NET_ARCH = {"pi": [16, 16], "qf": [512, 512]}


class CAPSTD3Policy(CachedTrainingMode, TD3Policy):
    """``TD3Policy`` whose defaults are the paper's: actor MLP [16, 16] and twin critics
    [512, 512], ReLU, tanh output, AdamW (torch defaults, weight decay 0.01; the fused kernel
    when torch has it and no ``optimizer_kwargs`` are given).

    Every ``TD3Policy`` argument is accepted; pass ``net_arch``/``optimizer_class`` to change them.
    The critics' output layers compute in fp32 under mixed precision (``common/precision.py``).
    """

    def __init__(
        self,
        *args: Any,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        optimizer_class: type[th.optim.Optimizer] = th.optim.AdamW,
        optimizer_kwargs: dict[str, Any] | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(
            *args,
            net_arch=PAPER_NET_ARCH if net_arch is None else net_arch,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_defaults(optimizer_class, optimizer_kwargs),
            **kwargs,
        )

    def make_critic(self, features_extractor=None) -> ContinuousCritic:
        critic = super().make_critic(features_extractor)
        for q_net in critic.q_networks:
            with_fp32_output(q_net)
        return critic


MlpPolicy = CAPSTD3Policy
