"""The PyBullet backend: frames, contacts, and every modelled effect."""

import gymnasium as gym
import numpy as np
import pybullet as pb
import pytest

from sb3_quadmarl.controllers import GeometricController
from sb3_quadmarl.dynamics import QuadrotorParams, rotation_from_euler
from sb3_quadmarl.envs import QuadrotorVecEnv
from sb3_quadmarl.evaluation import ProtocolConfig, run_protocol
from sb3_quadmarl.physics import ODEBackend, QuadrotorState, make_backend
from sb3_quadmarl.physics.pybullet_backend import PRESETS, GapModel, urdf_properties

P = QuadrotorParams()


def _start():
    return QuadrotorState(np.array([0.1, -0.2, 0.05]), np.array([0.3, 0.1, -0.2]), rotation_from_euler(0.2, -0.1, 0.7), np.array([0.5, -0.3, 1.0]))


def _thrusts(steps=200, seed=0, spread=1.5):
    return P.hover_thrust + np.random.default_rng(seed).uniform(-spread, spread, (steps, 1, 4))


def _fly(backend, thrusts, state=None):
    backend.reset(0, state or _start(), P)
    xs = []
    for T in thrusts:
        backend.step(T)
        xs.append(backend.state.x[0].copy())
    return np.array(xs), backend.state[0]


def _pybullet(**overrides):
    return make_backend("pybullet", 1, 0.005, preset="matched", seed=0, **overrides)


def test_urdf_carries_the_paper_vehicle():
    backend = _pybullet()
    mass, _, inertia, *_ = pb.getDynamicsInfo(backend.bodies[0], -1, physicsClientId=backend.client)
    assert mass == pytest.approx(2.15) and np.allclose(inertia, [0.022, 0.022, 0.035])
    props = urdf_properties()
    assert props["arm"] == P.d and props["c_tf"] == P.c_tf and props["thrust2weight"] == P.c_tw


def test_matched_preset_follows_the_training_env_to_millimetres():
    thrusts = _thrusts()
    ode_x, ode_end = _fly(ODEBackend(1, 0.005), thrusts)
    pyb_x, pyb_end = _fly(_pybullet(), thrusts)
    assert np.abs(ode_x[-1] - ode_x[0]).max() > 0.5  # a large, tumbling excursion
    assert np.linalg.norm(ode_x - pyb_x, axis=1).max() < 3e-3
    assert np.abs(ode_end.R - pyb_end.R).max() < 2e-3 and np.abs(ode_end.W - pyb_end.W).max() < 2e-2


def test_hover_holds():
    xs, end = _fly(_pybullet(), np.full((400, 1, 4), P.hover_thrust), QuadrotorState(np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3)))
    assert np.abs(xs).max() < 1e-6 and np.abs(end.W).max() < 1e-6


@pytest.mark.parametrize("motor", range(4))
def test_each_rotor_and_yaw_turn_the_vehicle_as_in_the_paper_frame(motor):
    thrusts = np.full((20, 1, 4), P.hover_thrust)
    thrusts[:, 0, motor] += 1.0
    level = QuadrotorState(np.zeros(3), np.zeros(3), rotation_from_euler(0.0, 0.0, 0.8), np.zeros(3))
    _, ode = _fly(ODEBackend(1, 0.005), thrusts, level)
    _, pyb = _fly(_pybullet(), thrusts, level)
    assert np.abs(ode.W).max() > 0.5
    np.testing.assert_allclose(pyb.W, ode.W, rtol=0.03, atol=1e-3)  # roll/pitch and the reactive yaw
    np.testing.assert_allclose(pyb.x, ode.x, atol=1e-4)


def test_vehicle_cannot_pass_through_the_ground():
    backend = _pybullet(altitude=0.5)
    start = QuadrotorState(np.zeros(3), np.array([0.0, 0.0, 2.0]), np.eye(3), np.zeros(3))  # diving at 2 m/s
    xs, _ = _fly(backend, np.zeros((400, 1, 4)), start)
    assert xs[:, 2].max() < 0.5 - 0.04  # z points down: the body stays above the plane at z = 0.5 m
    assert xs[-1, 2] == pytest.approx(0.5 - 0.05, abs=0.01)  # resting on it


EFFECTS = {
    "motor_time_constant": 0.03,
    "drag_xy": 0.3,
    "drag_z": 0.36,
    "ground_effect": True,
    "action_delay_steps": 1,
    "mass_scale": 1.03,
    "inertia_scale": 1.05,
    "c_tf_scale": 0.9,
    "motor_gains": (0.98, 1.02, 1.0, 0.97),
    "bullet_damping": True,
}


@pytest.mark.parametrize("name", sorted(EFFECTS))
def test_each_effect_changes_the_motion_only_when_on(name):
    thrusts = _thrusts(100, seed=1, spread=1.0)
    low = QuadrotorState(np.zeros(3), np.array([0.5, -0.3, 0.2]), rotation_from_euler(0.2, -0.1, 0.7), np.array([0.5, -0.3, 1.0]))
    altitude = {"altitude": 0.4}  # near the ground, so the ground effect can act
    runs = [_pybullet(**altitude), _pybullet(**altitude, **{name: getattr(GapModel(), name)}), _pybullet(**altitude, **{name: EFFECTS[name]})]
    reference, off, on = [np.concatenate([_fly(b, thrusts, low)[0].ravel(), b.state.R.ravel()]) for b in runs]
    np.testing.assert_array_equal(off, reference)
    assert np.abs(on - reference).max() > 1e-4


def test_sensor_noise_and_delay_reach_observations_not_the_true_state():
    noisy = _pybullet(position_noise=0.01, sensor_delay_steps=2)
    clean = _pybullet()
    thrusts = _thrusts(50, seed=2, spread=0.5)
    xs_noisy, _ = _fly(noisy, thrusts)
    xs_clean, _ = _fly(clean, thrusts)
    np.testing.assert_allclose(xs_noisy, xs_clean, atol=1e-12)  # sensing does not change the physics
    sensed_error = noisy.sensed_state.x[0] - noisy.state.x[0]
    assert 0.0 < np.linalg.norm(sensed_error) < 0.2
    assert noisy.has_sensor_model and not clean.has_sensor_model


def test_bad_pybullet_options_are_named():
    with pytest.raises(ValueError, match="unknown pybullet preset"):
        make_backend("pybullet", 1, 0.005, preset="wild")
    with pytest.raises(TypeError, match="drag"):
        make_backend("pybullet", 1, 0.005, dragg=1.0)
    with pytest.raises(ValueError, match="multiple of the control rate"):
        make_backend("pybullet", 1, 0.005, physics_hz=300)


@pytest.mark.parametrize("env_id", ["QuadrotorSARL-v0", "QuadrotorMARL-v0"])
def test_envs_run_unchanged_on_pybullet(env_id):
    ode = gym.make(env_id, domain_randomization=False)
    pyb = gym.make(env_id, domain_randomization=False, physics="pybullet", physics_kwargs={"preset": "matched"})
    options = {"state": {"x": [0.1, 0.0, -0.1], "R": rotation_from_euler(0.1, 0.0, 0.5)}}
    o1, _ = ode.reset(options=options)
    o2, _ = pyb.reset(options=options)
    assert o1.shape == o2.shape and np.allclose(o1, o2, atol=1e-6)
    nominal = ode.unwrapped.nominal_action.astype(np.float32)
    for _ in range(100):
        o1, r1, *_ = ode.step(nominal)
        o2, r2, *_ = pyb.step(nominal)
    np.testing.assert_allclose(o1, o2, atol=2e-3)
    assert r1 == pytest.approx(r2, abs=1e-3)


def test_geometric_controller_holds_in_the_realistic_preset():
    kw = {"physics": "pybullet", "physics_kwargs": {"preset": "realistic", "seed": 0}}
    assert PRESETS["realistic"].has_sensor_model
    rows = run_protocol(GeometricController(QuadrotorVecEnv("sarl", 1)), "sarl", ProtocolConfig(n_starts=20), env_kwargs=kw)
    assert all(r.crashes == 0 for r in rows)
    assert rows[0].ex_cm < 4.0 and rows[0].eb1_deg < 4.0 and rows[1].eb1_deg < 30.0


def test_closing_the_env_releases_its_bullet_client():
    env = gym.make("QuadrotorSARL-v0", physics="pybullet", physics_kwargs={"preset": "matched"})
    client = env.unwrapped._core.backend.client
    assert pb.isConnected(client)
    env.close()
    assert not pb.isConnected(client)
