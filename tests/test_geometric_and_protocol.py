"""The geometric controller proves the env right, through the one evaluation protocol."""

import gymnasium as gym
import numpy as np
import pytest

from sb3_quadmarl.controllers import GeometricController
from sb3_quadmarl.envs import QuadrotorVecEnv
from sb3_quadmarl.evaluation import ProtocolConfig, caps_smoothness, protocol_starts, run_protocol


@pytest.fixture(scope="module")
def sarl_rows():
    return run_protocol(GeometricController(gym.make("QuadrotorSARL-v0")), "sarl", record_start=0)


def test_geometric_controller_meets_the_targets_in_sarl_env(sarl_rows):
    by_yaw = {r.yaw0_deg: r for r in sarl_rows}
    assert by_yaw[30.0].crashes == 0 and by_yaw[150.0].crashes == 0
    assert by_yaw[30.0].ex_cm <= 2.0 and by_yaw[30.0].eb1_deg <= 2.5
    assert by_yaw[150.0].ex_cm <= 4.0 and by_yaw[150.0].eb1_deg <= 16.0
    assert by_yaw[150.0].eb1_deg > by_yaw[30.0].eb1_deg  # a larger start error costs more


def test_protocol_records_the_chosen_trajectory(sarl_rows):
    traj = sarl_rows[1].trajectory
    assert len(traj["t"]) == 1400 and traj["t"][-1] == pytest.approx(7.0)
    R = np.array(traj["R"])
    heading = np.rad2deg(np.arctan2(R[:, 1, 0], R[:, 0, 0]))
    assert heading[0] == pytest.approx(150.0, abs=2.0) and abs(heading[-1]) < 1.0  # it turned to b1d
    assert np.linalg.norm(traj["e_x"][-1]) < 0.01


def test_geometric_controller_flies_the_marl_env_too():
    env = QuadrotorVecEnv("marl", 1)
    rows = run_protocol(GeometricController(env), "marl", ProtocolConfig(n_starts=20))
    assert all(r.crashes == 0 and r.ex_cm <= 2.0 for r in rows)
    assert rows[0].eb1_deg <= 2.5 and rows[1].eb1_deg <= 16.0


def test_geometric_controller_without_heading_observation():
    env = gym.make("QuadrotorSARL-v0", heading_error_obs=False)
    rows = run_protocol(GeometricController(env), "sarl", ProtocolConfig(n_starts=10), env_kwargs={"heading_error_obs": False})
    assert all(r.crashes == 0 for r in rows) and rows[0].eb1_deg <= 2.5


def test_training_only_options_do_not_reach_the_protocol():
    """A run's env_kwargs may carry gym.make's max_episode_steps and heading steps; the protocol
    flies its own 7 s to a fixed goal."""
    env = QuadrotorVecEnv("marl", 1)
    config = ProtocolConfig(n_starts=3, yaw0_deg=[30.0])
    (plain,) = run_protocol(GeometricController(env), "marl", config)
    (short,) = run_protocol(GeometricController(env), "marl", config, env_kwargs={"max_episode_steps": 50, "heading_step_rate": 50.0})
    assert short.to_dict() == plain.to_dict()


def test_protocol_starts_are_seeded_and_shared_by_every_yaw():
    cfg = ProtocolConfig(n_starts=100, seed=3)
    a, b = protocol_starts(cfg, 30.0), protocol_starts(cfg, 150.0)
    x = np.array([o["state"]["x"] for o in a])
    np.testing.assert_array_equal(x, [o["state"]["x"] for o in b])
    np.testing.assert_array_equal(x, [o["state"]["x"] for o in protocol_starts(cfg, 30.0)])
    assert np.abs(x).max() <= 0.25 and np.abs(x).max() > 0.2  # a 0.5 m cube around x_d = 0
    assert not np.array_equal(x, [o["state"]["x"] for o in protocol_starts(ProtocolConfig(seed=4), 30.0)])


def test_predict_shapes_and_bad_observation():
    env = gym.make("QuadrotorMARL-v0")
    ctrl = GeometricController(env)
    obs, _ = env.reset(seed=0)
    action, state = ctrl.predict(obs)
    assert action.shape == (5,) and action.dtype == np.float32 and state is None
    assert ctrl.predict(np.stack([obs, obs]))[0].shape == (2, 5)
    with pytest.raises(ValueError, match="shape"):
        ctrl.predict(obs[:-1])


def test_caps_smoothness_orders_signals():
    t = np.arange(1400) / 200.0
    const = np.zeros((1400, 4))
    slow = np.tile(0.5 * np.sin(2 * np.pi * 0.5 * t)[:, None], (1, 4))
    fast = np.tile(0.5 * np.sin(2 * np.pi * 20.0 * t)[:, None], (1, 4))
    s = [caps_smoothness(a, 200.0) for a in (const, slow, fast)]
    assert s[0] == 0.0 and s[0] < s[1] < s[2]
