"""Equations of motion on SO(3) (paper eqs. x_dot, v_dot, R_dot, W_dot) and the RK4 integrator.

Inertial e3 points down: gravity acts along +e3, the thrust along -b3.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from sb3_quadmarl.dynamics.mixer import thrusts_to_wrench
from sb3_quadmarl.dynamics.so3 import cross3, matvec3, reorthonormalize3


@njit(cache=True)
def equations_of_motion(v, R, W, f, M, m, g, J, J_inv):
    """Time derivatives (x_dot, v_dot, R_dot, W_dot) of the state for thrust f and moment M."""
    x_dot = v.copy()  # eq. (x_dot)
    v_dot = np.empty(3)  # eq. (v_dot): m v_dot = m g e3 - f R e3
    for i in range(3):
        v_dot[i] = -f / m * R[i, 2]
    v_dot[2] += g
    R_dot = np.empty((3, 3))  # eq. (R_dot): R_dot = R hat(W)
    for i in range(3):
        R_dot[i, 0] = R[i, 1] * W[2] - R[i, 2] * W[1]
        R_dot[i, 1] = R[i, 2] * W[0] - R[i, 0] * W[2]
        R_dot[i, 2] = R[i, 0] * W[1] - R[i, 1] * W[0]
    W_dot = matvec3(J_inv, M - cross3(W, matvec3(J, W)))  # eq. (W_dot)
    return x_dot, v_dot, R_dot, W_dot


@njit(cache=True)
def rk4_step(x, v, R, W, thrusts, m, g, d, c_tf, J, J_inv, dt, substeps):
    """Advance every env k in place by ``dt``, thrusts ``thrusts[k]`` held, in ``substeps`` RK4 steps
    each followed by a re-projection of R; arrays have a leading env axis."""
    h = dt / substeps
    for k in range(x.shape[0]):
        f, M = thrusts_to_wrench(thrusts[k], d[k], c_tf[k])
        xk, vk, Rk, Wk = x[k].copy(), v[k].copy(), R[k].copy(), W[k].copy()
        for _ in range(substeps):
            k1 = equations_of_motion(vk, Rk, Wk, f, M, m[k], g[k], J[k], J_inv[k])
            k2 = equations_of_motion(vk + 0.5 * h * k1[1], Rk + 0.5 * h * k1[2], Wk + 0.5 * h * k1[3], f, M, m[k], g[k], J[k], J_inv[k])
            k3 = equations_of_motion(vk + 0.5 * h * k2[1], Rk + 0.5 * h * k2[2], Wk + 0.5 * h * k2[3], f, M, m[k], g[k], J[k], J_inv[k])
            k4 = equations_of_motion(vk + h * k3[1], Rk + h * k3[2], Wk + h * k3[3], f, M, m[k], g[k], J[k], J_inv[k])
            xk = xk + h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
            vk = vk + h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
            Rk = reorthonormalize3(Rk + h / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]))
            Wk = Wk + h / 6.0 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        x[k], v[k], R[k], W[k] = xk, vk, Rk, Wk


def derivatives_numpy(state: np.ndarray, thrusts: np.ndarray, params) -> np.ndarray:
    """Flat 18-vector form (x, v, vec R row-major, W) of the EOM, for reference integrators."""
    v, R, W = state[3:6], state[6:15].reshape(3, 3), state[15:18]
    f, M = thrusts_to_wrench(np.asarray(thrusts, dtype=float), params.d, params.c_tf)
    out = equations_of_motion(v, R, W, f, M, params.m, params.g, params.J, np.linalg.inv(params.J))
    return np.concatenate([out[0], out[1], out[2].ravel(), out[3]])
