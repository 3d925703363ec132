"""The paper's mixer (eq. ``mixer``), its inverse, and allocation under per-motor limits.

Rotor layout implied by the mixer: motor 1 on +b1, 2 on +b2, 3 on -b1, 4 on -b2, each at
distance ``d`` from b3; motors 2 and 4 produce +M3.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def mixer_matrix(d: float, c_tf: float) -> np.ndarray:
    """(T1..T4) = A (f, M1, M2, M3): the matrix of paper eq. (mixer)."""
    return 0.25 * np.array([[1.0, 0.0, 2.0 / d, -1.0 / c_tf], [1.0, -2.0 / d, 0.0, 1.0 / c_tf],
                            [1.0, 0.0, -2.0 / d, -1.0 / c_tf], [1.0, 2.0 / d, 0.0, 1.0 / c_tf]])


def wrench_matrix(d: float, c_tf: float) -> np.ndarray:
    """(f, M1, M2, M3) = B (T1..T4), the inverse of :func:`mixer_matrix`."""
    return np.array([[1.0, 1.0, 1.0, 1.0], [0.0, -d, 0.0, d], [d, 0.0, -d, 0.0], [-c_tf, c_tf, -c_tf, c_tf]])


@njit(cache=True, inline="always")
def thrusts_to_wrench(T, d, c_tf):
    """Total thrust f and body moment M of motor thrusts T (inverse of eq. mixer)."""
    f = T[0] + T[1] + T[2] + T[3]
    M = np.empty(3)
    M[0] = d * (T[3] - T[1])
    M[1] = d * (T[0] - T[2])
    M[2] = c_tf * (-T[0] + T[1] - T[2] + T[3])
    return f, M


@njit(cache=True)
def allocate_thrusts(wrench, d, c_tf, T_min, T_max):
    """Motor thrusts in [T_min, T_max] for wrenches (N, 4) = (f, M1, M2, M3): exact through eq. (mixer)
    when feasible, else |M1|, |M2| clipped first, then f, then M3 (translation before yaw).

    With a = (T1+T3)/2, b = (T2+T4)/2: T1,3 = a ± M2/2d, T2,4 = b ∓ M1/2d, a, b = f/4 ∓ M3/4c.
    """
    n = wrench.shape[0]
    out = np.empty((n, 4))
    lo, hi = T_min, T_max
    span = hi - lo
    for k in range(n):
        m1 = min(max(wrench[k, 1], -d * span), d * span)
        m2 = min(max(wrench[k, 2], -d * span), d * span)
        h1, h2 = abs(m1) / (2.0 * d), abs(m2) / (2.0 * d)  # half-differences of the pairs
        a_lo, a_hi = lo + h2, hi - h2
        b_lo, b_hi = lo + h1, hi - h1
        q = min(max(0.25 * wrench[k, 0], 0.5 * (a_lo + b_lo)), 0.5 * (a_hi + b_hi))  # f/4 = (a + b)/2
        y_lo = max(q - a_hi, b_lo - q)  # bounds on M3/(4c)
        y_hi = min(q - a_lo, b_hi - q)
        y = min(max(wrench[k, 3] / (4.0 * c_tf), y_lo), y_hi)
        a, b = q - y, q + y
        out[k, 0] = a + m2 / (2.0 * d)
        out[k, 1] = b - m1 / (2.0 * d)
        out[k, 2] = a - m2 / (2.0 * d)
        out[k, 3] = b + m1 / (2.0 * d)
        for i in range(4):  # guards float round-off only; the intervals above are exact
            out[k, i] = min(max(out[k, i], lo), hi)
    return out
