"""Gymnasium envs ``QuadrotorSARL-v0`` and ``QuadrotorMARL-v0`` (one vehicle each)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from sb3_quadmarl.dynamics.params import QuadrotorParams
from sb3_quadmarl.envs.config import QuadrotorEnvConfig
from sb3_quadmarl.envs.core import QuadrotorCore, check_action
from sb3_quadmarl.envs.tasks import AgentSpec
from sb3_quadmarl.physics.base import QuadrotorState


def step_info(core: QuadrotorCore, k: int, agent_rewards: np.ndarray | None, crashed: bool) -> dict[str, Any]:
    """The info dict of env ``k``: commanded motor thrusts, true errors [m, rad], crash flag
    and, for more than one agent, ``agent_rewards``."""
    info = {
        "motor_thrusts": core.thrusts[k].copy(),
        "e_x": core.true_err.e_x[k].copy(),
        "e_b1": float(core.true_err.e_b1[k]),
        "crashed": bool(crashed),
    }
    if agent_rewards is not None and agent_rewards.shape[1] > 1:
        info["agent_rewards"] = agent_rewards[k].copy()
    return info


class QuadrotorEnv(gym.Env):
    """A quadrotor flying to a goal (x_d, v_d, b1d, Omega_d) at 200 Hz.

    Keyword arguments are the fields of :class:`~sb3_quadmarl.envs.config.QuadrotorEnvConfig`
    (``domain_randomization``, ``physics``, ``heading_error_obs``, reward weights, ...).

    ``reset(options={"state": {...}, "goal": {...}, "params": QuadrotorParams})`` sets an exact
    start (keys x, v, R, W; paper frame, SI units) and goal (keys x, v, b1, W); any may be left
    out. :meth:`set_goal` shifts the goal during an episode (tracking by goal shifting).
    """

    metadata = {"render_modes": []}
    task_name = ""

    def __init__(self, **kwargs: Any) -> None:
        self.config = QuadrotorEnvConfig.from_kwargs(**kwargs)
        self._core = QuadrotorCore(self.task_name, 1, self.config)
        task = self._core.task
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (task.obs_dim,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (task.action_dim,), np.float32)
        self._needs_reset = True

    @property
    def agents(self) -> tuple[AgentSpec, ...]:
        """Agent specs: observation and action slice and nominal action of each agent."""
        return self._core.task.agents

    @property
    def nominal_action(self) -> np.ndarray:
        """The paper's nominal action a_bar (hover thrust, zero moments) in action scale."""
        return self._core.task.nominal_action

    @property
    def state(self) -> QuadrotorState:
        """The true physical state (copies; paper frame, SI units)."""
        return self._core.state(0)

    @property
    def sensed_state(self) -> QuadrotorState:
        """The state as the sensors report it (noise, delay): what the observation is built
        from, and what a deployed ``ObservationBuilder`` is fed (copies)."""
        return self._core.backend.sensed_state[0]

    @property
    def params(self) -> QuadrotorParams:
        return self._core.params[0]

    @property
    def goal(self):
        return self._core.goals[0]

    def action_to_physical(self, action: np.ndarray) -> np.ndarray:
        """Actions in [-1, 1] to physical units (motor thrusts; or f, tau, M3 for MARL)."""
        return self._core.task.action_to_physical(action)

    def physical_to_action(self, physical: np.ndarray) -> np.ndarray:
        return self._core.task.physical_to_action(physical)

    def set_goal(self, **goal: Any) -> np.ndarray:
        """Shift the goal (any of x, v, b1, W); returns the new observation."""
        self._core.set_goal(0, **goal)
        return self._core.obs[0].astype(np.float32)

    def close(self) -> None:
        self._core.backend.close()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._core.reset_env(0, self.np_random, options)
        obs = self._core.refresh()
        self._needs_reset = False
        return obs[0].astype(np.float32), step_info(self._core, 0, None, False)

    def step(self, action):
        if self._needs_reset:
            raise RuntimeError("call reset() before step() (and after an episode has terminated)")
        a = check_action(action, self.action_space.shape)
        obs, reward, agent_rewards, crashed = self._core.step(a[None])
        terminated = bool(crashed[0])
        self._needs_reset = terminated
        info = step_info(self._core, 0, agent_rewards, terminated)
        return obs[0].astype(np.float32), float(reward[0]), terminated, False, info


class QuadrotorSARLEnv(QuadrotorEnv):
    """SARL: one agent, action = 4 motor thrusts, observation (e_x, e_Ix, e_v, R, e_W[, e_b1, e_Ib1])."""

    task_name = "sarl"


class QuadrotorMARLEnv(QuadrotorEnv):
    """Joint-action env for DTDE/CTDE: action (a1 = (f, tau), a2 = M3), observation o1 || o2,
    per-agent rewards in ``info["agent_rewards"]`` (the scalar reward is their mean)."""

    task_name = "marl"
