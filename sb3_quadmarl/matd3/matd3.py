"""MATD3 (Ackermann et al. 2019): decentralized actors, per-agent twin critics (CTDE or DTDE)."""

from __future__ import annotations

import copy
from collections import deque
from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv
from torch.nn import functional as F

from sb3_quadmarl.common.buffers import MultiAgentReplayBuffer, MultiAgentReplayBufferSamples
from sb3_quadmarl.common.hooked_td3 import Logs
from sb3_quadmarl.common.optim import clip_grad_norms
from sb3_quadmarl.common.regularized_td3 import NO_MIRROR, RegularizedTD3
from sb3_quadmarl.matd3.policies import MATD3Policy, MlpPolicy


class MATD3(RegularizedTD3):
    """Multi-agent TD3 for an env whose ``agents`` attribute lists each agent's observation and
    action slice (``QuadrotorMARL-v0``: translation (f, tau) and yaw M3); without ``agents``, TD3.

    Agent i's twin critics learn y_i = r_i + gamma_i (1 - d) min_k Q'_{i,k}(s', a'), a' the target
    actors' joint action plus clipped noise; its actor follows grad_{a_i} Q_{i,1}(s, a) with the
    other agents' actions from the batch, plus its CAPS terms. Execution: a_i = pi_i(o_i).

    All arguments of :class:`~sb3_quadmarl.common.regularized_td3.RegularizedTD3` (CAPS weights
    shared or one per agent), plus:

    :param mode: ``"ctde"`` (critics see all observations and actions) or ``"dtde"`` (each
        critic sees only its agent); overrides ``policy_kwargs["mode"]``.
    :param equivariant_actor: one flag or one per agent (beyond the paper): the agent's actor is
        its MLP averaged over the group its mirrors generate
        (:mod:`sb3_quadmarl.common.equivariance`), also when deployed.
    :param agent_gamma: one discount per agent (beyond the paper); ``None``: ``gamma`` for all.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MlpPolicy, "MATD3Policy": MATD3Policy}
    policy: MATD3Policy

    def __init__(self, policy: str | type[MATD3Policy], env: GymEnv | str, *args: Any, mode: str = "ctde",
                 equivariant_actor: bool | list[bool] = False, agent_gamma: list[float] | None = None,
                 _init_setup_model: bool = True, **kwargs: Any) -> None:
        self.mode, self.agent_gamma, self.equivariant_actor = mode, agent_gamma, equivariant_actor
        self.agent_names: list[str] | None = None
        super().__init__(policy, env, *args, _init_setup_model=False, **kwargs)
        if _init_setup_model:
            self._setup_model()

    def _read_agents(self) -> None:
        """Agent names and slices from the env's agent spec (or one agent owning everything)."""
        agents = self.env.get_attr("agents")[0] if self.env is not None and self.env.has_attr("agents") else None
        if agents is None:
            self.agent_names, obs_slices, action_slices = ["agent"], [(0, self.observation_space.shape[0])], [(0, self.action_space.shape[0])]
        else:
            self.agent_names = [a.name for a in agents]
            obs_slices = [(a.obs_slice.start, a.obs_slice.stop) for a in agents]
            action_slices = [(a.action_slice.start, a.action_slice.stop) for a in agents]
        self.policy_kwargs = {**self.policy_kwargs, "obs_slices": obs_slices, "action_slices": action_slices}

    def _agent_slices(self) -> list[tuple[str, slice]]:
        single = len(self.agent_names) == 1
        return [("" if single else f"{name}/", slice(*bounds)) for name, bounds in zip(self.agent_names, self.policy.action_slices)]

    def _agent_mirrors(self) -> list[tuple[int, ...]]:
        if self.agent_names == ["agent"]:  # an env without agents: one agent owning everything
            return super()._agent_mirrors()
        return [tuple(k for k, s in enumerate(self.symmetries) if name in s.agents) for name in self.agent_names]

    def _symmetry_policy_kwargs(self) -> dict[str, Any]:
        """``actor_mirrors``: per agent with ``equivariant_actor``, its mirrors on its own slices."""
        n, value = len(self.agent_names), self.equivariant_actor
        flags = list(value) if isinstance(value, (list, tuple)) else [value] * n
        if len(flags) != n or not all(isinstance(f, (bool, np.bool_)) for f in flags):
            raise ValueError(f"equivariant_actor must be true, false or one of them per agent ({n}), got {value!r}")
        if not any(flags):
            return {"actor_mirrors": None}
        obs_slices, action_slices = self.policy_kwargs["obs_slices"], self.policy_kwargs["action_slices"]
        per_agent = []
        for i, (flag, mirrors) in enumerate(zip(flags, self._agent_mirrors())):
            if flag and not mirrors:
                raise ValueError(f"equivariant_actor for agent {self.agent_names[i]}, but the env declares no mirror symmetry that "
                                 f"holds for it ({NO_MIRROR}): set it false")
            (o0, o1), (a0, a1) = obs_slices[i], action_slices[i]
            per_agent.append([
                ((s.obs_index[o0:o1] - o0).tolist(), s.obs_sign[o0:o1].tolist(), (s.action_index[a0:a1] - a0).tolist(), s.action_sign[a0:a1].tolist())
                for s in (self.symmetries[k] for k in mirrors)
            ] if flag else [])
        return {"actor_mirrors": per_agent}

    def _setup_model(self) -> None:
        if self.agent_names is None:  # first construction; load() restores these
            self._read_agents()
        self.policy_kwargs = {**self.policy_kwargs, "mode": self.mode}
        if self.replay_buffer_class is None:
            self.replay_buffer_class = MultiAgentReplayBuffer
        if not issubclass(self.replay_buffer_class, MultiAgentReplayBuffer):
            raise ValueError(f"MATD3 needs a MultiAgentReplayBuffer, got {self.replay_buffer_class.__name__}")
        self.replay_buffer_kwargs = {**self.replay_buffer_kwargs, "n_agents": len(self.agent_names)}
        if self.agent_gamma is not None:
            self.replay_buffer_kwargs["agent_gamma"] = self.agent_gammas()
        super()._setup_model()
        self._episode_agent_returns = np.zeros((self.n_envs, len(self.agent_names)))
        self.ep_agent_return_buffer: deque = deque(maxlen=self._stats_window_size)

    def agent_gammas(self) -> list[float]:
        """Each agent's discount: ``agent_gamma``, or ``gamma`` for all; raises naming a bad value."""
        n, g = len(self.agent_names), self.agent_gamma
        if g is None:
            return [float(self.gamma)] * n
        if not isinstance(g, (list, tuple)) or len(g) != n or not all(
                isinstance(v, (int, float, np.floating)) and not isinstance(v, bool) and np.isfinite(v) and 0.0 < v <= 1.0 for v in g):
            raise ValueError(f"agent_gamma must be a list of one discount in (0, 1] per agent ({n}) or None, got {g!r}")
        return [float(v) for v in g]

    def _critic_loss(self, replay_data: MultiAgentReplayBufferSamples) -> tuple[th.Tensor, Logs]:
        """sum_i sum_k MSE(Q_{i,k}(s, a), y_i), y_i = r_i + gamma_i (1 - d) min_k Q'_{i,k}(s', a')."""
        discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma
        if replay_data.agent_discounts is not None:  # (B, N) -> (N, B, 1), one per agent
            discounts = replay_data.agent_discounts.T.unsqueeze(-1)
        with th.no_grad():
            next_actions = self._smoothed_next_actions(replay_data)
            next_q = th.min(self.critic_target(replay_data.next_observations, next_actions), dim=1, keepdim=True)[0][:, 0]  # (N, B, 1)
            rewards = replay_data.agent_rewards.T.unsqueeze(-1)
            target_q = rewards + (1 - replay_data.dones) * discounts * next_q
        current_q = self.critic(replay_data.observations, replay_data.actions)
        per_agent = [sum(F.mse_loss(current_q[i, k], target_q[i]) for k in range(self.critic.n_critics)) for i in range(len(self.agent_names))]
        logs = {} if len(per_agent) == 1 else {f"train/{name}/critic_loss": loss.item() for name, loss in zip(self.agent_names, per_agent)}
        return sum(per_agent), logs

    def _agent_actor_losses(self, replay_data: MultiAgentReplayBufferSamples) -> tuple[list[th.Tensor], Logs]:
        """Per agent i: -Q_{i,1}(s, a_1, .., pi_i(o_i), .., a_N) + CAPS_i, the other agents'
        actions from the batch (no agent's loss reaches another agent's actor)."""
        obs, groups = replay_data.observations, self._caps_groups()
        actions, penalties, logs = self._caps_penalty(obs, self._temporal_next(replay_data), groups)
        joint = []
        for group in groups:
            a = replay_data.actions.clone()
            a[:, group.actions] = actions[:, group.actions]
            joint.append(a)
        q = self.critic.agent_q1(obs, th.stack(joint))  # (N, B, 1)
        losses = [-q[i].mean() + penalties[i] for i in range(len(joint))]
        if len(losses) > 1:
            logs.update({f"train/{name}/actor_loss": loss.item() for name, loss in zip(self.agent_names, losses)})
        return losses, logs

    def _actor_loss(self, replay_data: MultiAgentReplayBufferSamples) -> tuple[th.Tensor, Logs]:
        losses, logs = self._agent_actor_losses(replay_data)
        return sum(losses), logs

    def _clip_gradients(self, module: th.nn.Module) -> None:
        """Each agent's networks are clipped to ``max_grad_norm`` on their own."""
        clip_grad_norms(module.agent_grads(), self.max_grad_norm)

    def _update_info_buffer(self, infos: list[dict[str, Any]], dones: np.ndarray | None = None) -> None:
        super()._update_info_buffer(infos, dones)
        for k, info in enumerate(infos):
            if "agent_rewards" in info:
                self._episode_agent_returns[k] += info["agent_rewards"]
            if dones is not None and dones[k]:
                self.ep_agent_return_buffer.append(self._episode_agent_returns[k].copy())
                self._episode_agent_returns[k] = 0.0

    def dump_logs(self) -> None:
        if len(self.ep_agent_return_buffer) > 0 and len(self.agent_names) > 1:
            means = np.mean(self.ep_agent_return_buffer, axis=0)
            for name, value in zip(self.agent_names, means):
                self.logger.record(f"rollout/{name}/ep_rew_mean", float(value))
        super().dump_logs()

    def agent_actor(self, agent: int | str) -> th.nn.Module:
        """A copy of one agent's actor, o_i -> a_i in [-1, 1], to deploy it alone.

        :param agent: the agent's index or name.
        """
        i = self.agent_names.index(agent) if isinstance(agent, str) else agent
        return copy.deepcopy(self.actor.agent_network(i)).eval()

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_episode_agent_returns", "ep_agent_return_buffer"]
