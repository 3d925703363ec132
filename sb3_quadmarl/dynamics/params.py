"""Physical parameters of the quadrotor (paper Table "Quadrotor nominal parameters")."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np


@dataclass(frozen=True)
class QuadrotorParams:
    """Rigid-body and motor parameters, SI units.

    :param m: mass [kg].
    :param d: distance from each rotor centre to the b3 axis [m].
    :param J: inertia matrix in the body frame [kg m^2] (3x3).
    :param c_tf: reactive torque per unit thrust [m] (paper c_{tau f}).
    :param c_tw: thrust-to-weight coefficient; sets the per-motor maximum ``T_max``.
    :param g: gravitational acceleration [m/s^2], along +e3 (e3 points down).
    :param T_min: minimum thrust of each motor [N].
    """

    m: float = 2.15
    d: float = 0.23
    J: np.ndarray = field(default_factory=lambda: np.diag([0.022, 0.022, 0.035]))
    c_tf: float = 0.0135
    c_tw: float = 2.2
    g: float = 9.81
    T_min: float = 0.5

    def __post_init__(self) -> None:
        J = np.array(self.J, dtype=float)
        if J.shape != (3, 3) or not np.allclose(J, J.T) or np.any(np.linalg.eigvalsh(J) <= 0):
            raise ValueError(f"J must be a symmetric positive definite 3x3 matrix, got {self.J!r}")
        object.__setattr__(self, "J", J)
        for name in ("m", "d", "c_tf", "c_tw", "g"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"parameter {name} must be positive and finite, got {value!r}")
        if not 0 <= self.T_min < self.T_max:
            raise ValueError(f"need 0 <= T_min < T_max, got T_min={self.T_min}, T_max={self.T_max}")

    @property
    def T_max(self) -> float:
        """Per-motor maximum thrust [N]: c_tw * m * g / 4."""
        return self.c_tw * self.m * self.g / 4.0

    @property
    def hover_thrust(self) -> float:
        """Per-motor thrust that holds a level hover [N]: m g / 4."""
        return self.m * self.g / 4.0

    def randomized(self, rng: np.random.Generator, spread: float = 0.05) -> "QuadrotorParams":
        """Domain randomization: m, d, J1 (= J2), J3, c_tf and c_tw each uniform within ``±spread`` (relative)."""
        if not 0 <= spread < 1:
            raise ValueError(f"randomization spread must lie in [0, 1), got {spread}")
        k = rng.uniform(1.0 - spread, 1.0 + spread, size=6)
        J = self.J.copy()
        J[0, 0] *= k[2]
        J[1, 1] = J[0, 0]
        J[2, 2] *= k[3]
        return replace(self, m=self.m * k[0], d=self.d * k[1], J=J, c_tf=self.c_tf * k[4], c_tw=self.c_tw * k[5])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, QuadrotorParams):
            return NotImplemented
        return all(np.array_equal(getattr(self, k), getattr(other, k)) for k in ("m", "d", "J", "c_tf", "c_tw", "g", "T_min"))

    __hash__ = None  # type: ignore[assignment]
