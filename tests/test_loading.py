"""Loading with rl_zoo3's custom_objects (a zero learning rate) for every learning-rate schedule."""

import gymnasium as gym
import numpy as np
import pytest
from rl_zoo3 import linear_schedule

from sb3_quadmarl import CAPSTD3, MATD3
from sb3_quadmarl.common import SGDRSchedule

ZOO_CUSTOM_OBJECTS = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0, "clip_range": lambda _: 0.0}  # rl_zoo3's enjoy
SCHEDULES = {
    "constant": {"learning_rate": 3e-4},
    "lin": {"learning_rate": linear_schedule(3e-4)},
    "sgdr_progress": {"learning_rate": 1e-4, "sgdr_kwargs": {"eta_min": 1e-6}},
    "sgdr_updates": {"learning_rate": 1e-4, "sgdr_kwargs": {"eta_min": 1e-6, "t0_updates": 1000}},
    "sgdr_object": {"learning_rate": SGDRSchedule(1e-4, 1e-6)},
}


CASES = [(MATD3, "QuadrotorMARL-v0", name) for name in sorted(SCHEDULES)] + [(CAPSTD3, "QuadrotorSARL-v0", "sgdr_progress")]  # one shared _setup_model


@pytest.mark.parametrize("cls, env_id, schedule", CASES, ids=[f"{c.__name__}-{name}" for c, _, name in CASES])
def test_load_with_a_zero_learning_rate(tmp_path, cls, env_id, schedule):
    env = gym.make(env_id)
    model = cls("MlpPolicy", env, buffer_size=1000, learning_starts=20, batch_size=16, seed=0, **SCHEDULES[schedule]).learn(40)
    model.save(tmp_path / "model")
    loaded = cls.load(tmp_path / "model", env=env, custom_objects=ZOO_CUSTOM_OBJECTS)
    assert loaded.learning_rate == 0.0 and loaded.lr_schedule(0.5) == 0.0
    obs = np.stack([env.observation_space.sample() for _ in range(5)])
    assert np.array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    online = lambda: [*loaded.actor.parameters(), *loaded.critic.parameters()]  # (the targets still follow them)
    before = [p.detach().clone() for p in online()]
    loaded.learning_starts = 0
    loaded.learn(30)  # a zero rate trains nothing (AdamW's decay is scaled by the rate too)
    assert loaded.actor.optimizer.param_groups[0]["lr"] == 0.0
    assert all(np.array_equal(a.numpy(), b.detach().numpy()) for a, b in zip(before, online()))


def test_a_loaded_model_keeps_its_sgdr_schedule(tmp_path):
    env = gym.make("QuadrotorSARL-v0")
    CAPSTD3("MlpPolicy", env, learning_rate=1e-4, sgdr_kwargs={"eta_min": 1e-6}, buffer_size=1000, learning_starts=20, batch_size=16).learn(30).save(tmp_path / "m")
    loaded = CAPSTD3.load(tmp_path / "m", env=env)
    assert isinstance(loaded.learning_rate, SGDRSchedule) and loaded.lr_schedule(1.0) == pytest.approx(1e-4)
