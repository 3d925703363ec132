"""A state that is not finite, or an attitude off SO(3), ends the episode with a flag: never silently."""

import gymnasium as gym
import numpy as np

import sb3_quadmarl  # noqa: F401  (registers the envs)
from sb3_quadmarl.envs.core import invalid_states
from sb3_quadmarl.physics import QuadrotorState


def _state(R=None, W=(0.0, 0.0, 0.0), x=(0.0, 0.0, 0.0)) -> QuadrotorState:
    one = lambda v: np.array([v], float)  # noqa: E731
    return QuadrotorState(one(x), one((0.0, 0.0, 0.0)), one(np.eye(3) if R is None else R), one(W))


def test_the_check_flags_nan_and_non_rotations_only():
    assert not invalid_states(_state()).any()
    c, s = np.cos(0.3), np.sin(0.3)
    assert not invalid_states(_state(R=[[c, -s, 0], [s, c, 0], [0, 0, 1]])).any()  # any rotation passes
    assert invalid_states(_state(R=np.diag([1.0, 1.0, 1.0 + 1e-5]))).all()  # a stretch of 1e-5 is no rotation
    assert invalid_states(_state(W=(0.0, np.nan, 0.0))).all()
    assert invalid_states(_state(x=(np.inf, 0.0, 0.0))).all()


def test_a_body_rate_that_breaks_the_integrator_ends_the_episode_flagged():
    """900 rad/s (4.5 rad per 5 ms step), put into the physics past the flight bounds' check, throws
    R off SO(3): the step ends the episode as a crash, says why, and hands back finite numbers for
    the replay buffer."""
    env = gym.make("QuadrotorMARL-v0")
    env.reset(seed=0, options={"state": {}})
    u = env.unwrapped
    spinning = QuadrotorState(np.zeros(3), np.zeros(3), np.eye(3), np.array([0.0, 0.0, 900.0]))
    u._core.backend.reset(0, spinning, u.params)
    obs, reward, terminated, _, info = env.step(np.zeros(5, np.float32))
    assert terminated and info["crashed"] and info["invalid_state"]
    assert np.isfinite(obs).all() and np.isfinite(reward) and np.isfinite(info["agent_rewards"]).all()


def test_ordinary_flight_is_never_flagged():
    env = gym.make("QuadrotorSARL-v0")
    env.reset(seed=1)
    for _ in range(200):
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        assert not info["invalid_state"]
        if terminated or truncated:
            env.reset()
