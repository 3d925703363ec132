"""Gymnasium envs ``QuadrotorSARL-v0`` and ``QuadrotorMARL-v0`` (one vehicle each)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from sb3_quadmarl.dynamics.params import QuadrotorParams
from sb3_quadmarl.envs.config import QuadrotorEnvConfig
from sb3_quadmarl.envs.core import QuadrotorCore, check_action
from sb3_quadmarl.envs.observation_builder import X_LIM
from sb3_quadmarl.envs.rendering import FrameRenderer, HumanWindow, RealTimeClock, Scene, has_display
from sb3_quadmarl.envs.symmetry import Symmetry
from sb3_quadmarl.envs.tasks import AgentSpec
from sb3_quadmarl.physics.base import QuadrotorState


def step_info(core: QuadrotorCore, k: int, agent_rewards: np.ndarray | None, crashed: bool) -> dict[str, Any]:
    """The info dict of env ``k``: commanded motor thrusts, true errors [m, rad], crash flags and,
    for more than one agent, ``agent_rewards``."""
    info = {
        "motor_thrusts": core.thrusts[k].copy(),
        "e_x": core.true_err.e_x[k].copy(),
        "e_b1": float(core.true_err.e_b1[k]),
        "crashed": bool(crashed),
        "invalid_state": bool(core.invalid[k]),
    }
    if agent_rewards is not None and agent_rewards.shape[1] > 1:
        info["agent_rewards"] = agent_rewards[k].copy()
    return info


class TaskViews:
    """The task's agents, mirrors and action maps, shared by the gymnasium env and the VecEnv."""

    _core: QuadrotorCore

    def _make_core(self, task: str, n_envs: int, kwargs: dict[str, Any]) -> tuple[gym.spaces.Box, gym.spaces.Box]:
        """Build ``config`` and the core from ``gym.make`` keywords; returns the observation and action spaces."""
        self.config = QuadrotorEnvConfig.from_kwargs(**kwargs)
        self._core = QuadrotorCore(task, n_envs, self.config)
        t = self._core.task
        return gym.spaces.Box(-1.0, 1.0, (t.obs_dim,), np.float32), gym.spaces.Box(-1.0, 1.0, (t.action_dim,), np.float32)

    def close(self) -> None:
        self._core.backend.close()

    @property
    def agents(self) -> tuple[AgentSpec, ...]:
        """Each agent's observation and action slice and nominal action."""
        return self._core.task.agents

    @property
    def observation_columns(self) -> dict[str, list[int]]:
        """Each named observation field's columns (``e_x``, ``e_b1``, ...), for ``critic_zoom``."""
        return self._core.task.observation_columns

    @property
    def nominal_action(self) -> np.ndarray:
        """The paper's nominal action a_bar (hover thrust, zero moments) in action scale."""
        return self._core.task.nominal_action

    @property
    def symmetries(self) -> tuple[Symmetry, ...]:
        """The mirrors that map this env onto itself, for ``lambda_sym`` (none for SARL)."""
        return self._core.task.symmetries

    def action_to_physical(self, action: np.ndarray) -> np.ndarray:
        """Actions in [-1, 1] to physical units (motor thrusts; or f, tau, M3 for MARL)."""
        return self._core.task.action_to_physical(action)

    def physical_to_action(self, physical: np.ndarray) -> np.ndarray:
        return self._core.task.physical_to_action(physical)


class QuadrotorEnv(TaskViews, gym.Env):
    """A quadrotor flying to a goal (x_d, v_d, b1d, Omega_d) at 200 Hz.

    ``reset(options={"state": {x, v, R, W}, "goal": {x, v, b1, W}, "params": QuadrotorParams})``
    sets an exact start and goal (docs/envs.md); :meth:`set_goal` shifts the goal mid-episode.

    :param render_mode: ``None``, ``"rgb_array"`` (frames, one per step) or ``"human"`` (a live
        window paced to real time; PyBullet's GUI with ``physics="pybullet"``).
    :param kwargs: the fields of :class:`~sb3_quadmarl.envs.config.QuadrotorEnvConfig`.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 200}
    task_name = ""

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self._shows_window = render_mode == "human" and has_display()
        if render_mode == "human" and not self._shows_window:
            gym.logger.warn('render_mode="human": no display here (DISPLAY or WAYLAND_DISPLAY is not set), so no window '
                            'is shown; render_mode="rgb_array" gives frames for a video')
        if self._shows_window and kwargs.get("physics") == "pybullet":  # Bullet's GUI is the window
            kwargs = {**kwargs, "physics_kwargs": {**kwargs.get("physics_kwargs", {}), "gui": True}}
        self.render_mode = render_mode
        self.observation_space, self.action_space = self._make_core(self.task_name, 1, kwargs)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.config.dt)}
        self._steps = 0  # control steps since the last reset (the frame's clock)
        self._crashed = False
        self._renderer: FrameRenderer | None = None
        self._window: HumanWindow | RealTimeClock | None = None
        self._needs_reset = True

    @property
    def state(self) -> QuadrotorState:
        """The true physical state (copies; paper frame, SI units)."""
        return self._core.state(0)

    @property
    def sensed_state(self) -> QuadrotorState:
        """The state as the sensors report it (noise, delay), which the observation is built from (copies)."""
        return self._core.backend.sensed_state[0]

    @property
    def params(self) -> QuadrotorParams:
        return self._core.params[0]

    @property
    def goal(self):
        return self._core.goals[0]

    def set_goal(self, **goal: Any) -> np.ndarray:
        """Shift the goal (any of x, v, b1, W); returns the new observation."""
        self._core.set_goal(0, **goal)
        return self._core.obs[0].astype(np.float32)

    def close(self) -> None:
        if isinstance(self._window, HumanWindow):
            self._window.close()
        super().close()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._core.backend.seed(0, seed)
        self._core.reset_env(0, self.np_random, options)
        obs = self._core.refresh()
        self._needs_reset = False
        self._steps, self._crashed = 0, False
        if self.render_mode == "human":
            self.render()
        return obs[0].astype(np.float32), step_info(self._core, 0, None, False)

    def step(self, action):
        if self._needs_reset:
            raise RuntimeError("call reset() before step() (and after an episode has terminated)")
        a = check_action(action, self.action_space.shape)
        obs, reward, agent_rewards, crashed = self._core.step(a[None])
        terminated = bool(crashed[0])
        self._needs_reset = terminated
        self._steps, self._crashed = self._steps + 1, terminated
        info = step_info(self._core, 0, agent_rewards, terminated)
        if self.render_mode == "human":
            self.render()
        return obs[0].astype(np.float32), float(reward[0]), terminated, False, info

    def scene(self) -> Scene:
        """What a frame shows now: true state, goal, errors (paper frame, SI units)."""
        core, state = self._core, self._core.backend.state
        return Scene(x=state.x[0].copy(), R=state.R[0].copy(), x_goal=core.x_d[0].copy(), R_goal=core.R_goal[0].copy(),
                     arm=self.params.d, bounds=X_LIM, t=self._steps * self.config.dt,
                     e_x=core.true_err.e_x[0].copy(), e_b1=float(core.true_err.e_b1[0]), crashed=self._crashed)

    def render(self) -> np.ndarray | None:
        """An RGB frame (height, width, 3) for ``"rgb_array"``; ``None`` otherwise (``"human"`` updates the window)."""
        if self.render_mode is None:
            gym.logger.warn('render() was called without a render mode; pass render_mode="rgb_array" or "human" to gym.make')
            return None
        t = self._steps * self.config.dt
        if self.render_mode == "human" and not self._shows_window:
            return None
        if self.render_mode == "human" and self.config.physics == "pybullet":
            self._core.backend.show_goal(0, self._core.x_d[0], self._core.R_goal[0][:, 0])
            self._window = self._window or RealTimeClock()
            self._window.tick(t)
            return None
        self._renderer = self._renderer or FrameRenderer()
        if self.render_mode == "rgb_array":
            return self._renderer.draw(self.scene())
        self._window = self._window or HumanWindow(type(self).__name__)
        if self._window.due(t):
            self._window.show(self._renderer.draw(self.scene()), t)
        return None


class QuadrotorSARLEnv(QuadrotorEnv):
    """SARL: one agent, action = 4 motor thrusts, observation (e_x, e_Ix, e_v, R, e_W, e_b1, e_Ib1)."""

    task_name = "sarl"


class QuadrotorMARLEnv(QuadrotorEnv):
    """Joint-action env for DTDE/CTDE: action (a1 = (f, tau), a2 = M3), observation o1 || o2,
    per-agent rewards in ``info["agent_rewards"]`` (the scalar reward is their mean)."""

    task_name = "marl"
