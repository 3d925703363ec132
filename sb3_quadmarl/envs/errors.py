"""Tracking errors of the paper, expressed in the goal frame, and the leaky integrals.

The goal frame G is the commanded heading: its first axis is b1d, its third is e3. Rotating
about e3 and translating are symmetries of the dynamics (gravity is along e3), so a policy
that sees errors in G flies the same for any x_d and any b1d.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from sb3_quadmarl.dynamics.so3 import matTmul3, matTvec3


class ErrorState:
    """Preallocated error arrays for ``n`` envs (SI units; vectors in the goal frame).

    e_x, e_v: position / velocity errors; e_W: body-rate error Omega - Omega_d; R_rel: attitude
    R_G^T R, whose columns are b1, b2, b3 seen in G; e_w12 = e_W1 b1 + e_W2 b2 (the b3 rate);
    e_b1: signed heading error about b3 [rad]; e_b3: tilt of b3 from e3 [rad];
    I_x, I_b1: leaky integrals of e_x [m s] and e_b1 [rad s].
    """

    def __init__(self, n: int) -> None:
        self.e_x = np.zeros((n, 3))
        self.e_v = np.zeros((n, 3))
        self.e_W = np.zeros((n, 3))
        self.R_rel = np.tile(np.eye(3), (n, 1, 1))
        self.e_w12 = np.zeros((n, 3))
        self.e_b1 = np.zeros(n)
        self.e_b3 = np.zeros(n)
        self.I_x = np.zeros((n, 3))
        self.I_b1 = np.zeros(n)


@njit(cache=True)
def compute_errors(x, v, R, W, x_d, v_d, W_d, R_goal, e_x, e_v, e_W, R_rel, e_w12, e_b1, e_b3):
    """Fill the error arrays (all (N, ...)) from the state and the goal, in place."""
    for k in range(x.shape[0]):
        e_x[k] = matTvec3(R_goal[k], x[k] - x_d[k])  # e_x = x - x_d
        e_v[k] = matTvec3(R_goal[k], v[k] - v_d[k])  # e_v = v - v_d
        e_W[k] = W[k] - W_d[k]  # e_Omega = Omega - Omega_d
        Rk = matTmul3(R_goal[k], R[k])
        R_rel[k] = Rk
        for i in range(3):  # omega_12 = Omega_1 b1 + Omega_2 b2 (paper, decoupled b3 dynamics)
            e_w12[k, i] = e_W[k, 0] * Rk[i, 0] + e_W[k, 1] * Rk[i, 1]
        # b1c = (I - b3 b3^T) b1d with b1d = e1 in G; e_b1 = signed angle from b1c to b1 about b3
        b3x, b3y, b3z = Rk[0, 2], Rk[1, 2], Rk[2, 2]
        c0, c1, c2 = 1.0 - b3x * b3x, -b3x * b3y, -b3x * b3z
        cross_dot_b3 = (c1 * Rk[2, 0] - c2 * Rk[1, 0]) * b3x + (c2 * Rk[0, 0] - c0 * Rk[2, 0]) * b3y
        cross_dot_b3 += (c0 * Rk[1, 0] - c1 * Rk[0, 0]) * b3z
        e_b1[k] = np.arctan2(cross_dot_b3, c0 * Rk[0, 0] + c1 * Rk[1, 0] + c2 * Rk[2, 0])
        e_b3[k] = np.arctan2(np.sqrt(b3x * b3x + b3y * b3y), b3z)  # angle between b3 and b3d = e3


def leaky_integral_step(I: np.ndarray, e_prev: np.ndarray, e: np.ndarray, alpha: float, dt: float) -> None:
    """e_I_dot = -alpha e_I + e (paper eq. SS), trapezoidal (Tustin) over one step, in place."""
    a = 0.5 * alpha * dt
    I *= (1.0 - a) / (1.0 + a)
    I += (0.5 * dt / (1.0 + a)) * (e_prev + e)
