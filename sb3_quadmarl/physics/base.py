"""The physics-backend interface: N quadrotors advanced together by motor thrusts (paper frame, SI units)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Callable

import numpy as np

from sb3_quadmarl.dynamics.params import QuadrotorParams


@dataclass
class QuadrotorState:
    """Position x, velocity v (inertial), attitude R = [b1 b2 b3] and body rate W, of one vehicle or a batch."""

    x: np.ndarray
    v: np.ndarray
    R: np.ndarray
    W: np.ndarray

    def __getitem__(self, k: int) -> "QuadrotorState":
        return QuadrotorState(self.x[k].copy(), self.v[k].copy(), self.R[k].copy(), self.W[k].copy())

    def copy(self) -> "QuadrotorState":
        return QuadrotorState(self.x.copy(), self.v.copy(), self.R.copy(), self.W.copy())


class PhysicsBackend(ABC):
    """Advances ``n_envs`` quadrotors by one control period ``dt`` per :meth:`step`.

    :param n_envs: number of vehicles simulated side by side.
    :param dt: control period [s]; motor thrust commands are held over it.
    """

    def __init__(self, n_envs: int, dt: float) -> None:
        if n_envs < 1:
            raise ValueError(f"n_envs must be >= 1, got {n_envs}")
        if not dt > 0:
            raise ValueError(f"dt must be positive, got {dt}")
        self.n_envs = n_envs
        self.dt = dt

    @abstractmethod
    def reset(self, index: int, state: QuadrotorState, params: QuadrotorParams) -> None:
        """Place vehicle ``index`` in ``state`` with physical parameters ``params``."""

    @abstractmethod
    def step(self, thrusts: np.ndarray) -> None:
        """Apply motor thrusts (n_envs, 4) [N] for ``dt`` seconds."""

    @property
    @abstractmethod
    def state(self) -> QuadrotorState:
        """Batched state of all vehicles (arrays with a leading env axis; do not modify)."""

    @property
    def sensed_state(self) -> QuadrotorState:
        """The state as the vehicle's sensors report it (noise, delay); the true state here."""
        return self.state

    @property
    def has_sensor_model(self) -> bool:
        """Whether :attr:`sensed_state` differs from :attr:`state`."""
        return False

    def seed(self, index: int, seed: int) -> None:
        """Seed the random effects (sensor noise) of vehicle ``index`` with ``seed``; ``reset(seed=...)`` calls it."""

    def close(self) -> None:
        """Release simulator resources."""


_BACKENDS: dict[str, Callable[..., PhysicsBackend]] = {}


def register_backend(name: str, factory: Callable[..., PhysicsBackend]) -> None:
    """Make ``physics=name`` available to the envs."""
    _BACKENDS[name] = factory


def backend_names() -> list[str]:
    """Names of the registered physics backends."""
    return sorted(_BACKENDS)


def make_backend(name: str, n_envs: int, dt: float, **kwargs) -> PhysicsBackend:
    """Build the physics backend called ``name`` (e.g. ``"ode"``)."""
    if name not in _BACKENDS:
        raise ValueError(f"unknown physics backend {name!r}; available: {sorted(_BACKENDS)}")
    return _BACKENDS[name](n_envs=n_envs, dt=dt, **kwargs)
