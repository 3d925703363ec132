"""What the envs and the protocol report, against values derived by hand: the training start
distribution, the integral carried through a goal turn, a crash inside a protocol window, PyBullet
metrics from the true state, the smoothness figure of a known spectrum, a crash on the time-limit step."""

import gymnasium as gym
import numpy as np
import pytest

from sb3_quadmarl.envs import QuadrotorVecEnv
from sb3_quadmarl.envs.rewards import CRASH_PENALTY
from sb3_quadmarl.evaluation.metrics import caps_smoothness
from sb3_quadmarl.evaluation.protocol import ProtocolConfig, run_protocol


class Constant:
    """A policy that ignores its observations: the same action for every start and step."""

    def __init__(self, action):
        self.action = np.asarray(action, dtype=np.float32)

    def predict(self, obs, episode_start=None, deterministic=True):
        return np.tile(self.action, (len(obs), 1)), None


def test_training_starts_are_tilted_up_to_50_deg_per_axis_and_one_in_ten_is_a_level_hover():
    env = gym.make("QuadrotorMARL-v0")
    tilts, level = [], 0
    for seed in range(1500):
        env.reset(seed=seed)
        s = env.unwrapped.state
        if np.allclose(s.R[:, 2], [0.0, 0.0, 1.0]) and np.allclose(s.x, env.unwrapped.goal.x):
            level += 1
        else:
            tilts.append(np.rad2deg(np.arccos(np.clip(s.R[2, 2], -1, 1))))  # b3 against e3
    # roll and pitch uniform in +-50 deg: the tilt of b3 reaches arccos(cos^2 50 deg) = 65.6 deg at the corners
    assert 55.0 < max(tilts) <= np.rad2deg(np.arccos(np.cos(np.deg2rad(50.0)) ** 2)) + 1e-6
    assert 0.07 < level / 1500 < 0.13  # hover_probability 0.1


def test_the_position_integral_keeps_its_world_direction_through_a_turn_of_the_goal():
    """Held 20 cm off the goal along e1, e_Ix points along the goal frame's first axis; turning
    the commanded heading to e2 (goal frame columns e2, -e1, e3) must show the same world vector as (0, -|I|, 0)."""
    env = gym.make("QuadrotorMARL-v0", domain_randomization=False)
    env.reset(seed=0, options={"state": {"x": np.array([0.2, 0.0, 0.0]), "R": np.eye(3)}})
    core = env.unwrapped._core
    for _ in range(40):  # hover thrust, no moments: the vehicle stays where it is over 0.2 s
        env.step(env.unwrapped.nominal_action)
    before = core.err.I_x[0].copy()
    assert before[0] > 0.01 and abs(before[1]) < 0.05 * before[0]
    env.unwrapped.set_goal(b1=np.array([0.0, 1.0, 0.0]))
    np.testing.assert_allclose(core.err.I_x[0], [before[1], -before[0], before[2]], atol=1e-12)


def test_a_crash_step_counts_in_the_protocol_means_and_later_steps_do_not():
    """Zero thrust: every start falls out of the flight bounds. The row's mean is over each start's
    steps up to and including the one it crashed on (found from its crash reward)."""
    env = QuadrotorVecEnv("marl", 1)
    fall = Constant(-np.ones(env.action_space.shape))
    env.close()
    ex_steps, crash_at = [], {}

    def on_step(yaw0, t, action, ex, eb1, rewards):
        ex_steps.append(ex.copy())
        for k in np.flatnonzero(rewards[:, 0] == -CRASH_PENALTY):
            crash_at.setdefault(k, t)

    (row,) = run_protocol(fall, "marl", ProtocolConfig(n_starts=4, yaw0_deg=(30.0,), duration_s=2.0), on_step=on_step)
    assert row.crashes == 4 and sorted(crash_at) == [0, 1, 2, 3]
    ex = np.array(ex_steps)
    flown = [ex[: crash_at[k] + 1, k] for k in range(4)]
    assert all(len(f) < len(ex) for f in flown)  # every start crashed inside the window
    np.testing.assert_allclose(row.ex_cm, 100.0 * np.concatenate(flown).mean(), rtol=1e-12)


def test_pybullet_metrics_read_the_true_state_not_the_noisy_sensors():
    """An open-loop policy flies the same true trajectory whatever the sensors say: the rows with
    and without sensor noise must be equal, though the observations differ."""
    env = QuadrotorVecEnv("sarl", 1)  # motor thrusts: no action depends on the sensed attitude
    hover = Constant(env.nominal_action)
    env.close()
    config = ProtocolConfig(n_starts=2, yaw0_deg=(30.0,), duration_s=0.5)
    quiet = {"physics": "pybullet", "physics_kwargs": {"preset": "matched"}}
    noisy = {"physics": "pybullet", "physics_kwargs": {"preset": "matched", "position_noise": 0.05, "rate_noise": 0.2}}
    seen = []
    rows = [run_protocol(hover, "sarl", config, env_kwargs=kw)[0] for kw in (quiet, noisy)]
    for kw in (quiet, noisy):  # the observations do differ
        vec = QuadrotorVecEnv("marl", 1, **kw)
        vec.seed(0)
        seen.append(vec.reset())
        vec.close()
    assert not np.allclose(seen[0], seen[1])
    assert rows[0].ex_cm == pytest.approx(rows[1].ex_cm, rel=1e-12)
    assert rows[0].eb1_deg == pytest.approx(rows[1].eb1_deg, rel=1e-12)


def test_the_smoothness_of_a_sinusoid_is_its_amplitude_times_its_frequency_over_the_bins():
    """A sin(2 pi f0 t) over whole periods: a single-sided amplitude A at f0 and none elsewhere, so
    Sm = 2 A f0 / (n f_s), n the number of frequency bins."""
    fs, n_samples, f0, A = 200.0, 400, 10.0, 0.3
    t = np.arange(n_samples) / fs
    a = A * np.sin(2 * np.pi * f0 * t)
    n_bins = n_samples // 2 + 1
    assert caps_smoothness(a, fs) == pytest.approx(2 * A * f0 / (n_bins * fs), rel=1e-9)
    assert caps_smoothness(np.stack([a, 2 * a], axis=1), fs) == pytest.approx(1.5 * 2 * A * f0 / (n_bins * fs), rel=1e-9)


def test_a_crash_on_the_time_limit_step_is_a_termination_not_a_time_out():
    fall = -np.ones((1, 5), dtype=np.float32)
    env = QuadrotorVecEnv("marl", 1)
    env.seed(3)
    env.reset()
    steps = 1
    while not env.step(fall)[2][0]:
        steps += 1
    env.close()
    env = QuadrotorVecEnv("marl", 1)
    env.max_episode_steps = steps  # the crash falls on the last step of the window
    env.seed(3)
    env.reset()
    for _ in range(steps - 1):
        assert not env.step(fall)[2][0]
    _, reward, dones, infos = env.step(fall)
    env.close()
    assert dones[0] and infos[0]["agent_rewards"][0] == -CRASH_PENALTY
    assert infos[0]["TimeLimit.truncated"] is False  # a crash bootstraps nothing
