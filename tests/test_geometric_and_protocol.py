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


def test_yaw_brake_caps_the_commanded_yaw_rate_at_the_stopping_rate():
    """M3 = k_wy (W3_cmd - W3) with W3_cmd = -sign(e_b1) min(k_y/k_wy |e_b1|, sqrt(2 yaw_brake |e_b1|), max_yaw_rate):
    the same law as the linear one where the linear command is the smaller."""
    from sb3_quadmarl.controllers import GeometricGains
    from sb3_quadmarl.dynamics.so3 import rotation_z
    from sb3_quadmarl.envs.observations import decode_physical

    env = QuadrotorVecEnv("marl", 1)
    brake = 3.0
    linear, braked = GeometricController(env), GeometricController(env, GeometricGains(yaw_brake=brake))
    k = braked.gains
    for psi_deg in (-150.0, -40.0, -2.0, 1.0, 10.0, 90.0, 170.0):
        env.set_options([{"state": {"x": np.zeros(3), "v": np.zeros(3), "R": rotation_z(np.deg2rad(psi_deg)), "W": np.zeros(3)}}])
        obs = env.reset().astype(np.float64)
        e = decode_physical(obs, env.core.task.layouts)["e_b1"][0]
        rate = min(k.k_y / k.k_wy * abs(e), np.sqrt(2 * brake * abs(e)), k.max_yaw_rate)
        M3, M3_linear = braked._control(obs)[0, -1], linear._control(obs)[0, -1]
        assert M3 == pytest.approx(-k.k_wy * np.sign(e) * rate, rel=1e-9, abs=1e-12)
        if np.sqrt(2 * brake * abs(e)) < min(k.k_y / k.k_wy * abs(e), k.max_yaw_rate):  # mid-turn: slower than the linear law
            assert abs(M3) < abs(M3_linear)
        else:  # near the heading, or at the rate cap: the linear law itself
            assert M3 == pytest.approx(M3_linear, rel=1e-12)
    env.close()
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="yaw_brake"):
            GeometricGains(yaw_brake=bad)


def test_yaw_brake_stops_the_turn_on_lagging_motors_where_the_linear_law_overshoots():
    """From 150 deg on 30 ms motors (PyBullet's, with nothing else of its gap model) the linear heading
    law swings past the heading by several degrees; braking at 0.7 of the motors' yaw acceleration stops on it."""
    from sb3_quadmarl.controllers import GeometricGains
    from sb3_quadmarl.envs.tasks import yaw_moment_scale

    env = QuadrotorVecEnv("marl", 1)
    accel = yaw_moment_scale(env.config.nominal) / env.config.nominal.J[2, 2]
    lagging = {"physics": "pybullet", "physics_kwargs": {"preset": "matched", "motor_time_constant": 0.03}}
    overshoot = {}
    for name, gains in (("linear", GeometricGains()), ("brake", GeometricGains(yaw_brake=0.7 * accel))):
        (row,) = run_protocol(GeometricController(env, gains), "marl", ProtocolConfig(n_starts=3, yaw0_deg=(150.0,)),
                              record_start=0, overrides=lagging)
        e = np.rad2deg(np.array(row.trajectory["e_b1"]))
        assert row.crashes == 0 and abs(e[-1]) < 0.5
        overshoot[name] = max(0.0, -(np.sign(e[0]) * e).min())
    env.close()
    assert overshoot["linear"] > 4.0 and overshoot["brake"] < 2.0, overshoot
