"""The core of the gymnasium envs and the VecEnv: N vehicles, goals, integrals and errors, one backend."""

from __future__ import annotations

import numpy as np

from sb3_quadmarl.dynamics.params import QuadrotorParams
from sb3_quadmarl.envs.config import QuadrotorEnvConfig
from sb3_quadmarl.envs.errors import ErrorState, advance_integrals, compute_errors
from sb3_quadmarl.envs.initial_states import OPTION_KEYS, Goal, check_start_in_bounds, parse_goal, parse_state, sample_state
from sb3_quadmarl.envs.observation_builder import FeatureMatrix, carry_integral
from sb3_quadmarl.envs.rewards import CRASH_PENALTY, RewardMatrix
from sb3_quadmarl.envs.tasks import TASKS, QuadrotorTask
from sb3_quadmarl.physics.base import QuadrotorState, make_backend

ROTATION_TOL = 1e-6  # max |R^T R - I|: RK4 and one Newton-Schulz step keep it near 1e-15


def invalid_states(state: QuadrotorState) -> np.ndarray:
    """Per env: a non-finite x, v, R or W, or an R that is no longer a rotation."""
    finite = np.isfinite(state.x).all(axis=-1) & np.isfinite(state.v).all(axis=-1) & np.isfinite(state.W).all(axis=-1)
    finite &= np.isfinite(state.R).all(axis=(-2, -1))
    RtR = np.einsum("nji,njk->nik", state.R, state.R)
    orthonormal = np.abs(RtR - np.eye(3)).max(axis=(-2, -1)) <= ROTATION_TOL
    return ~(finite & orthonormal)


def check_action(action, shape: tuple[int, ...]) -> np.ndarray:
    """Actions as float64 clipped to [-1, 1]; wrong shapes, NaN/inf and non-real dtypes raise ``ValueError``.

    :param action: the action(s) given to ``step``. :param shape: the shape they must have.
    """
    raw = np.asarray(action)
    if raw.dtype.kind not in "iuf":  # a float64 cast would drop a complex action's imaginary part
        raise ValueError(f"action must be real numbers (float or int), got dtype {raw.dtype} (shape {raw.shape})")
    a = raw.astype(np.float64, copy=False)
    if a.shape != shape:
        raise ValueError(f"action must have shape {shape}, got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"action must be finite, got {np.asarray(action)!r}")
    return np.minimum(np.maximum(a, -1.0), 1.0)


class QuadrotorCore:
    """``n_envs`` quadrotors of one task, with physics from the backend named in ``cfg``."""

    def __init__(self, task: str, n_envs: int, cfg: QuadrotorEnvConfig) -> None:
        if task not in TASKS:
            raise ValueError(f"unknown task {task!r}; available: {sorted(TASKS)}")
        self.cfg = cfg
        self.task: QuadrotorTask = TASKS[task](cfg)
        self.n_envs = n = n_envs
        self.backend = make_backend(cfg.physics, n, cfg.dt, **cfg.physics_kwargs)
        self.params = [cfg.nominal] * n
        self.goals = [parse_goal(None)] * n
        self.x_d, self.v_d, self.W_d = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
        self.R_goal = np.tile(np.eye(3), (n, 1, 1))
        self.T_min, self.T_max = np.full((n, 1), cfg.nominal.T_min), np.full((n, 1), cfg.nominal.T_max)
        self.err = ErrorState(n)  # from the sensed state: observations, rewards, crashes
        self.true_err = ErrorState(n) if self.backend.has_sensor_model else self.err  # for metrics
        self._e_x_prev, self._e_b1_prev = np.zeros((n, 3)), np.zeros(n)
        self.thrusts = np.zeros((n, 4))  # the motors' clipped commands
        self.features = FeatureMatrix(self.task.field_names, n)
        self._obs_columns = self.features.columns_of(self.task.layouts)
        self._rewards = RewardMatrix(self.task.reward_weights, self.features.columns, self.features.values.shape[1])
        self.obs = np.zeros((n, self.task.obs_dim))
        self.invalid = np.zeros(n, dtype=bool)  # state not finite, or R no rotation: the episode ends

    def reset_env(self, k: int, rng: np.random.Generator, options: dict | None = None) -> None:
        """Start env ``k`` from ``options`` (keys ``state``, ``goal``, ``params``) or at random; then call :meth:`refresh`."""
        options = {} if options is None else options
        if not isinstance(options, dict):
            raise ValueError(f"reset options must be a dict, got {type(options).__name__}")
        unknown = sorted(set(options) - set(OPTION_KEYS))
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; valid: {list(OPTION_KEYS)}")
        goal = parse_goal(options.get("goal"))
        params = options.get("params")
        if params is None:
            c = self.cfg
            params = c.nominal.randomized(rng, c.randomization_spread) if c.domain_randomization else c.nominal
        elif not isinstance(params, QuadrotorParams):
            raise ValueError(f"reset option params must be a QuadrotorParams, got {type(params).__name__}")
        if options.get("state") is not None:  # an exact start (evaluation)
            state = parse_state(options["state"], goal)
            check_start_in_bounds(state, goal)  # else it crashes on its first step
        else:
            state = sample_state(self.cfg.init, goal, rng)
        self.params[k] = params
        self.T_min[k], self.T_max[k] = params.T_min, params.T_max
        self.backend.reset(k, state, params)
        self._set_goal_arrays(k, goal)
        self.err.I_x[k], self.err.I_b1[k] = 0.0, 0.0  # every episode starts with zero integrals (the paper)

    def set_goal(self, k: int, **goal) -> None:
        """Shift env ``k``'s goal mid-episode (any of x, v, b1, W); integrals carry over."""
        new = parse_goal(goal, current=self.goals[k])
        self.err.I_x[k] = carry_integral(self.err.I_x[k], self.R_goal[k], new.frame)  # integrals are kept in the goal frame
        self._set_goal_arrays(k, new)
        self.refresh()

    def _set_goal_arrays(self, k: int, goal: Goal) -> None:
        self.goals[k] = goal
        self.x_d[k], self.v_d[k], self.W_d[k], self.R_goal[k] = goal.x, goal.v, goal.W, goal.frame

    def refresh(self) -> np.ndarray:
        """Recompute errors and observations from the current state without integrating."""
        self._compute_errors()
        self._e_x_prev[:], self._e_b1_prev[:] = self.err.e_x, self.err.e_b1
        return self._observe()

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Apply checked actions (N, action_dim); return (obs, reward, agent_rewards, crashed)."""
        err, cfg = self.err, self.cfg
        commanded = self.task.commanded_thrusts(actions, err, self.backend.sensed_state.W)
        np.minimum(np.maximum(commanded, self.T_min), self.T_max, out=self.thrusts)  # the motors' true limits
        self.backend.step(self.thrusts)
        self.invalid = invalid_states(self.backend.state)
        self._compute_errors()
        advance_integrals(err, self._e_x_prev, self._e_b1_prev, cfg.alpha, cfg.dt)
        obs = self._observe()
        agent_rewards = self._rewards(self.features.values)
        reward = agent_rewards.mean(axis=1)
        crashed = self.features.out_of_bounds() | self.invalid
        if self.invalid.any():  # NaN would poison the replay buffer, even times a done of 1
            obs[self.invalid] = 0.0
        if crashed.any():
            reward[crashed] = -CRASH_PENALTY
            agent_rewards[crashed] = -CRASH_PENALTY
        return obs, reward, agent_rewards, crashed

    def _compute_errors(self) -> None:
        pairs = [(self.backend.sensed_state, self.err)]
        if self.true_err is not self.err:
            pairs.append((self.backend.state, self.true_err))
        for s, e in pairs:
            compute_errors(s.x, s.v, s.R, s.W, self.x_d, self.v_d, self.W_d, self.R_goal, e.e_x, e.e_v, e.e_W, e.R_rel, e.e_w12, e.e_b1, e.e_b3)

    def _observe(self) -> np.ndarray:
        features = self.features.update(self.err)
        self.obs = features[:, self._obs_columns]
        return self.obs

    def state(self, k: int) -> QuadrotorState:
        """Physical state of env ``k`` (copies; paper frame, SI units)."""
        return self.backend.state[k]
