"""Numbers pinned from the paper's formulas or from closed forms, never from the code under test.

Each test names the paper equation it pins. Paper coefficients (sec. "Hyperparameters"):
k_x 7.0, k_Ix 0.04, k_b1 2.0, k_Ib1 0.06, k_b3 3.5, k_v = k_Omega = k_Omega3 = k_omega12 = 0.25,
alpha 0.01; errors normalized as in docs/envs.md (x/1 m, v/2 m/s, Omega/2 pi, integrals/10,
angles/pi), each reward mapped to max(0, 1 - penalty / sum k).
"""

import math

import gymnasium as gym
import numpy as np
import pytest
import torch as th

from sb3_quadmarl import CAPSTD3, MATD3
from sb3_quadmarl.common.regularizers import CAPSGroup, caps_penalty
from sb3_quadmarl.dynamics import allocate_thrusts, rotation_from_euler, rotation_z, thrusts_to_wrench, wrench_matrix
from sb3_quadmarl.envs import observation_builder as builder
from sb3_quadmarl.envs.config import QuadrotorEnvConfig
from sb3_quadmarl.envs.errors import leaky_integral_step
from sb3_quadmarl.envs.rewards import sarl_reward, translation_reward, yaw_reward
from sb3_quadmarl.common.buffers import MultiAgentReplayBufferSamples

# the paper's numbers, typed in here on purpose (not read from the package)
K = dict(x=7.0, Ix=0.04, b1=2.0, Ib1=0.06, b3=3.5, v=0.25, W=0.25, W3=0.25, w12=0.25)
X_LIM, V_LIM, W_LIM, I_LIM, ALPHA, DT = 1.0, 2.0, 2.0 * math.pi, 10.0, 0.01, 0.005
M, D, J1, J3, C_TF, C_TW, G, T_MIN = 2.15, 0.23, 0.022, 0.035, 0.0135, 2.2, 9.81, 0.5
T_MAX, HOVER = C_TW * M * G / 4, M * G / 4


def paper_mixer(d, c):
    """(T1..T4) = A (f, M1, M2, M3), paper eq. (mixer), typed in from the paper."""
    return 0.25 * np.array([[1, 0, 2 / d, -1 / c], [1, -2 / d, 0, 1 / c], [1, 0, -2 / d, -1 / c], [1, 2 / d, 0, 1 / c]])


# ---- rewards (paper sec. "Single-Agent RL Framework", "DTDE Structure") -----------------------


def test_reward_weight_tables_are_the_papers():
    """Every term of r (SARL), r1 and r2 with the paper's coefficient, and nothing else."""
    cfg = QuadrotorEnvConfig()
    sarl, r1, r2 = sarl_reward(cfg), translation_reward(cfg), yaw_reward()
    assert sarl.quadratic == {"e_x": 7.0, "e_Ix": 0.04, "e_v": 0.25, "e_W": 0.25}
    assert sarl.linear == {"e_b1": 2.0, "e_Ib1": 0.06, "e_b3": 3.5}
    assert r1.quadratic == {"e_x": 7.0, "e_Ix": 0.04, "e_v": 0.25, "e_w12": 0.25} and r1.linear == {"e_b3": 3.5}
    assert r2.quadratic == {"e_W3": 0.25} and r2.linear == {"e_b1": 2.0, "e_Ib1": 0.06}
    assert (sarl.worst, r1.worst, r2.worst) == pytest.approx((13.1, 11.04, 2.31), abs=1e-12)
    assert cfg.alpha == 0.01 and (builder.X_LIM, builder.V_LIM, builder.W_LIM, builder.I_LIM) == (X_LIM, V_LIM, W_LIM, I_LIM)


def paper_errors(x, v, R, W, x_d):
    """The paper's errors with b1d = e1, Omega_d = 0, v_d = 0 (SI units, rad)."""
    b1, b2, b3 = R[:, 0], R[:, 1], R[:, 2]
    b1c = np.array([1.0, 0.0, 0.0]) - b3 * b3[0]  # (I - b3 b3^T) b1d
    return dict(
        e_x=x - x_d, e_v=v, e_W=W, e_w12=W[0] * b1 + W[1] * b2,
        e_b1=math.atan2(np.cross(b1c, b1) @ b3, b1c @ b1),  # signed angle from b1c to b1 about b3
        e_b3=math.acos(np.clip(b3[2], -1.0, 1.0)),  # angle between b3 and b3d = e3
    )


def paper_rewards(e, I_x, I_b1):
    """(r, r1, r2) of the paper, normalized by sum k; the errors over their scales (angles over pi)."""
    sq = lambda a, s: float(np.sum((np.asarray(a) / s) ** 2))  # noqa: E731
    ab = lambda a, s: abs(float(a)) / s  # noqa: E731
    common = K["x"] * sq(e["e_x"], X_LIM) + K["Ix"] * sq(I_x, I_LIM) + K["v"] * sq(e["e_v"], V_LIM) + K["b3"] * ab(e["e_b3"], math.pi)
    heading = K["b1"] * ab(e["e_b1"], math.pi) + K["Ib1"] * ab(I_b1, I_LIM)
    r = common + heading + K["W"] * sq(e["e_W"], W_LIM)
    r1 = common + K["w12"] * sq(e["e_w12"], W_LIM)
    r2 = heading + K["W3"] * sq(e["e_W"][2], W_LIM)
    worst = (sum(K[k] for k in ("x", "Ix", "v", "b3", "b1", "Ib1", "W")), sum(K[k] for k in ("x", "Ix", "v", "b3", "w12")), K["b1"] + K["Ib1"] + K["W3"])
    return [1.0 - p / w for p, w in zip((r, r1, r2), worst)]


def trapezoid(I, e_prev, e, alpha=ALPHA, h=DT):
    """One step of e_I_dot = -alpha e_I + e (paper eq. SS) by the trapezoidal rule, solved for I_{n+1}."""
    a = 0.5 * alpha * h
    return ((1 - a) * np.asarray(I) + 0.5 * h * (np.asarray(e_prev) + np.asarray(e))) / (1 + a)


@pytest.mark.parametrize("env_id", ["QuadrotorSARL-v0", "QuadrotorMARL-v0"])
def test_rewards_at_a_known_error_follow_the_papers_formula(env_id):
    """One step from a start with every error term nonzero (integrals too): the env's r (SARL),
    r1 and r2 (MARL) equal the paper's formula evaluated on the true state after the step."""
    env = gym.make(env_id, domain_randomization=False)
    core = env.unwrapped._core
    R0 = rotation_from_euler(0.35, -0.25, 0.9)  # tilt (e_b3) and heading error (e_b1)
    x0, v0, W0, x_d = np.array([0.3, -0.2, 0.1]), np.array([0.4, -0.3, 0.5]), np.array([0.8, -0.6, 1.1]), np.array([0.1, 0.0, -0.2])
    env.reset(options={"state": {"x": x0 + x_d, "v": v0, "R": R0, "W": W0}, "goal": {"x": x_d}})
    I_x0, I_b10 = np.array([2.0, -3.0, 1.5]), 2.5
    core.err.I_x[0], core.err.I_b1[0] = I_x0, I_b10  # wound-up integrals, so their terms count
    e0 = paper_errors(x0 + x_d, v0, R0, W0, x_d)
    _, reward, terminated, _, info = env.step(env.unwrapped.nominal_action)
    s = env.unwrapped.state
    e1 = paper_errors(s.x, s.v, s.R, s.W, x_d)
    I_x1, I_b11 = trapezoid(I_x0, e0["e_x"], e1["e_x"]), trapezoid(I_b10, e0["e_b1"], e1["e_b1"])
    r, r1, r2 = paper_rewards(e1, I_x1, I_b11)
    assert not terminated and abs(e1["e_b1"]) > 0.5 and e1["e_b3"] > 0.3
    if env_id == "QuadrotorSARL-v0":
        assert reward == pytest.approx(r, abs=1e-9)
    else:
        np.testing.assert_allclose(info["agent_rewards"], [r1, r2], atol=1e-9)
        assert reward == pytest.approx(0.5 * (r1 + r2), abs=1e-9)
    assert 0.2 < min(r, r1, r2) < 0.9  # a mid-range reward: no term is clipped away


# ---- motor saturation of the true (randomized) vehicle ----------------------------------------


@pytest.mark.parametrize("env_id, full", [("QuadrotorSARL-v0", [1.0] * 4), ("QuadrotorMARL-v0", [1.0, 0.0, 0.0, 0.0, 0.0])])
def test_motor_thrusts_stay_within_the_randomized_vehicles_limits(env_id, full):
    """The controller side commands the nominal T_max; a randomized vehicle whose own
    T_max = c_tw m g / 4 is lower makes only that. Level and at rest, equal thrusts T give
    v_z(dt) = (g - 4 T / m) dt exactly (paper eq. v_dot, e3 down)."""
    env = gym.make(env_id)  # domain randomization on
    weaker = 0
    for seed in range(12):
        env.reset(seed=seed, options={"state": {}})
        p = env.unwrapped.params
        vehicle_T_max = p.c_tw * p.m * G / 4
        _, _, _, _, info = env.step(np.array(full))
        T = min(T_MAX, vehicle_T_max)
        np.testing.assert_allclose(info["motor_thrusts"], T, rtol=1e-12)
        v_z = env.unwrapped.state.v[2]
        assert v_z == pytest.approx((G - 4 * T / p.m) * DT, rel=1e-9, abs=1e-12)
        weaker += vehicle_T_max < T_MAX
    assert 3 <= weaker <= 9  # both sides of the nominal limit were drawn
    env.reset(seed=0, options={"state": {}})
    _, _, _, _, info = env.step(-np.array(full))  # the least thrust: every motor at T_min
    np.testing.assert_allclose(info["motor_thrusts"], T_MIN)  # T_min is not randomized


# ---- allocation under per-motor limits (paper eq. mixer, translation before yaw) -------------


def _alloc(wrench):
    return allocate_thrusts(np.atleast_2d(np.asarray(wrench, float)), D, C_TF, T_MIN, T_MAX)[0]


def test_an_infeasible_roll_moment_saturates_one_pair_and_keeps_the_thrust():
    """M1 beyond d (T_max - T_min): T4 - T2 at its largest (T2 = T_min, T4 = T_max), f and M2 = 0
    kept, so T1 = T3 = (f - T_min - T_max) / 2 (the mixer rows f, M1, M2 solved)."""
    T = _alloc([4 * HOVER, 5.0, 0.0, 0.0])
    T13 = 2 * HOVER - 0.5 * (T_MIN + T_MAX)
    np.testing.assert_allclose(T, [T13, T_MIN, T13, T_MAX], rtol=1e-12)
    T = _alloc([4 * HOVER, -5.0, 0.0, 0.1])
    np.testing.assert_allclose(T, [T13, T_MAX, T13, T_MIN], rtol=1e-12)
    T = _alloc([4 * HOVER, 0.0, 4.0, 0.0])  # M2: the (T1, T3) pair
    T24 = 2 * HOVER - 0.5 * (T_MIN + T_MAX)
    np.testing.assert_allclose(T, [T_MAX, T24, T_MIN, T24], rtol=1e-12)


def test_infeasible_roll_and_pitch_saturate_both_pairs():
    """|M1|, |M2| both beyond capacity: each pair at (T_min, T_max) with the moments' signs."""
    np.testing.assert_allclose(_alloc([4 * HOVER, 5.0, -5.0, 0.0]), [T_MIN, T_MIN, T_MAX, T_MAX], rtol=1e-12)
    np.testing.assert_allclose(_alloc([4 * HOVER, -3.0, 3.0, -1.0]), [T_MAX, T_MAX, T_MIN, T_MIN], rtol=1e-12)


def test_yaw_is_clipped_to_the_exact_capacity_left_by_f_m1_m2():
    """With f, M1, M2 feasible, the mixer's pairs are a +- M2/2d and b -+ M1/2d with
    a = f/4 - M3/4c, b = f/4 + M3/4c; all four in [T_min, T_max] bounds M3 to
    4c min(f/4 - |M2|/2d - T_min, T_max - |M1|/2d - f/4) above and
    -4c min(T_max - |M2|/2d - f/4, f/4 - |M1|/2d - T_min) below: a larger request gets exactly that."""
    B = np.linalg.inv(paper_mixer(D, C_TF))
    cases = [(4 * HOVER, 0.3, -0.2, 1.0), (4 * HOVER, 0.0, 0.0, -1.0), (30.0, 0.1, 0.4, 1.0), (30.0, 0.1, 0.4, -1.0), (8.0, -0.4, 0.1, -1.0)]
    for f, M1, M2, sign in cases:
        got = B @ _alloc([f, M1, M2, 5.0 * sign])
        h1, h2, q = abs(M1) / (2 * D), abs(M2) / (2 * D), f / 4
        cap = 4 * C_TF * (min(q - h2 - T_MIN, T_MAX - h1 - q) if sign > 0 else min(T_MAX - h2 - q, q - h1 - T_MIN))
        np.testing.assert_allclose(got, [f, M1, M2, sign * cap], rtol=1e-10, atol=1e-12)


def test_mixer_and_wrench_maps_are_the_papers():
    """thrusts_to_wrench (what the EOM integrate) and wrench_matrix invert paper eq. (mixer)."""
    rng = np.random.default_rng(0)
    B = np.linalg.inv(paper_mixer(D, C_TF))
    np.testing.assert_allclose(wrench_matrix(D, C_TF), B, atol=1e-12)
    for T in rng.uniform(0.5, 11.0, (5, 4)):
        f, M_ = thrusts_to_wrench(T, D, C_TF)
        np.testing.assert_allclose([f, *M_], B @ T, atol=1e-12)


# ---- physics signs and the randomized inertia (paper eqs. v_dot, W_dot; e3 down) -------------


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_positive_moment_spins_up_its_own_body_axis_at_M_over_J(axis):
    """From rest, level, with f = m g and a single moment M_i > 0: J Omega_dot = M (paper eq.
    W_dot; Omega x J Omega = 0 along a principal axis), so Omega_i(t) = M_i t / J_i > 0 on the
    randomized vehicle's own J_i. Yaw: a positive M3 turns b1
    toward b2, i.e. the heading psi = 0.5 (M3/J3) t^2 grows about e3 (pointing down)."""
    env = gym.make("QuadrotorSARL-v0")
    env.reset(seed=3, options={"state": {}})
    p = env.unwrapped.params
    wrench = np.array([p.m * G, 0.0, 0.0, 0.0])
    wrench[1 + axis] = (0.2, 0.2, 0.1)[axis]
    T = paper_mixer(p.d, p.c_tf) @ wrench  # the vehicle's own mixer: exactly this wrench
    a = env.unwrapped.physical_to_action(T)
    n = 40
    for _ in range(n):
        env.step(a)
    s, t = env.unwrapped.state, n * DT
    rate = np.zeros(3)
    rate[axis] = wrench[1 + axis] / p.J[axis, axis] * t
    np.testing.assert_allclose(s.W, rate, rtol=1e-9, atol=1e-12)
    if axis == 2:  # b3 stays e3: no tilt, so the hover holds the position
        np.testing.assert_allclose(s.x, 0.0, atol=1e-12)
        psi = 0.5 * wrench[3] / p.J[2, 2] * t**2
        np.testing.assert_allclose(s.R, rotation_z(psi), atol=1e-9)
        assert s.R[1, 0] > 0  # b1 turned toward +e2


def test_torque_free_body_rates_precess_at_the_randomized_vehicles_rate():
    """M = 0 (hover thrusts): J Omega_dot = -Omega x J Omega (paper eq. W_dot) with J1 = J2 keeps
    Omega3 and turns (Omega1, Omega2) at lambda = (J3 - J1) Omega3 / J1, on the drawn J1, J3."""
    env = gym.make("QuadrotorSARL-v0")
    W0 = np.array([1.0, 0.5, 2.0])
    env.reset(seed=7, options={"state": {"R": rotation_from_euler(0.2, -0.1, 0.5), "W": W0}})
    p = env.unwrapped.params
    a = env.unwrapped.physical_to_action(np.full(4, p.m * G / 4))
    for _ in range(100):
        env.step(a)
    lam = (p.J[2, 2] - p.J[0, 0]) / p.J[0, 0] * W0[2] * 100 * DT
    c, s = math.cos(lam), math.sin(lam)
    np.testing.assert_allclose(env.unwrapped.state.W, [W0[0] * c - W0[1] * s, W0[0] * s + W0[1] * c, W0[2]], rtol=0, atol=1e-9)
    assert abs(p.J[2, 2] / p.J[0, 0] / (J3 / J1) - 1) > 0.02  # a draw whose ratio is off nominal


def test_a_positive_yaw_action_makes_a_positive_yaw_rate_and_heading_error():
    """MARL a_M3 > 0 -> M3 > 0 (mixer) -> Omega3 > 0 -> e_W3 > 0, and e_b1 (signed angle from
    b1c = e1 to b1 about b3 = e3) grows positive."""
    env = gym.make("QuadrotorMARL-v0", domain_randomization=False)
    env.reset(options={"state": {}})
    a = env.unwrapped.nominal_action.copy()
    a[4] = 0.5
    for _ in range(20):
        obs, _, _, _, info = env.step(a)
    M3 = np.linalg.inv(paper_mixer(D, C_TF))[3] @ info["motor_thrusts"]
    assert M3 == pytest.approx(0.5 * 4 * C_TF * (HOVER - T_MIN), rel=1e-9)  # M3_max = 4 c_tf (mg/4 - T_min)
    W3 = env.unwrapped.state.W[2]
    assert W3 == pytest.approx(M3 / J3 * 20 * DT, rel=1e-9)
    o2 = obs[15:]  # (b1, e_W3, e_b1, e_Ib1)
    assert o2[3] == pytest.approx(W3 / W_LIM, rel=1e-6)
    assert o2[4] == pytest.approx(0.5 * M3 / J3 * (20 * DT) ** 2 / math.pi, rel=1e-6) and o2[4] > 0


def test_domain_randomization_spreads_every_parameter_over_its_full_range():
    """Paper sec. "Domain Randomization": m, d, J1 (= J2), J3, c_tf, c_tw each uniform within
    +-spread of nominal, independently, at every training reset: over 400 resets each ratio
    reaches both ends (beyond 95 % of the spread), its standard deviation is spread/sqrt(3)
    (within 10 %, about 4.5 sigma of the estimate) and no two are correlated (|r| < 0.2, 4 sigma). The physics flies the drawn J3 (a pure M3 at rest gives
    Omega3 = M3 dt / J3 after one step)."""
    nominal = np.array([M, D, J1, J3, C_TF, C_TW])
    for spread in (0.05, 0.2):
        env = gym.make("QuadrotorSARL-v0", randomization_spread=spread)
        rows = []
        for seed in range(400):
            env.reset(seed=seed)
            p = env.unwrapped.params
            assert p.J[1, 1] == p.J[0, 0] and p.T_min == T_MIN and p.g == G
            rows.append([p.m, p.d, p.J[0, 0], p.J[2, 2], p.c_tf, p.c_tw])
        ratio = np.array(rows) / nominal - 1.0
        assert np.all(np.abs(ratio) <= spread * (1 + 1e-12))
        assert np.all(ratio.min(axis=0) < -0.95 * spread) and np.all(ratio.max(axis=0) > 0.95 * spread)
        np.testing.assert_allclose(ratio.std(axis=0), spread / math.sqrt(3), rtol=0.1)
        corr = np.corrcoef(ratio.T)
        assert np.abs(corr - np.eye(6)).max() < 0.2
    env.reset(seed=5, options={"state": {}})
    p = env.unwrapped.params
    T = paper_mixer(p.d, p.c_tf) @ np.array([p.m * G, 0.0, 0.0, 0.1])
    env.step(env.unwrapped.physical_to_action(T))
    assert abs(p.J[2, 2] / J3 - 1) > 0.02  # a draw far from nominal
    assert env.unwrapped.state.W[2] == pytest.approx(0.1 * DT / p.J[2, 2], rel=1e-9)


# ---- the leaky integrals (paper eq. SS), trapezoidal --------------------------------------------


def ramp_closed_form(n, e0, c, I0, alpha=ALPHA, h=DT):
    """The trapezoidal recurrence I_{k+1} = rho I_k + h (e_k + e_{k+1}) / (2 (1 + a)), a = alpha h / 2,
    rho = (1 - a) / (1 + a), for a ramp e_k = e0 + c k h, solved: its particular solution is
    A + B k with B = c h / alpha and A = e0 / alpha - c / alpha^2, so
    I_n = e0/alpha - c/alpha^2 + c t_n / alpha + (I0 - e0/alpha + c/alpha^2) rho^n
    (the exact ODE solution with exp(-alpha t_n) in place of rho^n)."""
    a = 0.5 * alpha * h
    rho = (1 - a) / (1 + a)
    A = e0 / alpha - c / alpha**2
    return A + c * n * h / alpha + (I0 - A) * rho**n


def rectangles(n, e0, c, I0, alpha=ALPHA, h=DT):
    """What the left and right rectangle rules (explicit leak) would give instead."""
    out = []
    for right in (False, True):
        I = np.array(I0, float)
        for k in range(n):
            I = (1 - alpha * h) * I + h * (e0 + c * (k + right) * h)
        out.append(I)
    return out


def test_leaky_trapezoid_matches_its_closed_form_for_a_ramp_and_rectangles_do_not():
    """A time-varying error (a ramp) through leaky_integral_step: the closed form above to 1e-9,
    the exact ODE to Tustin's O(h^2) leak error; both rectangle rules miss it by more than 1e-5
    (their error is ~ c h t / 2)."""
    e0, c, I0 = np.array([0.3, -0.2, 0.0]), np.array([0.5, 0.1, -0.4]), np.array([1.0, 0.0, -2.0])
    for alpha in (ALPHA, 0.5):
        n = 400
        I = I0.copy()
        for k in range(n):
            leaky_integral_step(I, e0 + c * k * DT, e0 + c * (k + 1) * DT, alpha, DT)
        expected = ramp_closed_form(n, e0, c, I0, alpha)
        np.testing.assert_allclose(I, expected, rtol=0, atol=1e-9)  # round-off of A ~ c / alpha^2 = 5e3
        t, A = n * DT, e0 / alpha - c / alpha**2
        # rho^n = exp(-alpha t) (1 - n (alpha h)^3 / 12 + ...): Tustin's O(h^2) error of the leak
        tol = 2 * np.abs(I0 - A).max() * n * (alpha * DT) ** 3 / 12 + 1e-9
        np.testing.assert_allclose(I, A + c * t / alpha + (I0 - A) * np.exp(-alpha * t), rtol=0, atol=tol)
        for rect in rectangles(n, e0, c, I0, alpha):
            assert np.abs(rect - expected).max() > 1e-5


@pytest.mark.parametrize("env_id, e_Ix, e_Ib1", [("QuadrotorSARL-v0", slice(3, 6), 22), ("QuadrotorMARL-v0", slice(3, 6), 20)])
def test_env_integrals_of_a_drifting_hover_match_the_closed_form(env_id, e_Ix, e_Ib1):
    """Hover thrust, level, constant velocity v0 and yaw rate w3 (torque-free, as Omega is along
    b3): e_x = x0 + v0 t and e_b1 = psi0 + w3 t are ramps, so the observed e_Ix and e_Ib1 are the
    trapezoid's closed form (to float32), while a rectangle rule would be off by ~1e-4."""
    env = gym.make(env_id, domain_randomization=False)
    x0, v0, psi0, w3 = np.array([0.3, -0.2, 0.1]), np.array([0.2, 0.1, -0.15]), 0.4, 0.6
    env.reset(options={"state": {"x": x0, "v": v0, "R": rotation_z(psi0), "W": [0.0, 0.0, w3]}})
    for _ in range(200):
        obs, _, terminated, _, _ = env.step(env.unwrapped.nominal_action)
    assert not terminated
    I_x, I_b1 = ramp_closed_form(200, x0, v0, 0.0), ramp_closed_form(200, psi0, w3, 0.0)
    np.testing.assert_allclose(obs[e_Ix] * I_LIM, I_x, atol=2e-6)
    assert obs[e_Ib1] * I_LIM == pytest.approx(I_b1, abs=2e-6)
    for rect in rectangles(200, x0, v0, np.zeros(3)):
        assert np.abs(rect - I_x).max() > 1e-4
    for rect in rectangles(200, psi0, w3, 0.0):
        assert abs(rect - I_b1) > 1e-4


# ---- critic input routing (paper sec. "DTDE Structure", "CTDE Structure") ---------------------

O1, O2, A1, A2 = slice(0, 15), slice(15, 21), slice(0, 4), slice(4, 5)


def _perturbed(obs, act, which, rng):
    """A copy of (obs, act) with one agent's observation or action block redrawn."""
    obs, act = obs.clone(), act.clone()
    target, sl = {"o1": (obs, O1), "o2": (obs, O2), "a1": (act, A1), "a2": (act, A2)}[which]
    target[:, sl] = th.as_tensor(rng.uniform(-1, 1, target[:, sl].shape), dtype=th.float32)
    return obs, act


@pytest.mark.parametrize("mode, batched", [("ctde", True), ("ctde", False), ("dtde", True), ("dtde", False)])
def test_each_critic_reads_exactly_the_inputs_its_structure_gives_it(mode, batched):
    """CTDE: Q_i(o1, a1, o2, a2) for both agents, so perturbing any one of o1, a1, o2, a2 moves
    every head of both agents' critics, for every sample. DTDE: Q_i(o_i, a_i), so it moves
    agent i's heads only and leaves the other agent's bit-identical. The actor-loss path
    (agent_q1) routes the same way. (Narrow critics: the routing does not depend on the width.)"""
    th.manual_seed(0)
    kw = dict(batched_critics=batched, critic_net_arch=[64, 64])
    model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), mode=mode, seed=0, learning_starts=10, policy_kwargs=kw)
    rng = np.random.default_rng(1)
    obs = th.as_tensor(rng.uniform(-1, 1, (32, 21)), dtype=th.float32)
    act = th.as_tensor(rng.uniform(-1, 1, (32, 5)), dtype=th.float32)
    with th.no_grad():
        base, q1 = model.critic(obs, act), model.critic.agent_q1(obs, act.expand(2, -1, -1))  # (agents, critics, B, 1)
    th.testing.assert_close(q1, base[:, 0], rtol=1e-5, atol=1e-5)
    for which, owner in [("o1", 0), ("a1", 0), ("o2", 1), ("a2", 1)]:
        obs2, act2 = _perturbed(obs, act, which, rng)
        with th.no_grad():
            moved, q1_moved = model.critic(obs2, act2), model.critic.agent_q1(obs2, act2.expand(2, -1, -1))
        for agent in (0, 1):
            if mode == "ctde" or agent == owner:
                assert (base[agent] != moved[agent]).all() and (q1[agent] != q1_moved[agent]).all(), (which, agent)
            else:
                assert th.equal(base[agent], moved[agent]) and th.equal(q1[agent], q1_moved[agent]), (which, agent)


# ---- the magnitude regularizer L_M = D(pi(s), a_bar) (paper eq. L_M) ----------------------------

A_F = 2 * (HOVER - T_MIN) / (T_MAX - T_MIN) - 1  # f = m g (4 motors at hover) in the [-1, 1] action scale


def test_magnitude_term_pulls_toward_the_nominal_action_not_zero():
    """L_M = mean (pi(s) - a_bar)^2: 0 at the hover action a_bar, (a_f)^2 / 4 for the translation
    agent at a = 0 (a_f = 2 (mg/4 - T_min)/(T_max - T_min) - 1, tau = 0) and 0 for the yaw agent (M3 = 0)."""
    groups = [CAPSGroup("translation/", slice(0, 4), 0.0, 0.0, 1.0), CAPSGroup("yaw/", slice(4, 5), 0.0, 0.0, 1.0)]  # lambda_M only
    a_bar = th.tensor([A_F, 0.0, 0.0, 0.0, 0.0])
    obs = th.zeros(8, 21)
    cases = [(a_bar.expand(8, -1), (0.0, 0.0)), (th.zeros(8, 5), (A_F**2 / 4, 0.0)), (th.full((8, 5), 0.5), (((0.5 - A_F) ** 2 + 3 * 0.25) / 4, 0.25))]
    for actions, expected in cases:
        _, penalties, logs = caps_penalty(lambda o: actions.repeat(len(o) // len(actions), 1), obs, obs, a_bar, 0.05, groups)
        assert [float(p) for p in penalties] == pytest.approx(expected, abs=1e-7)
        assert [logs["train/translation/caps_magnitude"], logs["train/yaw/caps_magnitude"]] == pytest.approx(expected, abs=1e-7)


def test_algorithms_regularize_toward_hover_in_their_own_actor_loss():
    """MATD3 (MARL) and CAPS-TD3 (SARL) with lambda_M only: the logged L_M of the actor loss is
    mean (pi(o) - a_bar)^2 with a_bar = (a_f, 0, 0, 0 | 0) resp. (a_f,) * 4 (paper: T_bar = mg/4,
    f_bar = mg, tau_bar = M3_bar = 0)."""
    rng = np.random.default_rng(0)
    for algo, env_id, a_bar in [(MATD3, "QuadrotorMARL-v0", [A_F, 0, 0, 0, 0]), (CAPSTD3, "QuadrotorSARL-v0", [A_F] * 4)]:
        model = algo("MlpPolicy", gym.make(env_id), seed=0, learning_starts=10, lambda_t=0.0, lambda_s=0.0, lambda_m=1.0)
        np.testing.assert_allclose(model.nominal_action_scaled, a_bar, atol=1e-6)
        n_obs, n_act = model.observation_space.shape[0], model.action_space.shape[0]
        obs = th.as_tensor(rng.uniform(-1, 1, (16, n_obs)), dtype=th.float32)
        act = th.as_tensor(rng.uniform(-1, 1, (16, n_act)), dtype=th.float32)
        batch = MultiAgentReplayBufferSamples(obs, act, obs, th.zeros(16, 1), th.zeros(16, 1), None, th.zeros(16, 2))
        with th.no_grad():
            pi = model.actor(obs)
        gap = (pi - th.tensor(a_bar, dtype=th.float32)) ** 2
        if algo is MATD3:
            _, logs = model._agent_actor_losses(batch)
            assert logs["train/translation/caps_magnitude"] == pytest.approx(gap[:, :4].mean().item(), rel=1e-5)
            assert logs["train/yaw/caps_magnitude"] == pytest.approx(gap[:, 4:].mean().item(), rel=1e-5)
        else:
            _, logs = model._actor_loss(batch)
            assert logs["train/caps_magnitude"] == pytest.approx(gap.mean().item(), rel=1e-5)
