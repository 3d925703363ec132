"""Physics invariants of the dynamics core and the ODE backend."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conftest import make_backend, rest_state
from sb3_quadmarl.dynamics import (
    QuadrotorParams,
    allocate_thrusts,
    hat,
    mixer_matrix,
    project_to_so3,
    rotation_from_euler,
    rotation_z,
    vee,
    wrench_matrix,
)
from sb3_quadmarl.dynamics.eom import derivatives_numpy


def test_hat_vee_roundtrip_and_cross_product():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(2, 3))
    np.testing.assert_allclose(hat(a) @ b, np.cross(a, b), atol=1e-15)
    np.testing.assert_allclose(vee(hat(a)), a)
    np.testing.assert_allclose(hat(a), -hat(a).T)


def test_nominal_limits(params):
    assert params.T_min == 0.5
    assert params.T_max == pytest.approx(2.2 * 2.15 * 9.81 / 4)
    assert params.hover_thrust == pytest.approx(2.15 * 9.81 / 4)


def test_hover_thrust_keeps_level_quad_at_rest(params):
    backend = make_backend(rest_state(x=(0.3, -0.2, 0.1)), params)
    for _ in range(1000):  # 5 s
        backend.step(np.full((1, 4), params.hover_thrust))
    s = backend.state
    np.testing.assert_allclose(s.x[0], [0.3, -0.2, 0.1], atol=1e-10)
    np.testing.assert_allclose(s.v[0], 0.0, atol=1e-10)
    np.testing.assert_allclose(s.R[0], np.eye(3), atol=1e-12)
    np.testing.assert_allclose(s.W[0], 0.0, atol=1e-12)


def test_zero_thrust_falls_at_g_along_plus_e3(params):
    backend = make_backend(rest_state(), params)
    for _ in range(200):  # 1 s
        backend.step(np.zeros((1, 4)))
    s = backend.state
    np.testing.assert_allclose(s.x[0], [0.0, 0.0, 0.5 * params.g], atol=1e-9)  # e3 points down
    np.testing.assert_allclose(s.v[0], [0.0, 0.0, params.g], atol=1e-9)


def test_pure_yaw_moment_leaves_b3_unchanged(params):
    """J3 Omega3_dot = M3 (paper eq. decoup_W3_dot): from rest, Omega = (0, 0, M3 t / J3) with a
    positive rate for a positive M3, and R = R0 Rz(psi), psi = M3 t^2 / (2 J3), b3 fixed."""
    R0 = rotation_from_euler(0.3, -0.2, 1.0)
    backend = make_backend(rest_state(R=R0), params)
    M3, t = 0.2, 2.0
    thrusts = mixer_matrix(params.d, params.c_tf) @ np.array([4 * params.hover_thrust, 0.0, 0.0, M3])
    for _ in range(400):
        backend.step(thrusts[None])
    R = backend.state.R[0]
    np.testing.assert_allclose(R[:, 2], R0[:, 2], atol=1e-10)
    np.testing.assert_allclose(backend.state.W[0], [0.0, 0.0, M3 * t / params.J[2, 2]], rtol=1e-12, atol=1e-12)
    # RK4 at 5 ms on a rate reaching 11 rad/s: 3e-7 off the closed form after 400 steps
    np.testing.assert_allclose(R, R0 @ rotation_z(0.5 * M3 / params.J[2, 2] * t**2), atol=1e-6)


def test_rk4_agrees_with_tight_reference_within_1mm_after_1s(params):
    rng = np.random.default_rng(3)
    R0 = rotation_from_euler(0.4, -0.3, 2.0)
    state0 = rest_state(x=(0.1, 0.2, -0.3), v=(0.5, -0.4, 0.2), R=R0, W=(1.0, -1.5, 2.0))
    backend = make_backend(state0, params)
    y = np.concatenate([state0.x, state0.v, state0.R.ravel(), state0.W])
    for _ in range(200):
        T = params.hover_thrust + rng.uniform(-2.0, 2.0, 4)
        backend.step(T[None])
        sol = solve_ivp(lambda t, s: derivatives_numpy(s, T, params), (0.0, 0.005), y, method="DOP853", rtol=1e-12, atol=1e-12)
        y = sol.y[:, -1]
    assert np.linalg.norm(backend.state.x[0] - y[0:3]) < 1e-3
    assert np.linalg.norm(backend.state.x[0] - y[0:3]) < 1e-6  # in practice far below the bound
    np.testing.assert_allclose(backend.state.R[0], y[6:15].reshape(3, 3), atol=1e-6)


def test_attitude_stays_orthonormal_over_1e5_steps(params):
    rng = np.random.default_rng(1)
    R0 = project_to_so3(rng.normal(size=(3, 3)))
    backend = make_backend(rest_state(R=R0, W=(3.0, -2.0, 5.0)), params)
    zero_moment = np.full((1, 4), params.hover_thrust)  # torque-free tumbling with precession
    for _ in range(100_000):
        backend.step(zero_moment)
    R = backend.state.R[0]
    assert np.abs(R.T @ R - np.eye(3)).max() < 1e-9
    assert abs(np.linalg.det(R) - 1.0) < 1e-9


def test_mixer_and_inverse_are_identity(params):
    A, B = mixer_matrix(params.d, params.c_tf), wrench_matrix(params.d, params.c_tf)
    np.testing.assert_allclose(A @ B, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(B @ A, np.eye(4), atol=1e-12)


def test_mixer_rotor_layout(params):
    """Motor 1 on +b1 pitches about +b2; motor 4 on -b2 rolls about +b1; motors 2, 4 give +M3."""
    B = wrench_matrix(params.d, params.c_tf)
    assert B[2, 0] > 0 and B[1, 3] > 0 and B[3, 1] > 0 and B[3, 3] > 0


def test_domain_randomization_stays_within_5_percent(params):
    rng = np.random.default_rng(0)
    draws = [params.randomized(rng) for _ in range(2000)]
    for name in ("m", "d", "c_tf", "c_tw"):
        ratio = np.array([getattr(p, name) for p in draws]) / getattr(params, name)
        assert ratio.min() >= 0.95 and ratio.max() <= 1.05
        assert ratio.min() < 0.96 and ratio.max() > 1.04  # it really spreads
    J = np.array([p.J for p in draws])
    ratio = J[:, [0, 2], [0, 2]] / params.J[[0, 2], [0, 2]]
    assert ratio.min() >= 0.95 and ratio.max() <= 1.05
    assert np.all(ratio.min(axis=0) < 0.96) and np.all(ratio.max(axis=0) > 1.04)  # J1 and J3 both spread
    np.testing.assert_allclose(ratio.std(axis=0), 0.05 / np.sqrt(3), rtol=0.06)  # uniform: half-width / sqrt(3)
    assert abs(np.corrcoef(ratio.T)[0, 1]) < 0.1  # independent draws (4.5 sigma at n = 2000)
    np.testing.assert_array_equal(J[:, 0, 0], J[:, 1, 1])  # J1 = J2 keeps the yaw decoupling
    assert all(p.g == params.g and p.T_min == params.T_min for p in draws)


def test_bad_parameters_raise():
    with pytest.raises(ValueError, match="mass|m must"):
        QuadrotorParams(m=-1.0)
    with pytest.raises(ValueError, match="J must"):
        QuadrotorParams(J=np.ones((3, 3)))


def _alloc(wrench, p):
    return allocate_thrusts(np.atleast_2d(wrench), p.d, p.c_tf, p.T_min, p.T_max)


def test_saturation_never_leaves_motor_limits(params):
    rng = np.random.default_rng(0)
    wrench = rng.uniform([-10, -5, -5, -2], [80, 5, 5, 2], size=(20000, 4))
    T = _alloc(wrench, params)
    assert T.min() >= params.T_min and T.max() <= params.T_max


def test_feasible_wrench_maps_exactly_through_the_mixer(params):
    rng = np.random.default_rng(1)
    T = rng.uniform(params.T_min + 0.01, params.T_max - 0.01, size=(1000, 4))
    wrench = T @ wrench_matrix(params.d, params.c_tf).T
    np.testing.assert_allclose(_alloc(wrench, params), T, atol=1e-10)


def test_saturation_sacrifices_yaw_before_translation(params):
    B = wrench_matrix(params.d, params.c_tf)
    wanted = np.array([4 * params.hover_thrust, 0.3, -0.2, 1.0])  # M3 = 1 N m is infeasible
    got = _alloc(wanted, params)[0] @ B.T
    np.testing.assert_allclose(got[:3], wanted[:3], atol=1e-10)  # f, M1, M2 kept
    # yaw clipped to what remains, same sign: the (T1, T3) pair at a = f/4 - M3/4c may not go
    # below T_min + |M2|/2d, nor the (T2, T4) pair at b = f/4 + M3/4c above T_max - |M1|/2d
    h = params.hover_thrust
    cap = 4 * params.c_tf * min(h - params.T_min - 0.2 / (2 * params.d), params.T_max - 0.3 / (2 * params.d) - h)
    assert got[3] == pytest.approx(cap, rel=1e-10) and 0.23 < cap < 0.24
    # the clipped yaw is the largest feasible one: one motor sits at a limit
    T = _alloc(wanted, params)[0]
    assert np.isclose(T, params.T_min).any() or np.isclose(T, params.T_max).any()


def test_saturation_keeps_roll_pitch_then_thrust_then_yaw(params):
    B = wrench_matrix(params.d, params.c_tf)
    wanted = np.array([60.0, 0.5, 0.0, 0.0])  # more than 4 T_max
    got = _alloc(wanted, params)[0] @ B.T
    np.testing.assert_allclose(got[1:3], wanted[1:3], atol=1e-10)
    # the largest total thrust that still makes M1: pair (T1, T3) at T_max, pair (T2, T4) split by M1/d
    np.testing.assert_allclose(got[0], 4 * params.T_max - 0.5 / params.d, atol=1e-10)
