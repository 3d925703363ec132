"""The env options with their meanings and units; their ranges are :data:`sb3_quadmarl.validation.RANGES`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from sb3_quadmarl import validation
from sb3_quadmarl.dynamics.params import QuadrotorParams
from sb3_quadmarl.envs.observation_builder import V_LIM, W_LIM, X_LIM, ObservationConfig, _vector


@dataclass(frozen=True)
class InitialStateDistribution:
    """Training starts around the goal, each quantity uniform and independent per axis.

    :param hover_probability: chance that a start is at the goal position and level.
    :param position: half-width of the position cube around x_d [m].
    :param velocity: half-width of the initial velocity per axis [m/s].
    :param tilt_deg: half-width of the initial roll and pitch [deg].
    :param body_rate: half-width of the initial body rate per axis [rad/s].
    :param yaw_error_deg: half-width of the initial heading error against b1d [deg]; 180 is a uniform heading.
    """

    hover_probability: float = 0.1
    position: float = 0.5
    velocity: float = 1.0
    tilt_deg: float = 50.0
    body_rate: float = math.pi / 2
    yaw_error_deg: float = 180.0

    def __post_init__(self) -> None:
        validation.check_fields("init", self)


@dataclass(frozen=True)
class QuadrotorEnvConfig:
    """The options of ``QuadrotorSARL-v0`` and ``QuadrotorMARL-v0``, each a ``gym.make`` keyword.

    :param alpha: leak of the integrals e_Ix and e_Ib1, e_I_dot = -alpha e_I + e (paper eq. SS) [1/s].
    :param k_x_abs: weight of the L1 norm of the normalized e_x in the SARL and translation rewards
        (beyond the paper: its gradient does not vanish at the goal).
    :param domain_randomization: draw m, d, J, c_tf, c_tw within ``±randomization_spread`` at every reset.
    :param randomization_spread: relative half-width of domain randomization.
    :param nominal: the parameters the controller side (action scaling, mixer, decoupled moments) assumes.
    :param init: distribution of training starts.
    :param physics: physics backend name (``"ode"``).
    :param physics_kwargs: keyword arguments of that backend.
    :param dt: control period [s] (200 Hz).
    """

    alpha: float = ObservationConfig.alpha
    k_x_abs: float = 0.0
    domain_randomization: bool = True
    randomization_spread: float = 0.05
    nominal: QuadrotorParams = field(default_factory=QuadrotorParams)
    init: InitialStateDistribution = field(default_factory=InitialStateDistribution)
    physics: str = "ode"
    physics_kwargs: dict = field(default_factory=dict)
    dt: float = 0.005

    def __post_init__(self) -> None:
        if isinstance(self.init, dict):
            object.__setattr__(self, "init", _build(InitialStateDistribution, self.init, "init"))
        if isinstance(self.nominal, dict):
            object.__setattr__(self, "nominal", QuadrotorParams(**self.nominal))
        validation.check_fields("env", self)  # init and nominal check their own
        if not isinstance(self.init, InitialStateDistribution):
            raise ValueError(f"env option init must be a dict of init options or an InitialStateDistribution, got {self.init!r}")
        if not isinstance(self.nominal, QuadrotorParams):
            raise ValueError(f"env option nominal must be a QuadrotorParams or a dict of its fields, got {self.nominal!r}")
        validation.check_below("init", self.init, FLIGHT_BOUNDS)  # training starts inside the flight bounds

    @classmethod
    def from_kwargs(cls, **kwargs) -> "QuadrotorEnvConfig":
        """Build from ``gym.make`` keywords, naming any unknown one."""
        return _build(cls, kwargs, "env")


FLIGHT_BOUNDS = {"x_lim": X_LIM, "v_lim": V_LIM, "W_lim": W_LIM}  # by name, as the init options' checks name them
TIME_LIMIT = "max_episode_steps"  # gym.make's own keyword, not a QuadrotorEnvConfig field


def evaluation_env_kwargs(env_kwargs: dict | None) -> dict:
    """A training env's options for an env that evaluates its policy: no domain randomization, and
    no ``max_episode_steps`` (an evaluation keeps its own episode length)."""
    kept = {k: v for k, v in (env_kwargs or {}).items() if k != TIME_LIMIT}
    return {**kept, "domain_randomization": False}


def _build(cls, kwargs: dict, what: str):
    valid = {f.name for f in fields(cls)}
    unknown = sorted(set(kwargs) - valid)
    if unknown:  # TypeError, as for any unexpected keyword argument
        raise TypeError(f"unknown {what} option(s) {unknown}; valid options: {sorted(valid)}")
    return cls(**kwargs)


def as_vector(value, name: str, default) -> np.ndarray:
    """A finite float 3-vector from user input, or ``default`` when ``value`` is None."""
    return np.array(default, dtype=float) if value is None else _vector(value, name)
