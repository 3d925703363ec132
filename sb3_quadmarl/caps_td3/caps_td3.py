"""CAPS-TD3: TD3 with CAPS temporal/spatial smoothness and the paper's magnitude term."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3.common.buffers import NStepReplayBuffer
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import ReplayBufferSamples

from sb3_quadmarl.caps_td3.policies import CAPSTD3Policy, MlpPolicy
from sb3_quadmarl.common.hooked_td3 import HookedTD3, Logs
from sb3_quadmarl.common.regularizers import CAPSGroup, caps_penalty


class CAPSTD3(HookedTD3):
    """TD3 whose actor loss is -Q1(s, pi(s)) + lambda_t L_T + lambda_s L_S + lambda_m L_M (paper eq. J_caps).

    All arguments of :class:`~sb3_quadmarl.common.hooked_td3.HookedTD3` (hence of SB3's TD3),
    plus:

    :param lambda_t: weight of the temporal smoothness L_T = ||pi(s_t) - pi(s_{t+1})|| (0 disables it).
    :param lambda_s: weight of the spatial smoothness L_S = ||pi(s) - pi(s + N(0, caps_sigma))||.
    :param lambda_m: weight of the magnitude term L_M = ||pi(s) - a_bar||.
    :param caps_sigma: standard deviation of the observation perturbation of L_S, in the units
        the buffer returns (normalized observations for the quadrotor envs).
    :param nominal_action: a_bar in the env's physical units (motor thrusts in N for
        ``QuadrotorSARL-v0``), converted to the actor's [-1, 1] scale. ``None`` takes the
        env's own ``nominal_action`` when it has one (hover thrust), else the centre of the
        action space.

    The defaults of ``lambda_*``/``caps_sigma`` are the authors' released ones. L_T needs the
    true next observation: n-step and memory-optimized buffers are refused while lambda_t > 0.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MlpPolicy, "CAPSTD3Policy": CAPSTD3Policy}

    def __init__(
        self,
        policy: str | type[CAPSTD3Policy],
        env,
        *args: Any,
        lambda_t: float = 0.6,
        lambda_s: float = 0.3,
        lambda_m: float = 0.4,
        caps_sigma: float = 0.05,
        nominal_action: np.ndarray | list[float] | None = None,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        self.lambda_t, self.lambda_s, self.lambda_m = lambda_t, lambda_s, lambda_m
        self.caps_sigma = caps_sigma
        self.nominal_action = None if nominal_action is None else np.asarray(nominal_action, dtype=np.float64)
        self.nominal_action_scaled: np.ndarray | None = None
        super().__init__(policy, env, *args, _init_setup_model=False, **kwargs)
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        for name in ("lambda_t", "lambda_s", "lambda_m", "caps_sigma"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        super()._setup_model()
        if self.lambda_t > 0 and (self.n_steps > 1 or isinstance(self.replay_buffer, NStepReplayBuffer) or self.optimize_memory_usage):
            raise ValueError(
                "lambda_t > 0 needs the true next observation s_{t+1}: n-step replay (n_steps > 1) and "
                "optimize_memory_usage=True replace it; disable them or set lambda_t=0"
            )
        if self.nominal_action_scaled is None:  # load() restores it without an env
            self.nominal_action_scaled = self._scaled_nominal_action()
        self._nominal_tensor = th.as_tensor(self.nominal_action_scaled, dtype=th.float32, device=self.device)

    def _scaled_nominal_action(self) -> np.ndarray:
        shape = self.action_space.shape
        env_offers = self.env is not None and self.env.has_attr("nominal_action")
        if self.nominal_action is None:
            if env_offers:  # already in the env's action units
                return self.policy.scale_action(np.asarray(self.env.get_attr("nominal_action")[0], dtype=np.float32)).astype(np.float64)
            return np.zeros(shape)
        physical = self.nominal_action
        if self.env is not None and self.env.has_attr("physical_to_action"):
            physical = np.asarray(self.env.env_method("physical_to_action", physical, indices=0)[0])
        if physical.shape != shape:
            raise ValueError(f"nominal_action must have the action shape {shape}, got {physical.shape}")
        return self.policy.scale_action(physical.astype(np.float32)).astype(np.float64)

    def _actor_loss(self, replay_data: ReplayBufferSamples) -> tuple[th.Tensor, Logs]:
        obs = replay_data.observations
        actions = self.actor(obs)
        loss = -self._q1(obs, actions).mean()
        group = CAPSGroup("", slice(None), self.lambda_t, self.lambda_s, self.lambda_m)
        (penalty,), logs = caps_penalty(self.actor, obs, replay_data.next_observations, actions, self._nominal_tensor, self.caps_sigma, [group])
        return loss + penalty, logs

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_nominal_tensor"]
