"""Replay buffer that keeps each agent's reward next to the joint transition."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.vec_env import VecNormalize


class MultiAgentReplayBufferSamples(NamedTuple):
    """SB3's ``ReplayBufferSamples`` plus ``agent_rewards`` (batch, n_agents)."""

    observations: th.Tensor
    actions: th.Tensor
    next_observations: th.Tensor
    dones: th.Tensor
    rewards: th.Tensor
    discounts: th.Tensor | None
    agent_rewards: th.Tensor


class MultiAgentReplayBuffer(ReplayBuffer):
    """``ReplayBuffer`` storing per-agent rewards from ``info["agent_rewards"]``.

    :param n_agents: number of agents; with one agent and no ``agent_rewards`` in the infos
        the scalar reward is used. All other arguments are ``ReplayBuffer``'s.
    """

    def __init__(self, *args: Any, n_agents: int = 1, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.n_agents = n_agents
        self.agent_rewards = np.zeros((self.buffer_size, self.n_envs, n_agents), dtype=np.float32)

    def add(self, obs, next_obs, action, reward, done, infos: list[dict[str, Any]]) -> None:
        pos = self.pos
        for k, info in enumerate(infos):
            if "agent_rewards" in info:
                r = np.asarray(info["agent_rewards"], dtype=np.float32)
                if r.shape != (self.n_agents,):
                    raise ValueError(f"info['agent_rewards'] must have shape ({self.n_agents},), got {r.shape}")
                self.agent_rewards[pos, k] = r
            elif self.n_agents == 1:
                self.agent_rewards[pos, k] = reward[k]
            else:
                raise ValueError(f"a {self.n_agents}-agent buffer needs info['agent_rewards'] from the env")
        super().add(obs, next_obs, action, reward, done, infos)

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> MultiAgentReplayBufferSamples:
        # SB3 draws the env column of each sample inside _get_samples: replay that draw so the
        # agent rewards come from the same transitions (and the RNG stream stays TD3's)
        before = np.random.get_state()
        samples = super()._get_samples(batch_inds, env)
        after = np.random.get_state()
        np.random.set_state(before)
        env_indices = np.random.randint(0, high=self.n_envs, size=(len(batch_inds),))
        np.random.set_state(after)
        agent_rewards = self._normalize_reward(self.agent_rewards[batch_inds, env_indices], env)
        return MultiAgentReplayBufferSamples(*samples, agent_rewards=self.to_torch(agent_rewards))
