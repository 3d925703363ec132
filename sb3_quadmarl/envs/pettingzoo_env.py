"""PettingZoo views of ``QuadrotorMARL-v0`` (the ``marl`` extra): the translation and yaw agents,
each with its slice of the joint observation and action and its own reward.

    from sb3_quadmarl.envs import parallel_env
    env = parallel_env(physics="pybullet")
    obs, infos = env.reset(seed=0)
    while env.agents:
        obs, rewards, terminations, truncations, infos = env.step({a: env.action_space(a).sample() for a in env.agents})
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

try:
    from pettingzoo import AECEnv, ParallelEnv
    from pettingzoo.utils.conversions import parallel_to_aec
except ImportError as exc:  # an optional extra: say how to get it
    raise ImportError('the PettingZoo view of QuadrotorMARL-v0 needs pettingzoo: pip install -e ".[marl]"') from exc

from sb3_quadmarl.envs.core import check_action
from sb3_quadmarl.envs.initial_states import OPTION_KEYS

JOINT_ENV_ID = "QuadrotorMARL-v0"  # registered by sb3_quadmarl/__init__.py, which Python runs before this module


def _box_part(space: gym.spaces.Box, part: slice) -> gym.spaces.Box:
    """The components ``part`` of a flat Box."""
    return gym.spaces.Box(space.low[part], space.high[part], dtype=space.dtype)


class QuadrotorParallelEnv(ParallelEnv):
    """``QuadrotorMARL-v0`` as a PettingZoo ParallelEnv; every step is one step of the joint env.

    Agent ``i`` observes and acts on its slices of the joint spaces (same units), is rewarded
    ``info["agent_rewards"][i]`` and ends with the joint episode; ``state()`` is the joint observation.

    :param render_mode: the joint env's: ``None``, ``"rgb_array"`` or ``"human"``.
    :param kwargs: ``gym.make`` keywords of the joint env: its options (``physics``, ...) and ``max_episode_steps``.
    """

    metadata = {"name": "quadrotor_marl_v0", "render_modes": ["human", "rgb_array"], "render_fps": 200}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        self.joint = gym.make(JOINT_ENV_ID, render_mode=render_mode, **kwargs)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": self.joint.metadata["render_fps"]}
        self._specs = {spec.name: spec for spec in self.joint.unwrapped.agents}
        self.possible_agents = list(self._specs)
        self.agents: list[str] = []
        self.state_space = self.joint.observation_space
        self.observation_spaces = {name: _box_part(self.state_space, s.obs_slice) for name, s in self._specs.items()}
        self.action_spaces = {name: _box_part(self.joint.action_space, s.action_slice) for name, s in self._specs.items()}
        self._state = np.zeros(self.state_space.shape, self.state_space.dtype)

    def observation_space(self, agent: str) -> gym.spaces.Box:
        """``agent``'s slice of the joint observation space (the same object every call)."""
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> gym.spaces.Box:
        """``agent``'s slice of the joint action space (the same object every call)."""
        return self.action_spaces[agent]

    def state(self) -> np.ndarray:
        """The joint observation o1 || o2 of the last reset or step."""
        return self._state.copy()

    def _split(self, joint_obs: np.ndarray, info: dict) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        """Each agent's observation and a copy of the joint info; keeps the joint observation as the state."""
        self._state = joint_obs
        return {name: joint_obs[s.obs_slice].copy() for name, s in self._specs.items()}, {name: dict(info) for name in self._specs}

    def reset(self, seed: int | None = None, options: dict | None = None):
        """Reset the joint env with ``seed`` and its ``options`` (``state``, ``goal``, ``params``;
        other keys are ignored with a warning)."""
        if options is not None:
            unknown = sorted(set(options) - set(OPTION_KEYS))
            if unknown:
                gym.logger.warn(f"reset options {unknown} are not {JOINT_ENV_ID}'s {list(OPTION_KEYS)}; ignored")
            options = {key: value for key, value in options.items() if key in OPTION_KEYS}
        joint_obs, info = self.joint.reset(seed=seed, options=options)
        self.agents = list(self.possible_agents)
        return self._split(joint_obs, info)

    def step(self, actions: dict[str, np.ndarray]):
        """Step the joint env with every live agent's action; after the episode's end ``agents`` is empty."""
        if not self.agents:
            raise RuntimeError("no live agents: call reset() (the episode has ended, or never started)")
        if set(actions) != set(self.agents):
            raise ValueError(f"step needs one action per live agent {self.agents}, got actions for {sorted(actions)}")
        joint = np.zeros(self.joint.action_space.shape)
        for name, spec in self._specs.items():
            try:
                joint[spec.action_slice] = check_action(actions[name], self.action_spaces[name].shape)
            except ValueError as exc:
                raise ValueError(f"agent {name!r}: {exc}") from exc
        joint_obs, _, terminated, truncated, info = self.joint.step(joint)
        if terminated or truncated:
            self.agents = []
        observations, infos = self._split(joint_obs, info)
        rewards = {name: float(r) for name, r in zip(self._specs, info["agent_rewards"])}
        return observations, rewards, dict.fromkeys(self._specs, terminated), dict.fromkeys(self._specs, truncated), infos

    def render(self) -> np.ndarray | None:
        """The joint env's frame (``"rgb_array"``) or window update (``"human"``)."""
        return self.joint.render()

    def close(self) -> None:
        """Close the joint env (its window, PyBullet's world)."""
        self.joint.close()


def parallel_env(**kwargs: Any) -> QuadrotorParallelEnv:
    """The PettingZoo ParallelEnv view of ``QuadrotorMARL-v0``.

    :param kwargs: :class:`QuadrotorParallelEnv`'s (``render_mode`` and the joint env's ``gym.make`` keywords).
    """
    return QuadrotorParallelEnv(**kwargs)


def aec_env(**kwargs: Any) -> AECEnv:
    """The AEC view: PettingZoo's ``parallel_to_aec`` of :func:`parallel_env` (agents act in turn, the
    joint env steps once all have acted).

    :param kwargs: as :func:`parallel_env`'s.
    """
    return parallel_to_aec(parallel_env(**kwargs))
