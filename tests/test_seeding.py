"""reset(seed=...) seeds every random source, PyBullet's gap effects included; gymnasium's checker."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from sb3_quadmarl.controllers import GeometricController
from sb3_quadmarl.envs import QuadrotorVecEnv
from sb3_quadmarl.evaluation import ProtocolConfig, run_protocol

PHYSICS = [({}, "ode"), ({"physics": "pybullet", "physics_kwargs": {"preset": "matched"}}, "pybullet matched"),
           ({"physics": "pybullet", "physics_kwargs": {"preset": "realistic"}}, "pybullet realistic")]


@pytest.mark.parametrize("env_id", ["QuadrotorSARL-v0", "QuadrotorMARL-v0"])
@pytest.mark.parametrize("kwargs", [k for k, _ in PHYSICS], ids=[name for _, name in PHYSICS])
def test_gymnasium_check_env_passes(env_id, kwargs):
    env = gym.make(env_id, render_mode="rgb_array", **kwargs)
    try:
        check_env(env.unwrapped)  # reset/step determinism, spaces, and every declared render mode
    finally:
        env.close()


def _rollout(env, seed, steps=15):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(steps):
        obs, *_ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        out.append(obs)
    return np.array(out)


def test_seed_fixes_the_sensor_noise_of_pybullet():
    env = gym.make("QuadrotorSARL-v0", physics="pybullet")  # realistic preset: noisy, late sensors
    try:
        first, again, other = _rollout(env, 3), _rollout(env, 3), _rollout(env, 4)
    finally:
        env.close()
    assert np.array_equal(first, again)
    assert not np.array_equal(first, other)


def test_vec_env_seeds_each_vehicle_as_the_gymnasium_env():
    vec = QuadrotorVecEnv("sarl", 2, physics="pybullet")
    single = gym.make("QuadrotorSARL-v0", physics="pybullet")
    try:
        vec.seed(7)
        vec_obs = [vec.reset()]
        for _ in range(10):
            vec_obs.append(vec.step(np.zeros((2, 4), dtype=np.float32))[0])
        one = _rollout(single, 8, steps=10)  # vehicle k is seeded with seed + k
    finally:
        vec.close()
        single.close()
    assert np.array_equal(np.array(vec_obs)[:, 1], one)


def test_protocol_in_pybullet_is_reproducible():
    config = ProtocolConfig(n_starts=2, duration_s=0.3)
    kwargs = {"physics": "pybullet"}
    env = gym.make("QuadrotorSARL-v0")
    policy = GeometricController(env)
    first = [r.to_dict() for r in run_protocol(policy, "sarl", config, env_kwargs=kwargs)]
    again = [r.to_dict() for r in run_protocol(policy, "sarl", config, env_kwargs=kwargs)]
    other = [r.to_dict() for r in run_protocol(policy, "sarl", ProtocolConfig(n_starts=2, duration_s=0.3, seed=1), env_kwargs=kwargs)]
    assert first == again
    assert first != other


def test_protocol_moved_and_turned_flies_the_same():
    env = gym.make("QuadrotorMARL-v0")
    policy = GeometricController(env)
    base = run_protocol(policy, "marl", ProtocolConfig(n_starts=3, duration_s=0.5))
    moved = run_protocol(policy, "marl", ProtocolConfig(n_starts=3, duration_s=0.5, goal_x=(2.0, -1.0, -0.5), goal_heading_deg=100.0))
    for a, b in zip(base, moved):
        assert a.ex_cm == pytest.approx(b.ex_cm, rel=1e-6) and a.eb1_deg == pytest.approx(b.eb1_deg, rel=1e-6)
        assert a.ex_cm > 1.0  # the starts are off the goal in both
