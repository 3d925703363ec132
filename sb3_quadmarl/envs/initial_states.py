"""Goals, the goal (commanded-heading) frame, initial-state sampling and reset options."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sb3_quadmarl.dynamics.so3 import is_rotation, project_to_so3, rotation_from_euler
from sb3_quadmarl.envs.config import FLIGHT_BOUNDS, InitialStateDistribution, as_vector
from sb3_quadmarl.envs.observation_builder import heading_frame, horizontal_heading
from sb3_quadmarl.physics.base import QuadrotorState

STATE_KEYS = ("x", "v", "R", "W")
GOAL_KEYS = ("x", "v", "b1", "W")
OPTION_KEYS = ("state", "goal", "params")


@dataclass
class Goal:
    """Desired position x, velocity v, heading b1 (horizontal unit vector) and body rate W."""

    x: np.ndarray
    v: np.ndarray
    b1: np.ndarray
    W: np.ndarray

    @property
    def frame(self) -> np.ndarray:
        """R_G: rotation about e3 taking e1 to b1d (the deployed observation builder's)."""
        return heading_frame(self.b1)


def parse_goal(spec: dict | None, current: Goal | None = None) -> Goal:
    """Goal from a dict with any of x, v, b1, W; missing keys keep ``current`` (else rest/e1)."""
    spec = {} if spec is None else dict(spec)
    unknown = sorted(set(spec) - set(GOAL_KEYS))
    if unknown:
        raise ValueError(f"unknown goal key(s) {unknown}; valid: {list(GOAL_KEYS)}")
    base = current or Goal(np.zeros(3), np.zeros(3), np.array([1.0, 0.0, 0.0]), np.zeros(3))
    return Goal(
        x=as_vector(spec.get("x"), "goal x", base.x),
        v=as_vector(spec.get("v"), "goal v", base.v),
        b1=horizontal_heading(as_vector(spec["b1"], "goal b1", None)) if spec.get("b1") is not None else base.b1.copy(),
        W=as_vector(spec.get("W"), "goal W", base.W),
    )


def parse_state(spec: dict, goal: Goal) -> QuadrotorState:
    """Exact initial state from a dict with any of x, v, R, W; missing keys are at rest at the goal."""
    unknown = sorted(set(spec) - set(STATE_KEYS))
    if unknown:
        raise ValueError(f"unknown state key(s) {unknown}; valid: {list(STATE_KEYS)}")
    R = np.eye(3)
    if spec.get("R") is not None:
        R = np.asarray(spec["R"], dtype=float)
        if R.shape != (3, 3) or not is_rotation(R):
            raise ValueError(f"state R must be a 3x3 rotation matrix (R^T R = I, det R = 1), got {spec['R']!r}")
        R = project_to_so3(R)
    return QuadrotorState(
        x=as_vector(spec.get("x"), "state x", goal.x),
        v=as_vector(spec.get("v"), "state v", (0.0, 0.0, 0.0)),
        R=R,
        W=as_vector(spec.get("W"), "state W", (0.0, 0.0, 0.0)),
    )


def check_start_in_bounds(state: QuadrotorState, goal: Goal) -> None:
    """Refuse an exact start ``state`` outside the flight bounds around ``goal`` (a crash on the first step)."""
    G = goal.frame
    errors = (("x", G.T @ (state.x - goal.x), "x_lim"), ("v", G.T @ (state.v - goal.v), "v_lim"), ("W", state.W - goal.W, "W_lim"))
    for key, error, bound in errors:
        limit = FLIGHT_BOUNDS[bound]
        if np.abs(error).max() >= limit:
            raise ValueError(f"reset option state {key} = {getattr(state, key).tolist()} is outside the flight bounds: its error "
                             f"from the goal, {np.round(error, 6).tolist()} (goal frame), must stay under {bound} = {limit} per axis")


def sample_state(dist: InitialStateDistribution, goal: Goal, rng: np.random.Generator) -> QuadrotorState:
    """A training start around ``goal`` (see :class:`InitialStateDistribution`)."""
    hover = rng.uniform() < dist.hover_probability
    x = goal.x if hover else goal.x + goal.frame @ rng.uniform(-dist.position, dist.position, 3)
    tilt = 0.0 if hover else np.deg2rad(dist.tilt_deg)
    roll, pitch = rng.uniform(-tilt, tilt, 2)
    yaw = rng.uniform(-1.0, 1.0) * np.deg2rad(dist.yaw_error_deg)
    R = goal.frame @ rotation_from_euler(roll, pitch, yaw)
    v = rng.uniform(-dist.velocity, dist.velocity, 3)
    return QuadrotorState(x=np.array(x, dtype=float), v=v, R=R, W=rng.uniform(-dist.body_rate, dist.body_rate, 3))
