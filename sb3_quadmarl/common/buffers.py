"""Replay buffer that keeps each agent's reward next to the joint transition, with n-step returns."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.vec_env import VecNormalize


class MultiAgentReplayBufferSamples(NamedTuple):
    """SB3's ``ReplayBufferSamples`` plus ``agent_rewards`` (batch, n_agents); with n-step returns
    ``step_next_observations`` (s_{t+1}, while ``next_observations`` is the bootstrap's s_{t+k}),
    and with ``agent_gamma`` ``agent_discounts`` (batch, n_agents): each agent's gamma_i^k."""

    observations: th.Tensor
    actions: th.Tensor
    next_observations: th.Tensor
    dones: th.Tensor
    rewards: th.Tensor
    discounts: th.Tensor | None
    agent_rewards: th.Tensor
    step_next_observations: th.Tensor | None = None
    agent_discounts: th.Tensor | None = None


class MultiAgentReplayBuffer(ReplayBuffer):
    """``ReplayBuffer`` storing per-agent rewards from ``info["agent_rewards"]``.

    :param n_agents: number of agents; with one agent and no ``agent_rewards`` in the infos
        the scalar reward is used.
    :param n_steps: sample n-step returns (cut as SB3's ``NStepReplayBuffer`` cuts them) of the joint
        and of each agent's reward; 1 samples one-step transitions exactly as ``ReplayBuffer`` does.
    :param gamma: the discount of the n-step returns (the algorithm's).
    :param agent_gamma: one discount per agent for the agents' returns and bootstraps; ``None``:
        ``gamma`` for all. The joint reward keeps ``gamma``.
    All other arguments are ``ReplayBuffer``'s.
    """

    agent_gamma: tuple[float, ...] | None = None

    def __init__(self, *args: Any, n_agents: int = 1, n_steps: int = 1, gamma: float = 0.99, agent_gamma: list[float] | None = None,
                 **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if int(n_steps) != n_steps or n_steps < 1:
            raise ValueError(f"n_steps must be an integer >= 1, got {n_steps!r}")
        if n_steps > 1 and self.optimize_memory_usage:
            raise ValueError("n-step returns need every transition's own next observation: set optimize_memory_usage=False")
        self.n_agents, self.n_steps, self.gamma = n_agents, int(n_steps), float(gamma)
        self.agent_rewards = np.zeros((self.buffer_size, self.n_envs, n_agents), dtype=np.float32)
        if agent_gamma is not None:
            if len(agent_gamma) != n_agents or not all(np.isfinite(g) and 0.0 < g <= 1.0 for g in agent_gamma):
                raise ValueError(f"agent_gamma must be one discount in (0, 1] per agent ({n_agents}), got {agent_gamma!r}")
            self.agent_gamma = tuple(float(g) for g in agent_gamma)

    def add(self, obs, next_obs, action, reward, done, infos: list[dict[str, Any]]) -> None:
        for k, info in enumerate(infos):
            if "agent_rewards" in info:
                r = np.asarray(info["agent_rewards"], dtype=np.float32)
                if r.shape != (self.n_agents,):
                    raise ValueError(f"info['agent_rewards'] must have shape ({self.n_agents},), got {r.shape}")
                self.agent_rewards[self.pos, k] = r
            elif self.n_agents == 1:
                self.agent_rewards[self.pos, k] = reward[k]
            else:
                raise ValueError(f"a {self.n_agents}-agent buffer needs info['agent_rewards'] from the env")
        super().add(obs, next_obs, action, reward, done, infos)

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> MultiAgentReplayBufferSamples:
        if self.n_steps > 1 or self.agent_gamma is not None:
            return self._window_samples(batch_inds, np.random.randint(0, self.n_envs, size=batch_inds.shape), env)  # as NStepReplayBuffer draws them
        # replay SB3's draw of each sample's env column, so the agent rewards match (and the RNG stream stays TD3's)
        before = np.random.get_state()
        samples = super()._get_samples(batch_inds, env)
        after = np.random.get_state()
        np.random.set_state(before)
        env_indices = np.random.randint(0, high=self.n_envs, size=(len(batch_inds),))
        np.random.set_state(after)
        agent_rewards = self._normalize_reward(self.agent_rewards[batch_inds, env_indices], env)
        return MultiAgentReplayBufferSamples(*samples, agent_rewards=self.to_torch(agent_rewards))

    def _window_samples(self, batch_inds: np.ndarray, env_indices: np.ndarray, env: VecNormalize | None) -> MultiAgentReplayBufferSamples:
        """The transitions (``batch_inds``, ``env_indices``) with their n-step returns."""
        indices, inside, last = _n_step_window(self, batch_inds, env_indices)
        weights, discounts = _discounting(inside, self.gamma)
        agent_weights, agent_discounts = weights[..., None], discounts
        if self.agent_gamma is not None:  # the same windows, each agent's own discount
            agent_weights, agent_discounts = _discounting(inside, np.array(self.agent_gamma))
        column = env_indices[:, None]
        rewards = (self._normalize_reward(self.rewards[indices, column], env) * weights).sum(axis=1, keepdims=True)
        agent_rewards = (self._normalize_reward(self.agent_rewards[indices, column], env) * agent_weights).sum(axis=1)
        dones = self.dones[last, env_indices] * (1.0 - self.timeouts[last, env_indices])  # a time-out bootstraps
        return MultiAgentReplayBufferSamples(
            observations=self.to_torch(self._normalize_obs(self.observations[batch_inds, env_indices], env)),
            actions=self.to_torch(self.actions[batch_inds, env_indices]),
            next_observations=self.to_torch(self._normalize_obs(self.next_observations[last, env_indices], env)),
            dones=self.to_torch(dones[:, None].astype(np.float32)),
            rewards=self.to_torch(rewards),
            discounts=self.to_torch(discounts),
            agent_rewards=self.to_torch(agent_rewards),
            step_next_observations=self.to_torch(self._normalize_obs(self.next_observations[batch_inds, env_indices], env)),
            agent_discounts=None if self.agent_gamma is None else self.to_torch(agent_discounts),
        )


def _n_step_window(buffer: ReplayBuffer, batch_inds: np.ndarray, env_indices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Storage rows (B, n) of each sampled transition's window, which of them lie inside it (B, n:
    up to the episode's end or the newest transition) and the row of its last transition (B,)."""
    steps = np.arange(buffer.n_steps).reshape(1, -1)
    indices = (batch_inds[:, None] + steps) % buffer.buffer_size
    column = env_indices[:, None]
    ended = np.logical_or(buffer.dones[indices, column], buffer.timeouts[indices, column])
    ended |= indices == (buffer.pos - 1) % buffer.buffer_size  # what follows the newest one is not its episode yet
    length = np.where(ended.any(axis=1), ended.argmax(axis=1), buffer.n_steps - 1)  # offset of the window's last transition
    return indices, steps <= length[:, None], (batch_inds + length) % buffer.buffer_size


def _discounting(inside: np.ndarray, gamma: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """gamma^j weights of the window's rewards (0 outside it; (B, n, A) with one gamma per agent) and
    the bootstrap's gamma^k ((B, 1) or (B, A))."""
    n_steps = inside.shape[1]
    if np.ndim(gamma):  # one discount per agent: a column each
        gamma = np.asarray(gamma, dtype=np.float32)
        weights = gamma ** np.arange(n_steps, dtype=np.float32).reshape(1, -1, 1) * inside[..., None]
    else:
        weights = gamma ** np.arange(n_steps, dtype=np.float32).reshape(1, -1) * inside
    return weights, gamma ** inside.sum(axis=1, keepdims=True).astype(np.float32)
