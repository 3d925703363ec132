"""Exploration noise correlated in time: Gaussian with an AR(1) memory per action dimension."""

from __future__ import annotations

import numpy as np
from numpy.typing import DTypeLike
from stable_baselines3.common.noise import NormalActionNoise


class CorrelatedNormalActionNoise(NormalActionNoise):
    """N(mu, sigma^2) at every step, each dimension an AR(1) process in time.

    eps_t = mu + sigma * z_t with z_t = rho z_{t-1} + sqrt(1 - rho^2) xi_t, xi_t ~ N(0, 1), and z
    drawn from its stationary N(0, 1) at the first step after a reset: every step's noise has
    the standard deviation ``sigma`` (so a decay of ``_sigma``, as ``final_action_noise`` does,
    applies at once), and successive steps correlate as rho^k. With rho = exp(-dt / T) the
    correlation time is T: at 200 Hz, rho = 0.975 is 0.2 s. White noise (rho = 0) at 200 Hz
    hardly moves a slow mode: its effect on the yaw rate over 1 s is 2 % of what sigma held for
    that second does (sqrt(dt) against 1), so a turn in the replay is the policy's own turn. A
    dimension with rho = 0 draws exactly what :class:`NormalActionNoise` draws from the same seed.

    :param mean: mu per dimension. :param sigma: the standard deviation per dimension.
    :param correlation: rho per dimension (or one for all), each in [0, 1).
    :param dtype: type of the noise returned.
    """

    def __init__(self, mean: np.ndarray, sigma: np.ndarray, correlation: float | np.ndarray, dtype: DTypeLike = np.float32) -> None:
        super().__init__(mean, sigma, dtype)
        self.correlation = correlation_array(correlation, np.shape(mean))
        self._z: np.ndarray | None = None

    def __call__(self) -> np.ndarray:
        xi = np.random.standard_normal(np.shape(self._mu))  # one draw per step, as NormalActionNoise
        rho = self.correlation
        self._z = xi if self._z is None else rho * self._z + np.sqrt(1.0 - rho**2) * xi
        return (self._mu + self._sigma * self._z).astype(self._dtype)

    def reset(self) -> None:
        """Forget the memory: the next step draws z from the stationary N(0, 1) (an episode's start)."""
        self._z = None

    def __repr__(self) -> str:
        return f"CorrelatedNormalActionNoise(mu={self._mu}, sigma={self._sigma}, correlation={self.correlation})"


def correlation_array(correlation: float | np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """rho broadcast to ``shape``; refuses values outside [0, 1) by name."""
    rho = np.asarray(correlation, dtype=np.float64)
    if not (np.all(np.isfinite(rho)) and np.all((rho >= 0.0) & (rho < 1.0))):
        raise ValueError(f"noise correlation must lie in [0, 1) (the AR(1) coefficient per step), got {correlation!r}")
    try:
        return np.broadcast_to(rho, shape).copy()
    except ValueError:
        raise ValueError(f"noise correlation {correlation!r} does not fit the action shape {shape}") from None


def correlate(noise: NormalActionNoise, correlation: np.ndarray) -> NormalActionNoise:
    """``noise`` as a :class:`CorrelatedNormalActionNoise` with the same mu and sigma (its memory
    and rho replaced where it is one already); all-zero ``correlation`` leaves a plain one as is."""
    if isinstance(noise, CorrelatedNormalActionNoise):
        noise.correlation = correlation_array(correlation, np.shape(noise._mu))
        return noise
    if not np.any(correlation):
        return noise
    return CorrelatedNormalActionNoise(noise._mu, noise._sigma, correlation, dtype=noise._dtype)
