"""Exploration noise shaped per action dimension: Gaussian, scaled, with an AR(1) memory in time."""

from __future__ import annotations

import numpy as np
from numpy.typing import DTypeLike
from stable_baselines3.common.noise import NormalActionNoise


class CorrelatedNormalActionNoise(NormalActionNoise):
    """N(mu, (scale sigma)^2) at every step, each dimension an AR(1) process in time.

    eps_t = mu + scale * sigma * z_t with z_t = rho z_{t-1} + sqrt(1 - rho^2) xi_t, xi_t ~ N(0, 1), and z
    drawn from its stationary N(0, 1) at the first step after a reset: every step's noise has
    the standard deviation ``scale * sigma`` (so a decay of ``_sigma``, as ``final_action_noise`` does,
    applies at once), and successive steps correlate as rho^k. With rho = exp(-dt / T) the
    correlation time is T: at 200 Hz, rho = 0.975 is 0.2 s. White noise (rho = 0) at 200 Hz
    hardly moves a slow mode: its effect on the yaw rate over 1 s is 2 % of what sigma held for
    that second does (sqrt(dt) against 1), so a turn in the replay is the policy's own turn. A
    dimension with rho = 0 draws exactly what :class:`NormalActionNoise` draws from the same seed.

    :param mean: mu per dimension. :param sigma: the standard deviation per dimension.
    :param correlation: rho per dimension (or one for all), each in [0, 1).
    :param scale: a factor on sigma per dimension (or one for all), >= 0, that the schedule
        writing ``_sigma`` leaves alone: one agent explores less than another by it.
    :param dtype: type of the noise returned.
    """

    scale: np.ndarray | float = 1.0  # noises pickled before the factor existed

    def __init__(self, mean: np.ndarray, sigma: np.ndarray, correlation: float | np.ndarray, scale: float | np.ndarray = 1.0,
                 dtype: DTypeLike = np.float32) -> None:
        super().__init__(mean, sigma, dtype)
        self.correlation = correlation_array(correlation, np.shape(mean))
        self.scale = scale_array(scale, np.shape(mean))
        self._z: np.ndarray | None = None

    def __call__(self) -> np.ndarray:
        xi = np.random.standard_normal(np.shape(self._mu))  # one draw per step, as NormalActionNoise
        rho = self.correlation
        self._z = xi if self._z is None else rho * self._z + np.sqrt(1.0 - rho**2) * xi
        return (self._mu + self.scale * self._sigma * self._z).astype(self._dtype)  # scale 1 is exact: white noise's bits

    def reset(self) -> None:
        """Forget the memory: the next step draws z from the stationary N(0, 1) (an episode's start)."""
        self._z = None

    def __repr__(self) -> str:
        return f"CorrelatedNormalActionNoise(mu={self._mu}, sigma={self._sigma}, correlation={self.correlation}, scale={self.scale})"


def _per_dimension(value: float | np.ndarray, shape: tuple[int, ...], ok, what: str) -> np.ndarray:
    """``value`` broadcast to ``shape``; refuses non-finite values, those ``ok`` rejects and a wrong shape by ``what``."""
    array = np.asarray(value, dtype=np.float64)
    if not (np.all(np.isfinite(array)) and np.all(ok(array))):
        raise ValueError(f"{what}, got {value!r}")
    try:
        return np.broadcast_to(array, shape).copy()
    except ValueError:
        raise ValueError(f"{what}: {value!r} does not fit the action shape {shape}") from None


def correlation_array(correlation: float | np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """rho broadcast to ``shape``; refuses values outside [0, 1) by name."""
    return _per_dimension(correlation, shape, lambda r: (r >= 0.0) & (r < 1.0), "noise correlation must lie in [0, 1) (the AR(1) coefficient per step)")


def scale_array(scale: float | np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """The factor on sigma broadcast to ``shape``; refuses negative or non-finite values by name."""
    return _per_dimension(scale, shape, lambda k: k >= 0.0, "noise scale must be a finite number >= 0")


def shape_noise(noise: NormalActionNoise, correlation: np.ndarray, scale: np.ndarray) -> NormalActionNoise:
    """``noise`` as a :class:`CorrelatedNormalActionNoise` with the same mu and sigma (its rho and
    scale replaced where it is one already, its memory kept); with rho 0 and scale 1 everywhere a
    plain one is left as it is."""
    if isinstance(noise, CorrelatedNormalActionNoise):
        noise.correlation = correlation_array(correlation, np.shape(noise._mu))
        noise.scale = scale_array(scale, np.shape(noise._mu))
        return noise
    if not np.any(correlation) and np.all(scale == 1.0):
        return noise
    return CorrelatedNormalActionNoise(noise._mu, noise._sigma, correlation, scale, dtype=noise._dtype)
