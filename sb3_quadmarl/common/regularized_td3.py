"""TD3 with the paper's policy regularization per agent: the part CAPS-TD3 and MATD3 share."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.buffers import NStepReplayBuffer

from sb3_quadmarl.common.hooked_td3 import HookedTD3
from sb3_quadmarl.common.regularizers import CAPSGroup

PerAgent = float | list[float]


class RegularizedTD3(HookedTD3):
    """:class:`HookedTD3` plus the regularizer settings of every agent.

    :param lambda_t: weight of the temporal smoothness L_T = D(pi(s_t), pi(s_{t+1})); one value
        for every agent or one per agent (0 disables it). D is the mean squared difference
        (``sb3_quadmarl.common.regularizers``).
    :param lambda_s: weight of the spatial smoothness L_S = D(pi(s), pi(s + N(0, caps_sigma))).
    :param lambda_m: weight of the magnitude term L_M = D(pi(s), a_bar).
    :param caps_sigma: standard deviation of the observation perturbation of L_S, in the units
        the buffer returns (normalized observations for the quadrotor envs).
    :param nominal_action: a_bar for the joint action in the env's physical units (motor thrusts
        in N for ``QuadrotorSARL-v0``; (f, tau, M3) for ``QuadrotorMARL-v0``), converted to the
        actor's [-1, 1] scale. ``None`` takes the env's own ``nominal_action`` when it has one
        (hover thrust; (mg, 0, 0, 0) and 0), else the centre of the action space.

    The defaults of ``lambda_*``/``caps_sigma`` are the authors' released ones. L_T needs the
    true next observation: n-step and memory-optimized buffers are refused while lambda_t > 0.
    """

    def __init__(
        self,
        policy: Any,
        env: Any,
        *args: Any,
        lambda_t: PerAgent = 0.6,
        lambda_s: PerAgent = 0.3,
        lambda_m: PerAgent = 0.4,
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

    def _agent_slices(self) -> list[tuple[str, slice]]:
        """(log prefix, joint-action slice) of each agent: one agent owning everything here."""
        return [("", slice(None))]

    def _caps_groups(self) -> list[CAPSGroup]:
        """Each agent's regularizer weights, from the current ``lambda_*`` (so a callback may
        schedule them); raises on a bad value."""
        agents = self._agent_slices()
        weights = {}
        for name in ("lambda_t", "lambda_s", "lambda_m"):
            value = np.asarray(getattr(self, name), dtype=float)
            values = np.broadcast_to(value, (len(agents),)) if value.ndim == 0 else value
            if values.shape != (len(agents),) or not np.all(np.isfinite(values) & (values >= 0)):
                raise ValueError(f"{name} must be a number >= 0 or one per agent ({len(agents)}), got {getattr(self, name)!r}")
            weights[name] = values
        return [
            CAPSGroup(prefix, sl, float(weights["lambda_t"][i]), float(weights["lambda_s"][i]), float(weights["lambda_m"][i]))
            for i, (prefix, sl) in enumerate(agents)
        ]

    def _setup_model(self) -> None:
        super()._setup_model()
        groups = self._caps_groups()
        if not (np.isfinite(self.caps_sigma) and self.caps_sigma >= 0):
            raise ValueError(f"caps_sigma must be a finite number >= 0, got {self.caps_sigma!r}")
        if any(g.lambda_t > 0 for g in groups) and (self.n_steps > 1 or isinstance(self.replay_buffer, NStepReplayBuffer) or self.optimize_memory_usage):
            raise ValueError(
                "lambda_t > 0 needs the true next observation s_{t+1}: n-step replay (n_steps > 1) and "
                "optimize_memory_usage=True replace it; disable them or set lambda_t=0"
            )
        if self.nominal_action_scaled is None:  # load() restores it without an env
            self.nominal_action_scaled = self._scaled_nominal_action()
        self._nominal_tensor = th.as_tensor(self.nominal_action_scaled, dtype=th.float32, device=self.device)

    def _scaled_nominal_action(self) -> np.ndarray:
        shape = self.action_space.shape
        if self.nominal_action is None:
            if self.env is not None and self.env.has_attr("nominal_action"):  # in the env's action units
                return self.policy.scale_action(np.asarray(self.env.get_attr("nominal_action")[0], dtype=np.float32)).astype(np.float64)
            return np.zeros(shape)
        physical = self.nominal_action
        if physical.shape != shape:
            raise ValueError(f"nominal_action must have the action shape {shape}, got {physical.shape}")
        if self.env is not None and self.env.has_attr("physical_to_action"):
            physical = np.asarray(self.env.env_method("physical_to_action", physical, indices=0)[0])
        return self.policy.scale_action(physical.astype(np.float32)).astype(np.float64)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_nominal_tensor"]
