"""CAPS-TD3: TD3 with CAPS temporal/spatial smoothness and the paper's magnitude term."""

from __future__ import annotations

from typing import ClassVar

import torch as th
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import ReplayBufferSamples

from sb3_quadmarl.caps_td3.policies import CAPSTD3Policy, MlpPolicy
from sb3_quadmarl.common.hooked_td3 import Logs
from sb3_quadmarl.common.regularized_td3 import RegularizedTD3


class CAPSTD3(RegularizedTD3):
    """TD3 whose actor loss is -Q1(s, pi(s)) + lambda_t L_T + lambda_s L_S + lambda_m L_M (paper eq. J_caps).

    All arguments of :class:`~sb3_quadmarl.common.regularized_td3.RegularizedTD3`.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MlpPolicy, "CAPSTD3Policy": CAPSTD3Policy}

    def _actor_loss(self, replay_data: ReplayBufferSamples) -> tuple[th.Tensor, Logs]:
        obs, groups = replay_data.observations, self._caps_groups()
        actions, (penalty,), logs = self._caps_penalty(obs, self._temporal_next(replay_data), groups)
        return -self._actor_q(obs, actions).mean() + penalty, logs
