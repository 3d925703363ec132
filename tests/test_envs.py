"""Behaviour of QuadrotorSARL-v0 / QuadrotorMARL-v0 and the batched VecEnv."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

from sb3_quadmarl.dynamics import QuadrotorParams, rotation_from_euler, rotation_z, wrench_matrix
from sb3_quadmarl.envs import QuadrotorVecEnv
from sb3_quadmarl.envs.errors import leaky_integral_step

ENV_IDS = ["QuadrotorSARL-v0", "QuadrotorMARL-v0"]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_checkers_pass_without_warnings(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(gym.make(env_id).unwrapped, warn=True, skip_render_check=True)
        gym_check_env(gym.make(env_id).unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_actions_raise(env_id, bad):
    env = gym.make(env_id)
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, np.float32)
    a[1] = bad
    with pytest.raises(ValueError, match="finite"):
        env.step(a)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_wrong_action_shape_raises(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(env.action_space.shape[0] + 1, np.float32))


def test_step_before_reset_raises():
    env = gym.make("QuadrotorSARL-v0").unwrapped
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(4, np.float32))


def test_spaces_and_episode_length():
    sarl, marl = gym.make("QuadrotorSARL-v0"), gym.make("QuadrotorMARL-v0")
    assert sarl.observation_space.shape == (23,) and sarl.action_space.shape == (4,)
    assert marl.observation_space.shape == (21,) and marl.action_space.shape == (5,)
    assert sarl.spec.max_episode_steps == marl.spec.max_episode_steps == 2000  # 10 s at 200 Hz


def test_unknown_env_option_is_named():
    with pytest.raises(TypeError, match="k_typo"):
        gym.make("QuadrotorSARL-v0", k_typo=1.0)
    # the paper's fixed numbers are no options: refused with the list of those there are
    for fixed in ("k_v", "x_lim", "crash_penalty", "tau_max", "heading_error_obs", "training_dt"):
        with pytest.raises(TypeError, match=rf"unknown env option\(s\) \['{fixed}'\]; valid options: \['alpha', 'domain_randomization', 'dt'"):
            gym.make("QuadrotorSARL-v0", **{fixed: 1})
    with pytest.raises(TypeError, match="unknown init option"):
        gym.make("QuadrotorSARL-v0", init={"positon": 1.0})
    with pytest.raises(ValueError, match="unknown physics backend 'warp'"):
        gym.make("QuadrotorSARL-v0", physics="warp")


def test_reset_sets_exact_state_and_goal():
    env = gym.make("QuadrotorSARL-v0", domain_randomization=False)
    R0 = rotation_from_euler(0.1, -0.2, 0.3)
    state = {"x": [0.1, -0.2, 0.3], "v": [0.5, 0.0, -0.1], "R": R0, "W": [0.1, 0.2, 0.3]}
    env.reset(seed=0, options={"state": state, "goal": {"x": [0.2, 0.0, -0.5], "b1": [0.0, 1.0, 0.0]}})  # 0.8 m up: in bounds
    s, u = env.unwrapped.state, env.unwrapped
    np.testing.assert_allclose(s.x, state["x"])
    np.testing.assert_allclose(s.v, state["v"])
    np.testing.assert_allclose(s.R, R0, atol=1e-12)
    np.testing.assert_allclose(s.W, state["W"])
    np.testing.assert_allclose(u.goal.x, [0.2, 0.0, -0.5])
    np.testing.assert_allclose(u.goal.b1, [0.0, 1.0, 0.0])
    assert u.params == QuadrotorParams()
    assert u.params.T_max == pytest.approx(2.2 * 2.15 * 9.81 / 4)


def test_left_out_state_keys_are_at_rest_at_the_goal():
    env = gym.make("QuadrotorMARL-v0", domain_randomization=False)
    env.reset(options={"state": {"v": [0.0, 0.1, 0.0]}, "goal": {"x": [1.0, 2.0, 3.0]}})
    s = env.unwrapped.state
    np.testing.assert_allclose(s.x, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(s.R, np.eye(3))
    np.testing.assert_allclose(s.W, 0.0)


@pytest.mark.parametrize(
    "options, match",
    [
        ({"state": {"pos": [0, 0, 0]}}, "unknown state key"),
        ({"goal": {"yaw": 1.0}}, "unknown goal key"),
        ({"start": {}}, "unknown reset option"),
        ({"state": {"x": [0, 0]}}, "shape"),
        ({"state": {"x": [0, np.nan, 0]}}, "finite"),
        ({"state": {"R": np.ones((3, 3))}}, "rotation"),
        ({"goal": {"b1": [0.0, 0.0, 1.0]}}, "parallel to e3"),
        ({"params": {"m": 2.0}}, "QuadrotorParams"),
    ],
)
def test_bad_reset_options_are_named(options, match):
    env = gym.make("QuadrotorSARL-v0")
    with pytest.raises(ValueError, match=match):
        env.reset(options=options)


def test_domain_randomization_on_by_default_and_off_on_request():
    on = gym.make("QuadrotorSARL-v0")
    masses = set()
    for seed in range(5):
        on.reset(seed=seed)
        masses.add(on.unwrapped.params.m)
    assert len(masses) == 5 and all(abs(m / 2.15 - 1) <= 0.05 for m in masses)
    off = gym.make("QuadrotorSARL-v0", domain_randomization=False)
    off.reset(seed=1)
    assert off.unwrapped.params == QuadrotorParams()


def test_training_starts_include_large_heading_errors():
    env = gym.make("QuadrotorSARL-v0")
    heading = []
    for seed in range(300):
        _, info = env.reset(seed=seed)
        heading.append(abs(info["e_b1"]))
    heading = np.rad2deg(heading)
    assert np.mean(heading > 120) > 0.2 and np.mean(heading < 30) > 0.1


def _rollout(env_id, options, actions):
    env = gym.make(env_id, domain_randomization=False)
    obs = [env.reset(options=options)[0]]
    for a in actions:
        obs.append(env.step(a)[0])
    return np.array(obs)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_observations_are_invariant_to_goal_position_and_heading(env_id):
    """Translating and turning (about e3) state and goal together changes nothing observed."""
    rng = np.random.default_rng(0)
    nominal = gym.make(env_id).unwrapped.nominal_action
    actions = (nominal + rng.uniform(-0.05, 0.05, (60, nominal.size))).astype(np.float32)
    R0 = rotation_from_euler(0.2, -0.1, 0.7)
    base = {"state": {"x": [0.1, -0.2, 0.05], "v": [0.3, 0.1, -0.2], "R": R0, "W": [0.5, -0.3, 1.0]}}
    ref = _rollout(env_id, base, actions)
    turn, shift = rotation_z(2.1), np.array([3.0, -4.0, -2.0])
    moved = {
        "state": {
            "x": turn @ np.array(base["state"]["x"]) + shift,
            "v": turn @ np.array(base["state"]["v"]),
            "R": turn @ R0,
            "W": base["state"]["W"],
        },
        "goal": {"x": shift, "b1": turn[:, 0]},
    }
    np.testing.assert_allclose(_rollout(env_id, moved, actions), ref, atol=2e-6)
    assert np.abs(ref[-1] - ref[0]).max() > 0.05  # the rollout really moved


def test_goal_shift_during_episode_moves_the_observed_error():
    env = gym.make("QuadrotorSARL-v0", domain_randomization=False)
    obs, _ = env.reset(options={"state": {"x": [0.0, 0.0, 0.0]}})
    np.testing.assert_allclose(obs[0:3], 0.0)
    obs = env.unwrapped.set_goal(x=[0.5, 0.0, 0.0], b1=[0.0, 1.0, 0.0])
    # e_x = x - x_d = (-0.5, 0, 0) inertial, seen in the goal frame turned by +90 deg: (0, 0.5, 0)
    np.testing.assert_allclose(obs[0:3], [0.0, 0.5, 0.0], atol=1e-7)


def test_leaky_integral_matches_its_ode():
    """e_I_dot = -alpha e_I + e with constant e: e_I(t) = e (1 - exp(-alpha t)) / alpha."""
    I, e, alpha, dt = np.zeros(3), np.array([0.1, -0.2, 0.05]), 0.5, 0.005
    for _ in range(2000):
        leaky_integral_step(I, e, e, alpha, dt)
    np.testing.assert_allclose(I, e * (1 - np.exp(-alpha * 10.0)) / alpha, rtol=1e-6)


def test_env_integral_observation_accumulates_position_error():
    env = gym.make("QuadrotorSARL-v0", domain_randomization=False)
    env.reset(options={"state": {"x": [0.2, 0.0, 0.0]}})
    hover = env.unwrapped.nominal_action.astype(np.float32)
    for _ in range(200):
        obs, *_ = env.step(hover)
    # 1 s at e_x = 0.2 m with leak 0.01: e_Ix ~ 0.2 m s, observed / I_lim = 10
    # trapezoid for a constant error: e (1 - rho^200) / alpha, rho^200 = exp(-0.01) to 1e-12; float32 obs
    assert obs[3] == pytest.approx(0.2 * (1 - np.exp(-0.01)) / 0.01 / 10.0, rel=1e-6)


@pytest.mark.parametrize(
    "kwargs, name",
    [({"k_x_abs": -1.0}, "k_x_abs"), ({"k_x_abs": float("nan")}, "k_x_abs"), ({"init": {"velocity": -0.5}}, "velocity")],
)
def test_negative_or_nan_reward_weight_and_init_widths_are_refused(kwargs, name):
    with pytest.raises(ValueError, match=name):
        gym.make("QuadrotorSARL-v0", **kwargs)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_linear_position_term_adds_k_x_abs_times_the_l1_error(env_id):
    """r(k_x_abs) = 1 - (P + k_x_abs |e_x/x_lim|_1) / (W + k_x_abs), P and W the paper's penalty and weights."""
    start = {"state": {"x": [0.3, -0.2, 0.1]}}
    rewards = {}
    for k in (0.0, 2.0):
        env = gym.make(env_id, domain_randomization=False, k_x_abs=k)
        env.reset(options=start)
        _, reward, _, _, info = env.step(env.unwrapped.nominal_action.astype(np.float32))
        rewards[k] = info.get("agent_rewards", [reward])[0]
        e_x = np.abs(env.unwrapped._core.err.e_x[0]).sum()
    worst = env.unwrapped._core._rewards.worst[0] - 2.0
    penalty = (1.0 - rewards[0.0]) * worst
    assert rewards[2.0] == pytest.approx(1.0 - (penalty + 2.0 * e_x) / (worst + 2.0), rel=1e-9)
    assert rewards[2.0] < rewards[0.0]


def test_leaving_the_flight_bounds_terminates_with_the_crash_penalty():
    """x_lim = 1 m: 0.95 m out at 1.5 m/s outward leaves the bounds within 10 steps (50 ms, 7.5 cm)."""
    env = gym.make("QuadrotorSARL-v0", domain_randomization=False)
    env.reset(options={"state": {"x": [0.95, 0.0, 0.0], "v": [1.5, 0.0, 0.0]}})
    hover = env.unwrapped.nominal_action.astype(np.float32)
    for t in range(100):
        obs, reward, terminated, truncated, info = env.step(hover)
        if terminated:
            break
    assert terminated and info["crashed"] and reward == -1.0 and 5 <= t < 10
    assert abs(env.unwrapped.state.x[0]) >= 1.0 > abs(env.unwrapped.state.x[0]) - 1.5 * 0.005 * 1.01


def test_rewards_are_normalized_to_unit_interval():
    env = gym.make("QuadrotorMARL-v0")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(500):
        _, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 5).astype(np.float32))
        if terminated:
            assert reward == -1.0
            env.reset()
            continue
        assert 0.0 <= reward <= 1.0 and np.all((0 <= info["agent_rewards"]) & (info["agent_rewards"] <= 1))
        assert reward == pytest.approx(info["agent_rewards"].mean())


def test_perfect_hover_at_the_goal_earns_full_reward():
    for env_id in ENV_IDS:
        env = gym.make(env_id, domain_randomization=False)
        env.reset(options={"state": {}})
        _, reward, *_ = env.step(env.unwrapped.nominal_action.astype(np.float32))
        assert reward == pytest.approx(1.0, abs=1e-9)


def test_agent_specs_partition_the_joint_spaces():
    env = gym.make("QuadrotorMARL-v0")
    translation, yaw = env.unwrapped.agents
    assert (translation.name, yaw.name) == ("translation", "yaw")
    assert (translation.obs_dim, yaw.obs_dim, translation.action_dim, yaw.action_dim) == (15, 6, 4, 1)  # o2 with (e_b1, e_Ib1)
    assert translation.obs_slice.stop == yaw.obs_slice.start and yaw.obs_slice.stop == 21
    assert translation.action_slice.stop == yaw.action_slice.start and yaw.action_slice.stop == 5
    # nominal actions: f = m g, tau = 0; M3 = 0
    f, *tau = env.unwrapped.action_to_physical(np.concatenate([translation.nominal_action, yaw.nominal_action]))[:4]
    assert f == pytest.approx(2.15 * 9.81) and np.allclose(tau, 0.0)
    assert yaw.nominal_action.tolist() == [0.0]
    sarl = gym.make("QuadrotorSARL-v0").unwrapped
    np.testing.assert_allclose(sarl.action_to_physical(sarl.nominal_action), np.full(4, 2.15 * 9.81 / 4))


def test_marl_action_becomes_the_decoupled_moments_through_the_mixer():
    env = gym.make("QuadrotorMARL-v0", domain_randomization=False)
    R0 = rotation_from_euler(0.3, 0.2, -0.4)
    W0 = np.array([0.4, -0.6, 0.8])
    env.reset(options={"state": {"R": R0, "W": W0}})
    action = np.array([-0.1, 0.1, -0.05, 0.02, 0.3], np.float32)
    _, _, _, _, info = env.step(action)
    p = QuadrotorParams()
    f, M1, M2, M3 = wrench_matrix(p.d, p.c_tf) @ info["motor_thrusts"]
    phys = env.unwrapped.action_to_physical(action)
    tau = phys[1:4]  # goal frame = inertial frame here (b1d = e1)
    J3 = p.J[2, 2]
    assert f == pytest.approx(phys[0])
    assert M1 == pytest.approx(R0[:, 0] @ tau + J3 * W0[1] * W0[2])
    assert M2 == pytest.approx(R0[:, 1] @ tau - J3 * W0[2] * W0[0])
    assert M3 == pytest.approx(phys[4])


def test_marl_saturates_each_motor_and_gives_up_yaw_first():
    env = gym.make("QuadrotorMARL-v0", domain_randomization=False)
    env.reset(options={"state": {}})
    # the full yaw action commands the capacity at hover, more than the motors give at a lower f
    _, _, _, _, info = env.step(np.array([-0.3, 0.0, 0.0, 0.0, 1.0], np.float32))
    p = QuadrotorParams()
    T = info["motor_thrusts"]
    assert T.min() >= p.T_min and T.max() <= p.T_max
    f, M1, M2, M3 = wrench_matrix(p.d, p.c_tf) @ T
    assert f == pytest.approx(env.unwrapped.action_to_physical(np.array([-0.3, 0, 0, 0, 0]))[0])
    # clipped to the motors' yaw capacity at this f with M1 = M2 = 0: pairs a = f/4 - M3/4c >= T_min
    assert M3 == pytest.approx(4 * p.c_tf * (f / 4 - p.T_min), rel=1e-10)
    assert M3 < 0.9 * env.unwrapped.action_to_physical(np.array([0, 0, 0, 0, 1.0]))[4]  # under the commanded M3


def _random_actions(n_envs, dim, steps, seed=0):
    return np.random.default_rng(seed).uniform(-1, 1, (steps, n_envs, dim)).astype(np.float32)


@pytest.mark.parametrize("task, env_id", [("sarl", "QuadrotorSARL-v0"), ("marl", "QuadrotorMARL-v0")])
def test_batched_vec_env_equals_dummy_vec_env(task, env_id):
    n = 3
    native = QuadrotorVecEnv(task, n)
    dummy = DummyVecEnv([lambda: gym.make(env_id) for _ in range(n)])
    native.seed(7)
    dummy.seed(7)
    np.testing.assert_array_equal(native.reset(), dummy.reset())
    resets = 0
    for a in _random_actions(n, native.action_space.shape[0], 300):
        o1, r1, d1, i1 = native.step(a)
        o2, r2, d2, i2 = dummy.step(a)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        for a_info, b_info in zip(i1, i2):
            np.testing.assert_array_equal(a_info["motor_thrusts"], b_info["motor_thrusts"])
            if "terminal_observation" in b_info:
                np.testing.assert_array_equal(a_info["terminal_observation"], b_info["terminal_observation"])
                assert a_info["TimeLimit.truncated"] == b_info["TimeLimit.truncated"]
        resets += d1.sum()
    assert resets > 0  # random actions crash; auto-reset was exercised


def test_vec_env_rejects_bad_actions_and_exposes_agents():
    env = QuadrotorVecEnv("marl", 2)
    env.reset()
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((3, 5), np.float32))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full((2, 5), np.nan, np.float32))
    assert [a.name for a in env.get_attr("agents")[0]] == ["translation", "yaw"]


def test_vec_env_time_limit_truncates():
    env = QuadrotorVecEnv("sarl", 2, max_episode_steps=5, domain_randomization=False)
    env.set_options({"state": {}})
    env.reset()
    hover = np.tile(env.core.task.nominal_action, (2, 1)).astype(np.float32)
    for t in range(5):
        _, _, dones, infos = env.step(hover)
    assert dones.all() and all(i["TimeLimit.truncated"] for i in infos)


def test_subproc_vec_env_runs():
    # the "module:" prefix imports sb3_quadmarl (and registers the envs) in each worker process
    env = SubprocVecEnv([lambda: gym.make("sb3_quadmarl:QuadrotorMARL-v0") for _ in range(2)])
    try:
        env.seed(0)
        obs = env.reset()
        assert obs.shape == (2, 21)
        for a in _random_actions(2, 5, 20):
            obs, rewards, dones, infos = env.step(a)
        assert all("agent_rewards" in i for i in infos)
    finally:
        env.close()


def test_vec_env_options_apply_to_explicit_resets_only():
    env = QuadrotorVecEnv("sarl", 2, max_episode_steps=3, domain_randomization=False)
    start = {"state": {"x": [0.5, 0.0, 0.0]}}
    env.set_options(start)
    env.reset()
    np.testing.assert_allclose(env.core.state(0).x, [0.5, 0.0, 0.0])
    hover = np.tile(env.core.task.nominal_action, (2, 1)).astype(np.float32)
    env.set_options(start)  # pending for the next explicit reset
    for _ in range(3):
        env.step(hover)  # the time limit auto-resets both envs: random starts, options kept
    assert not np.allclose(env.core.state(0).x, [0.5, 0.0, 0.0])
    env.reset()
    np.testing.assert_allclose(env.core.state(1).x, [0.5, 0.0, 0.0])


def test_a_held_thrust_step_climbs_at_once_on_the_instant_motors():
    """Level at rest at hover, every motor commanded dT more: the paper's motors make the command
    at once, so the vertical speed is v_z(t) = -(4 dT / m) t (e3 down)."""
    env = gym.make("QuadrotorSARL-v0", domain_randomization=False)
    u = env.unwrapped
    env.reset(seed=0, options={"state": {"x": [0.0, 0.0, 0.0]}})
    action = (u.nominal_action + 0.1).astype(np.float32)
    m, dt = u.config.nominal.m, u.config.dt
    for n in range(1, 41):
        _, _, terminated, _, info = env.step(action)
        assert not terminated
        dT = info["motor_thrusts"] - u.config.nominal.hover_thrust
        assert np.all(dT > 0.1) and np.ptp(dT) < 1e-9  # the same step on every motor
        np.testing.assert_allclose(u._core.backend.state.v[0], [0.0, 0.0, -4.0 * dT[0] / m * n * dt], atol=1e-9)


def test_evaluation_env_kwargs_drop_the_time_limit_and_the_randomization_only():
    from sb3_quadmarl.envs.config import evaluation_env_kwargs

    recipe = {"domain_randomization": True, "k_x_abs": 3.0, "alpha": 1.0, "max_episode_steps": 1000}
    assert evaluation_env_kwargs(recipe) == {"k_x_abs": 3.0, "alpha": 1.0, "domain_randomization": False}
    assert evaluation_env_kwargs(None) == {"domain_randomization": False}
