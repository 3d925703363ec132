"""PyBullet backend: the same vehicles in Bullet, with the effects the training env lacks (``GapModel``).

Bullet is z-up, the paper z-down; F = diag(1, -1, -1): x_p = F (x_b - origin), v_p = F v_b,
R_p = F R_b F, Omega_p = F R_b^T omega_b.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as pb

from sb3_quadmarl.dynamics.params import QuadrotorParams
from sb3_quadmarl.dynamics.so3 import hat
from sb3_quadmarl.physics.base import PhysicsBackend, QuadrotorState

URDF_PATH = Path(__file__).parent / "assets" / "quadrotor.urdf"
FLIP = np.diag([1.0, -1.0, -1.0])  # paper frame <-> Bullet frame
SPACING = 50.0  # m between vehicles simulated in one world: they never meet
SENSOR_STREAM = 0x5E_11_50  # mixed into a vehicle's seed: its noise is not the env's own random stream
GOAL_COLOR, HEADING_COLOR = (0.1, 0.1, 0.1), (1.0, 0.5, 0.05)


@dataclass(frozen=True)
class GapModel:
    """Physics the training env lacks. Every effect is off at its zero value.

    :param physics_hz: Bullet time step rate [Hz]; a multiple of the 200 Hz control.
    :param motor_time_constant: first-order lag of each motor's thrust [s] (0: none).
    :param drag_xy: linear drag in the body b1-b2 plane [N s/m]. :param drag_z: along b3 [N s/m].
    :param ground_effect: scale thrust by 1 / (1 - (R_p / 4h)^2) (Cheeseman-Bennett) near the ground.
    :param prop_radius: rotor radius R_p for the ground effect [m].
    :param altitude: height of the paper-frame origin above the ground plane [m].
    :param position_noise: sensor noise std of x [m]. :param velocity_noise: of v [m/s].
    :param attitude_noise_deg: of a random small rotation applied to R [deg].
    :param rate_noise: of Omega [rad/s].
    :param sensor_delay_steps: sensed state is this many control steps old.
    :param action_delay_steps: motor commands are applied this many control steps late.
    :param mass_scale: vehicle mass times this (parameter offset). :param inertia_scale: J times this.
    :param c_tf_scale: reactive torque coefficient times this.
    :param motor_gains: per-motor thrust gains (a motor that makes 3 % less: 0.97).
    :param bullet_damping: keep Bullet's default linear/angular damping (an unmodeled drag).
    """

    physics_hz: int = 1000
    motor_time_constant: float = 0.0
    drag_xy: float = 0.0
    drag_z: float = 0.0
    ground_effect: bool = False
    prop_radius: float = 0.14
    altitude: float = 2.0
    position_noise: float = 0.0
    velocity_noise: float = 0.0
    attitude_noise_deg: float = 0.0
    rate_noise: float = 0.0
    sensor_delay_steps: int = 0
    action_delay_steps: int = 0
    mass_scale: float = 1.0
    inertia_scale: float = 1.0
    c_tf_scale: float = 1.0
    motor_gains: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    bullet_damping: bool = False

    @property
    def has_sensor_model(self) -> bool:
        return bool(self.position_noise or self.velocity_noise or self.attitude_noise_deg or self.rate_noise) or self.sensor_delay_steps > 0


PRESETS: dict[str, GapModel] = {
    "matched": GapModel(),  # Bullet's integrator alone: frames, signs and units against the training env
    "realistic": GapModel(  # the sim-to-sim default
        motor_time_constant=0.03, drag_xy=0.3, drag_z=0.36, ground_effect=True,
        position_noise=0.005, velocity_noise=0.02, attitude_noise_deg=0.5, rate_noise=0.01,
        sensor_delay_steps=1, action_delay_steps=1,
        mass_scale=1.03, inertia_scale=1.05, c_tf_scale=0.95, motor_gains=(0.98, 1.02, 1.0, 0.97),
    ),
}


def urdf_properties(path: Path = URDF_PATH) -> dict[str, float]:
    """The vehicle constants of the URDF's ``<properties>`` element, by attribute name."""
    return {k: float(v) for k, v in ET.parse(path).getroot().find("properties").attrib.items()}


def _quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """Rotation matrix -> Bullet quaternion (x, y, z, w)."""
    w = np.sqrt(max(0.0, 1.0 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = np.copysign(np.sqrt(max(0.0, 1.0 + R[0, 0] - R[1, 1] - R[2, 2])) / 2, R[2, 1] - R[1, 2])
    y = np.copysign(np.sqrt(max(0.0, 1.0 - R[0, 0] + R[1, 1] - R[2, 2])) / 2, R[0, 2] - R[2, 0])
    z = np.copysign(np.sqrt(max(0.0, 1.0 - R[0, 0] - R[1, 1] + R[2, 2])) / 2, R[1, 0] - R[0, 1])
    q = np.array([x, y, z, w])
    return tuple(q / np.linalg.norm(q))


def _small_rotation(rng: np.random.Generator, std: float) -> np.ndarray:
    """A random rotation by an angle of about ``std`` rad (Rodrigues' formula)."""
    w = rng.normal(0.0, std, 3)
    angle = np.linalg.norm(w)
    if angle < 1e-12:
        return np.eye(3)
    K = hat(w / angle)
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


class PyBulletBackend(PhysicsBackend):
    """N quadrotors in one Bullet world (DIRECT mode), forces applied per rotor.

    :param n_envs: number of vehicles (placed ``SPACING`` m apart, so they never interact).
    :param dt: control period [s].
    :param preset: ``"realistic"`` (default) or ``"matched"``; see :data:`PRESETS`.
    :param gui: open Bullet's GUI instead of DIRECT (for watching a single vehicle).
    :param seed: seed of the vehicles' shared sensor-noise stream (:meth:`seed` gives one its own).
    :param overrides: any :class:`GapModel` field.
    """

    def __init__(self, n_envs: int, dt: float, preset: str = "realistic", gui: bool = False, seed: int | None = None, **overrides: Any) -> None:
        super().__init__(n_envs, dt)
        if preset not in PRESETS:
            raise ValueError(f"unknown pybullet preset {preset!r}; available: {sorted(PRESETS)}")
        valid = {f.name for f in fields(GapModel)}
        if unknown := sorted(set(overrides) - valid):
            raise TypeError(f"unknown pybullet option(s) {unknown}; valid: {sorted(valid)}")
        self.gap = replace(PRESETS[preset], **overrides)
        substeps = self.gap.physics_hz * dt
        if abs(substeps - round(substeps)) > 1e-9 or round(substeps) < 1:
            raise ValueError(f"physics_hz={self.gap.physics_hz} must be a multiple of the control rate {1 / dt:g} Hz")
        self.substeps = int(round(substeps))
        self._rngs = [np.random.default_rng(seed)] * n_envs  # per vehicle: the shared stream until seed() is called
        self._debug_items: dict[tuple[int, str], Any] = {}  # GUI lines drawn by show_goal, and what they show
        self.client = c = pb.connect(pb.GUI if gui else pb.DIRECT)
        pb.setTimeStep(1.0 / self.gap.physics_hz, physicsClientId=c)
        pb.setGravity(0.0, 0.0, -QuadrotorParams().g, physicsClientId=c)
        ground = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        self.ground = pb.createMultiBody(0.0, ground, physicsClientId=c)
        self.origins = np.array([[SPACING * k, 0.0, self.gap.altitude] for k in range(n_envs)])
        self.bodies = [pb.loadURDF(str(URDF_PATH), basePosition=origin.tolist(), flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
                       for origin in self.origins]
        if not self.gap.bullet_damping:
            for body in self.bodies:
                pb.changeDynamics(body, -1, linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
        n, nominal = n_envs, QuadrotorParams()
        self._arm = np.full(n, nominal.d)
        self._c_tf = np.full(n, nominal.c_tf * self.gap.c_tf_scale)
        self._thrust = np.full((n, 4), nominal.hover_thrust)  # actual (lagged) motor thrusts
        self._pending = [np.full((n, 4), nominal.hover_thrust) for _ in range(self.gap.action_delay_steps)]  # late commands
        self._state = QuadrotorState(np.zeros((n, 3)), np.zeros((n, 3)), np.tile(np.eye(3), (n, 1, 1)), np.zeros((n, 3)))
        self._history = [self._state.copy() for _ in range(self.gap.sensor_delay_steps + 1)]
        self._sensed = self._state.copy() if self.gap.has_sensor_model else self._state

    def reset(self, index: int, state: QuadrotorState, params: QuadrotorParams) -> None:
        g, c, body = self.gap, self.client, self.bodies[index]
        J = np.diag(params.J) * g.inertia_scale
        pb.changeDynamics(body, -1, mass=params.m * g.mass_scale, localInertiaDiagonal=J.tolist(), physicsClientId=c)
        R_b = FLIP @ state.R @ FLIP
        pb.resetBasePositionAndOrientation(body, (self.origins[index] + FLIP @ state.x).tolist(), _quaternion(R_b), physicsClientId=c)
        pb.resetBaseVelocity(body, (FLIP @ state.v).tolist(), (R_b @ FLIP @ state.W).tolist(), physicsClientId=c)
        self._arm[index], self._c_tf[index] = params.d, params.c_tf * g.c_tf_scale
        for thrust in (self._thrust, *self._pending):  # motors spun up to hover, as the ODE env's instant motors
            thrust[index] = params.hover_thrust
        self._read(index)
        if self.gap.has_sensor_model:
            for past in self._history:
                past.x[index], past.v[index], past.R[index], past.W[index] = state.x, state.v, state.R, state.W
            self._sense([index])

    def step(self, thrusts: np.ndarray) -> None:
        g = self.gap
        command = np.asarray(thrusts, dtype=float) * np.asarray(g.motor_gains)
        if g.action_delay_steps > 0:
            self._pending.append(command)
            command = self._pending.pop(0)
        lag = 1.0 if g.motor_time_constant <= 0 else 1.0 - np.exp(-(1.0 / g.physics_hz) / g.motor_time_constant)
        for _ in range(self.substeps):
            self._thrust += lag * (command - self._thrust)  # exact first-order lag per substep
            self._apply_wrench()
            pb.stepSimulation(physicsClientId=self.client)
        for k in range(self.n_envs):
            self._read(k)
        if g.has_sensor_model:
            self._history.append(self._state.copy())
            self._history.pop(0)
            self._sense(range(self.n_envs))

    @property
    def state(self) -> QuadrotorState:
        return self._state

    @property
    def sensed_state(self) -> QuadrotorState:
        return self._sensed

    @property
    def has_sensor_model(self) -> bool:
        return self.gap.has_sensor_model

    def seed(self, index: int, seed: int) -> None:
        """Give vehicle ``index`` a sensor-noise stream of its own, from ``seed``."""
        self._rngs[index] = np.random.default_rng([int(seed), SENSOR_STREAM])

    def show_goal(self, index: int, x_goal: np.ndarray, b1d: np.ndarray) -> None:
        """In the GUI: mark vehicle ``index``'s goal ``x_goal`` [m] and heading ``b1d`` (paper frame) and look at it."""
        c, origin = self.client, self.origins[index]
        centre = origin + FLIP @ np.asarray(x_goal, dtype=float)
        drawn = np.concatenate([centre, np.asarray(b1d, dtype=float)])
        if (index, "drawn") in self._debug_items and np.array_equal(self._debug_items[index, "drawn"], drawn):
            return  # unchanged: leave the lines, and the camera where the user moved it
        self._debug_items[index, "drawn"] = drawn
        for name, start, end, color in (("goal", centre - [0.0, 0.0, 0.15], centre + [0.0, 0.0, 0.15], GOAL_COLOR),
                                        ("heading", centre, centre + 0.5 * (FLIP @ np.asarray(b1d, dtype=float)), HEADING_COLOR)):
            key = (index, name)
            kwargs = {"replaceItemUniqueId": self._debug_items[key]} if key in self._debug_items else {}
            self._debug_items[key] = pb.addUserDebugLine(start.tolist(), end.tolist(), color, lineWidth=3, physicsClientId=c, **kwargs)
        pb.resetDebugVisualizerCamera(2.5, 40.0, -25.0, centre.tolist(), physicsClientId=c)

    def close(self) -> None:
        if pb.isConnected(self.client):
            pb.disconnect(self.client)

    def _rotor_thrusts(self) -> np.ndarray:
        T = self._thrust
        if not self.gap.ground_effect:
            return T
        s, d = self._state, self._arm
        # rotor heights: altitude - z_p of the rotor at x + R (d * axis), axes +b1, +b2, -b1, -b2
        dz = np.stack([s.R[:, 2, 0], s.R[:, 2, 1], -s.R[:, 2, 0], -s.R[:, 2, 1]], axis=1) * d[:, None]
        height = np.maximum(self.gap.altitude - (s.x[:, 2:3] + dz), 0.6 * self.gap.prop_radius)
        return T / (1.0 - (self.gap.prop_radius / (4.0 * height)) ** 2)

    def _apply_wrench(self) -> None:
        c, T = self.client, self._rotor_thrusts()
        for k, body in enumerate(self.bodies):
            d = self._arm[k]
            for i, pos in enumerate(((d, 0.0, 0.0), (0.0, -d, 0.0), (-d, 0.0, 0.0), (0.0, d, 0.0))):
                pb.applyExternalForce(body, -1, (0.0, 0.0, T[k, i]), pos, pb.LINK_FRAME, physicsClientId=c)
            yaw = self._c_tf[k] * (T[k, 0] - T[k, 1] + T[k, 2] - T[k, 3])  # = -M3 about Bullet's z = -b3
            pb.applyExternalTorque(body, -1, (0.0, 0.0, yaw), pb.LINK_FRAME, physicsClientId=c)
            if self.gap.drag_xy or self.gap.drag_z:
                _, quat = pb.getBasePositionAndOrientation(body, physicsClientId=c)
                v, _ = pb.getBaseVelocity(body, physicsClientId=c)
                R = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
                drag = -R @ (np.array([self.gap.drag_xy, self.gap.drag_xy, self.gap.drag_z]) * (R.T @ np.array(v)))
                pb.applyExternalForce(body, -1, drag.tolist(), (0.0, 0.0, 0.0), pb.LINK_FRAME, physicsClientId=c)

    def _read(self, k: int) -> None:
        c, body, s = self.client, self.bodies[k], self._state
        pos, quat = pb.getBasePositionAndOrientation(body, physicsClientId=c)
        v, w = pb.getBaseVelocity(body, physicsClientId=c)
        R_b = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
        s.x[k] = FLIP @ (np.array(pos) - self.origins[k])
        s.v[k] = FLIP @ np.array(v)
        s.R[k] = FLIP @ R_b @ FLIP
        s.W[k] = FLIP @ (R_b.T @ np.array(w))

    def _sense(self, indices) -> None:
        """Sensed state of envs ``indices``: the oldest kept state plus sensor noise."""
        g, old, out = self.gap, self._history[0], self._sensed
        for k in indices:
            rng = self._rngs[k]
            out.x[k] = old.x[k] + (rng.normal(0.0, g.position_noise, 3) if g.position_noise else 0.0)
            out.v[k] = old.v[k] + (rng.normal(0.0, g.velocity_noise, 3) if g.velocity_noise else 0.0)
            out.W[k] = old.W[k] + (rng.normal(0.0, g.rate_noise, 3) if g.rate_noise else 0.0)
            out.R[k] = old.R[k] @ _small_rotation(rng, np.deg2rad(g.attitude_noise_deg)) if g.attitude_noise_deg else old.R[k]
