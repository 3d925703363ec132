"""Physics backend that integrates the paper's equations of motion with fixed-step RK4."""

from __future__ import annotations

import numpy as np

from sb3_quadmarl.dynamics.eom import rk4_step
from sb3_quadmarl.dynamics.params import QuadrotorParams
from sb3_quadmarl.physics.base import PhysicsBackend, QuadrotorState


class ODEBackend(PhysicsBackend):
    """The training env's physics: the EOM integrated with RK4, nothing else.

    :param n_envs: number of vehicles.
    :param dt: control period [s] (5 ms for the paper's 200 Hz).
    """

    def __init__(self, n_envs: int, dt: float) -> None:
        super().__init__(n_envs, dt)
        n = n_envs
        self._state = QuadrotorState(np.zeros((n, 3)), np.zeros((n, 3)), np.tile(np.eye(3), (n, 1, 1)), np.zeros((n, 3)))
        nominal = QuadrotorParams()
        self._m, self._g, self._d, self._c_tf = (np.full(n, value) for value in (nominal.m, nominal.g, nominal.d, nominal.c_tf))
        self._J = np.tile(nominal.J, (n, 1, 1))
        self._J_inv = np.tile(np.linalg.inv(nominal.J), (n, 1, 1))

    def reset(self, index: int, state: QuadrotorState, params: QuadrotorParams) -> None:
        s = self._state
        s.x[index], s.v[index], s.R[index], s.W[index] = state.x, state.v, state.R, state.W
        self._m[index], self._g[index], self._d[index], self._c_tf[index] = params.m, params.g, params.d, params.c_tf
        self._J[index] = params.J
        self._J_inv[index] = np.linalg.inv(params.J)

    def step(self, thrusts: np.ndarray) -> None:
        s = self._state
        rk4_step(s.x, s.v, s.R, s.W, thrusts, self._m, self._g, self._d, self._c_tf, self._J, self._J_inv, self.dt, 1)

    @property
    def state(self) -> QuadrotorState:
        return self._state
