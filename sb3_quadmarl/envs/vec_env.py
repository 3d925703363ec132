"""A native SB3 VecEnv that steps N quadrotors in one call of the physics kernel."""

from __future__ import annotations

from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from sb3_quadmarl.envs.core import QuadrotorCore, check_action
from sb3_quadmarl.envs.gym_env import TaskViews, step_info

DEFAULT_EPISODE_STEPS = 2000  # 10 s at 200 Hz


class QuadrotorVecEnv(TaskViews, VecEnv):
    """``n_envs`` copies of ``QuadrotorSARL-v0`` / ``QuadrotorMARL-v0`` as one VecEnv, with the
    observations, rewards, infos, seeding and auto-reset of ``DummyVecEnv`` over the gymnasium env.

    :param task: ``"sarl"`` or ``"marl"``.
    :param n_envs: number of vehicles.
    :param max_episode_steps: time limit (truncation) in steps.
    :param kwargs: fields of :class:`~sb3_quadmarl.envs.config.QuadrotorEnvConfig`.
    """

    def __init__(self, task: str, n_envs: int, max_episode_steps: int = DEFAULT_EPISODE_STEPS, **kwargs: Any) -> None:
        self.render_mode = None
        super().__init__(n_envs, *self._make_core(task, n_envs, kwargs))
        self.max_episode_steps = max_episode_steps
        self._rngs = [seeding.np_random(None)[0] for _ in range(n_envs)]
        self._steps = np.zeros(n_envs, dtype=np.int64)
        self._actions = np.zeros((n_envs,) + self.action_space.shape)

    def seed_resets(self, seed: int) -> None:
        """Seed the streams the automatic resets (after a crash or the time limit) draw their random
        starts from, env ``k``'s from ``(seed, k)``; explicit resets' seeds and the physics' noise stay as they are.

        :param seed: the seed.
        """
        self._rngs = [np.random.default_rng([int(seed), k]) for k in range(self.num_envs)]

    @property
    def core(self) -> QuadrotorCore:
        return self._core

    def _reset_env(self, k: int, explicit: bool = False) -> None:
        """Reset env ``k``; seeds and options apply to an ``explicit`` :meth:`reset` only, as in DummyVecEnv."""
        if explicit and self._seeds[k] is not None:
            self._rngs[k] = seeding.np_random(self._seeds[k])[0]
            self._core.backend.seed(k, self._seeds[k])  # the physics' noise too, as the gymnasium env
        self._core.reset_env(k, self._rngs[k], (self._options[k] or None) if explicit else None)
        self._steps[k] = 0

    def reset(self) -> np.ndarray:
        for k in range(self.num_envs):
            self._reset_env(k, explicit=True)
        self._reset_seeds()
        self._reset_options()
        obs = self._core.refresh()
        self.reset_infos = [step_info(self._core, k, None, False) for k in range(self.num_envs)]
        return obs.astype(np.float32)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = check_action(actions, (self.num_envs,) + self.action_space.shape)

    def step_wait(self):
        obs, reward, agent_rewards, crashed = self._core.step(self._actions)
        self._steps += 1
        truncated = self._steps >= self.max_episode_steps
        dones = crashed | truncated
        infos = [step_info(self._core, k, agent_rewards, crashed[k]) for k in range(self.num_envs)]
        obs = obs.astype(np.float32)
        if dones.any():
            for k in np.flatnonzero(dones):
                infos[k]["TimeLimit.truncated"] = bool(truncated[k] and not crashed[k])
                infos[k]["terminal_observation"] = obs[k].copy()
                self._reset_env(k)
            obs = self._core.refresh().astype(np.float32)
        return obs, reward.astype(np.float32), dones, infos

    def _indices(self, indices: VecEnvIndices) -> Sequence[int]:
        return list(self._get_indices(indices))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        value = getattr(self, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(f"QuadrotorVecEnv shares one core between envs; cannot set {attr_name!r} per env")

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        method = getattr(self, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]
