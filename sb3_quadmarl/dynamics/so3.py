"""SO(3) helpers: hat/vee maps, re-projection onto SO(3) and the numba 3-vector kernels of the integrator."""

from __future__ import annotations

import numpy as np
from numba import njit


def hat(w: np.ndarray) -> np.ndarray:
    """Hat map R^3 -> so(3): ``hat(x) @ y == cross(x, y)``. Works on (..., 3)."""
    w = np.asarray(w, dtype=float)
    out = np.zeros(w.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -w[..., 2], w[..., 1]
    out[..., 1, 0], out[..., 1, 2] = w[..., 2], -w[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -w[..., 1], w[..., 0]
    return out


def vee(S: np.ndarray) -> np.ndarray:
    """Vee map so(3) -> R^3, the inverse of :func:`hat`. Works on (..., 3, 3)."""
    S = np.asarray(S, dtype=float)
    return np.stack([S[..., 2, 1], S[..., 0, 2], S[..., 1, 0]], axis=-1)


def project_to_so3(M: np.ndarray) -> np.ndarray:
    """Nearest rotation matrix (Frobenius norm) to ``M`` via a sign-corrected SVD."""
    U, _, Vt = np.linalg.svd(np.asarray(M, dtype=float))
    D = np.ones(U.shape[:-2] + (3,))
    D[..., 2] = np.sign(np.linalg.det(U @ Vt))
    return (U * D[..., None, :]) @ Vt


def is_rotation(R: np.ndarray, atol: float = 1e-6) -> bool:
    """True when ``R`` is a 3x3 orthonormal matrix with determinant +1."""
    R = np.asarray(R, dtype=float)
    return (R.shape == (3, 3) and bool(np.all(np.isfinite(R))) and np.allclose(R.T @ R, np.eye(3), atol=atol)
            and abs(np.linalg.det(R) - 1.0) < atol)


def rotation_z(angle: float) -> np.ndarray:
    """Rotation by ``angle`` (rad) about e3."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (extrinsic x-y-z, as the released env draws attitudes)."""
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    Ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    return rotation_z(yaw) @ Ry @ Rx


@njit(cache=True, inline="always")
def cross3(a, b):
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit(cache=True, inline="always")
def matvec3(A, b):
    out = np.empty(3)
    for i in range(3):
        out[i] = A[i, 0] * b[0] + A[i, 1] * b[1] + A[i, 2] * b[2]
    return out


@njit(cache=True, inline="always")
def matTmul3(A, B):
    """A^T B."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = A[0, i] * B[0, j] + A[1, i] * B[1, j] + A[2, i] * B[2, j]
    return out


@njit(cache=True)
def reorthonormalize3(R):
    """One Newton-Schulz step R <- R (3I - R^T R) / 2 towards the polar factor of R (machine precision after RK4)."""
    RtR = matTmul3(R, R)
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(3):
                c = -RtR[k, j]
                if k == j:
                    c += 3.0
                acc += R[i, k] * c
            out[i, j] = 0.5 * acc
    return out
