"""The geometric controller proves the env right, through the one evaluation protocol."""

import gymnasium as gym
import numpy as np
import pytest

from sb3_quadmarl.controllers import GeometricController
from sb3_quadmarl.envs import QuadrotorVecEnv
from sb3_quadmarl.envs.rewards import CRASH_PENALTY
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


def test_the_time_limit_and_randomization_of_training_do_not_reach_the_protocol():
    """A run's env_kwargs may carry gym.make's max_episode_steps and domain randomization; the
    protocol flies its own 7 s on the nominal vehicle to a fixed goal."""
    env = QuadrotorVecEnv("marl", 1)
    config = ProtocolConfig(n_starts=3, yaw0_deg=[30.0])
    (plain,) = run_protocol(GeometricController(env), "marl", config)
    (short,) = run_protocol(GeometricController(env), "marl", config,
                            env_kwargs={"max_episode_steps": 50, "domain_randomization": True})
    assert short.to_dict() == plain.to_dict()
    # an analysis lays env options over the protocol's env on purpose: here a 10 ms control period
    seen = []
    (slow,) = run_protocol(GeometricController(env), "marl", config, overrides={"dt": 0.01},
                           on_step=lambda yaw0, t, *rest: seen.append(t))
    assert slow.to_dict() != plain.to_dict() and len(seen) == 700  # the protocol's 7 s, at 10 ms a step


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


@pytest.mark.parametrize("task", ["sarl", "marl"])
def test_decode_physical_recovers_the_state_from_the_observation(task):
    """What the geometric controller (and the released actors' adapter) reads back is the state the env encoded."""
    from sb3_quadmarl.dynamics.so3 import rotation_z
    from sb3_quadmarl.envs.observations import decode_physical

    env = QuadrotorVecEnv(task, 1)
    tilt = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(0.3), -np.sin(0.3)], [0.0, np.sin(0.3), np.cos(0.3)]])
    R, W = rotation_z(np.deg2rad(100.0)) @ tilt, np.array([0.4, -1.1, 2.5])
    state = {"x": np.array([0.1, -0.2, 0.15]), "v": np.array([0.3, 0.0, -0.4]), "R": R, "W": W}
    env.set_options([{"state": state}])
    obs = env.reset()
    s = decode_physical(obs.astype(np.float64), env.core.task.layouts)
    tol = {"atol": 2e-6, "rtol": 0.0}  # the observation is float32
    np.testing.assert_allclose(s["e_x"][0], state["x"], **tol)
    np.testing.assert_allclose(s["e_v"][0], state["v"], **tol)
    np.testing.assert_allclose(np.stack([s["b1"][0], s["b2"][0], s["b3"][0]], axis=1), R, **tol)
    np.testing.assert_allclose(s["W"][0], W, **tol)
    assert s["e_b1"][0] == pytest.approx(env.core.err.e_b1[0], abs=2e-6) and abs(s["e_b1"][0]) > 1.5
    env.close()


def test_protocol_passes_episode_start_to_the_predictor():
    """A predictor with memory (the released actors' own integrals) is told where each start begins: on the
    first step of every psi0 and on the step after a crash (the env resets that start at once)."""
    env = QuadrotorVecEnv("marl", 1)
    fall = np.array([[-1.0, 0.0, 0.0, 0.0, 0.0]], dtype=np.float32)  # thrust off: every start falls out

    class Recorder:
        def __init__(self):
            self.flags = []

        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            self.flags.append(np.array(episode_start, dtype=bool))
            return np.repeat(fall, len(observation), axis=0), None

    policy, crashed = Recorder(), []
    config = ProtocolConfig(n_starts=4, yaw0_deg=(30.0, 150.0), duration_s=1.5)
    rows = run_protocol(policy, "marl", config, on_step=lambda yaw0, t, a, ex, eb1, r: crashed.append(r[:, 0] == -CRASH_PENALTY))
    flags, crashed = np.array(policy.flags), np.array(crashed)
    steps = len(flags) // 2
    assert all(r.crashes == 4 for r in rows)
    for k in (0, steps):  # each psi0 begins afresh
        assert flags[k].all()
        np.testing.assert_array_equal(flags[k + 1 : k + steps], crashed[k : k + steps - 1])
    assert flags[1:steps].any()
    env.close()
