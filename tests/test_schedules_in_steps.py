"""The released code's schedules in steps: SGDR per optimizer update, noise decay per env step."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.noise import NormalActionNoise

import sb3_quadmarl  # noqa: F401
from sb3_quadmarl import CAPSTD3, MATD3
from sb3_quadmarl.common import SGDRSchedule

SMALL = dict(critic_net_arch=[32, 32])


def _cosine(initial: float, eta_min: float, t: int, period: int) -> float:
    return eta_min + (initial - eta_min) * (1 + math.cos(math.pi * (t % period) / period)) / 2


def _marl(**kwargs) -> MATD3:
    return MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), seed=0, batch_size=32, policy_kwargs=SMALL, **kwargs)


def test_sgdr_in_updates_steps_the_critic_and_the_actor_on_their_own_counts():
    model = _marl(learning_rate=3e-4, sgdr_kwargs={"eta_min": 1e-6, "t0_updates": 250}, learning_starts=50, policy_delay=3)
    model.learn(350)  # 300 critic updates: one restart of the critic's cosine, none of the actor's
    assert model._n_updates == 300
    # the rate is set before each update: the last one ran at 299 critic and 99 actor updates
    critic_lr = model.critic.optimizer.param_groups[0]["lr"]
    actor_lr = model.actor.optimizer.param_groups[0]["lr"]
    assert critic_lr == pytest.approx(_cosine(3e-4, 1e-6, 299, 250), rel=1e-9)
    assert actor_lr == pytest.approx(_cosine(3e-4, 1e-6, 99, 250), rel=1e-9)
    assert actor_lr < critic_lr  # the critic's cosine has restarted, the actor's is still falling


def test_sgdr_in_updates_does_not_depend_on_the_budget():
    s = SGDRSchedule(1e-4, 1e-6, t0_updates=3_500_000)
    # released code at 1.6M env steps: 1.1M critic updates after its 500k-step warm-up, lr 7.8e-5
    assert s.at_update(1_100_000) == pytest.approx(_cosine(1e-4, 1e-6, 1_100_000, 3_500_000))
    assert s.at_update(1_100_000) == pytest.approx(7.8e-5, abs=1e-6)
    assert s(0.0) == s(1.0) == pytest.approx(1e-4)  # the progress plays no part
    with pytest.raises(ValueError, match="t0_updates"):
        SGDRSchedule(1e-4, 1e-6).at_update(10)
    for bad in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match="t0_updates"):
            SGDRSchedule(1e-4, 1e-6, t0_updates=bad)


def test_sgdr_in_updates_survives_save_and_load(tmp_path):
    model = _marl(learning_rate=1e-4, sgdr_kwargs={"eta_min": 1e-6, "t0_updates": 1000}, learning_starts=20)
    model.learn(60)
    model.save(tmp_path / "m.zip")
    loaded = MATD3.load(tmp_path / "m.zip", env=gym.make("QuadrotorMARL-v0"))
    assert isinstance(loaded.learning_rate, SGDRSchedule) and loaded.learning_rate.t0_updates == 1000
    loaded.learn(40, reset_num_timesteps=False)
    assert loaded.critic.optimizer.param_groups[0]["lr"] == pytest.approx(_cosine(1e-4, 1e-6, loaded._n_updates - 1, 1000))


def test_noise_decays_per_env_step_from_step_zero_and_then_holds():
    env = gym.make("QuadrotorSARL-v0")
    noise = NormalActionNoise(np.zeros(4), 0.3 * np.ones(4))
    model = CAPSTD3("MlpPolicy", env, seed=0, action_noise=noise, final_action_noise=0.05, noise_decay_steps=1000,
                    learning_starts=10_000, policy_kwargs=dict(net_arch=dict(pi=[8], qf=[16])))
    model.learn(400)  # warm-up only: the decay counts it, as the released code's does; not stretched over the budget
    assert model.action_noise._sigma == pytest.approx(np.full(4, 0.3 - 0.25 * 400 / 1000))
    model.learn(800, reset_num_timesteps=False)
    assert model.action_noise._sigma == pytest.approx(np.full(4, 0.05))


def test_bad_step_schedules_are_refused():
    noise = NormalActionNoise(np.zeros(5), 0.3 * np.ones(5))
    with pytest.raises(ValueError, match="noise_decay_steps must be"):
        _marl(action_noise=noise, final_action_noise=0.05, noise_decay_steps=-5)
    with pytest.raises(ValueError, match="needs final_action_noise"):
        _marl(action_noise=noise, noise_decay_steps=1000)
    with pytest.raises(ValueError, match="t0_updates"):
        _marl(sgdr_kwargs={"t0_updates": 0})
