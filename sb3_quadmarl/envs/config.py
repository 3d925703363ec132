"""The env options, each with its meaning and unit; the valid range of each is in
:data:`sb3_quadmarl.validation.RANGES`, checked when a configuration is built. The paper's fixed
numbers are constants next to the code they define (see :class:`QuadrotorEnvConfig`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from sb3_quadmarl import validation
from sb3_quadmarl.dynamics.params import QuadrotorParams
from sb3_quadmarl.envs.observation_builder import V_LIM, W_LIM, X_LIM, ObservationConfig


@dataclass(frozen=True)
class InitialStateDistribution:
    """Training starts, each quantity uniform and independent per axis around the goal; the
    integrals start at zero (the paper).

    :param hover_probability: chance that a start is at the goal position and level.
    :param position: half-width of the position cube around x_d [m].
    :param velocity: half-width of the initial velocity per axis [m/s].
    :param tilt_deg: half-width of the initial roll and pitch [deg].
    :param body_rate: half-width of the initial body rate per axis [rad/s].
    :param yaw_error_deg: half-width of the initial heading error against b1d [deg]; 180 is a
        uniform heading, so large commanded yaw errors are trained (the released code never
        trains them).
    """

    hover_probability: float = 0.1
    position: float = 0.5
    velocity: float = 1.0
    tilt_deg: float = 50.0
    body_rate: float = math.pi / 2
    yaw_error_deg: float = 180.0

    def __post_init__(self) -> None:
        validation.check_fields("init", self)  # the ranges: sb3_quadmarl/validation.py, section "init"


@dataclass(frozen=True)
class QuadrotorEnvConfig:
    """Configuration shared by ``QuadrotorSARL-v0`` and ``QuadrotorMARL-v0``.

    Every field can be passed as a ``gym.make`` keyword. The paper's fixed numbers are not
    options: the reward weights and the crash penalty (:mod:`sb3_quadmarl.envs.rewards`), the
    flight bounds and observation scales (``X_LIM``, ``V_LIM``, ``W_LIM``, ``I_LIM`` in
    :mod:`sb3_quadmarl.envs.observation_builder`) and the MARL action scales
    (:mod:`sb3_quadmarl.envs.tasks`).

    :param alpha: leak of the integrals e_Ix and e_Ib1, e_I_dot = -alpha e_I + e (paper eq. SS) [1/s].
    :param k_x_abs: weight of the L1 norm of the normalized e_x in the SARL and translation
        rewards, beyond the paper: unlike ||e_x||^2, its gradient does not vanish at the goal.
    :param domain_randomization: draw m, d, J, c_tf, c_tw within ``±randomization_spread`` at
        every reset (training); switch off for evaluation.
    :param randomization_spread: relative half-width of domain randomization.
    :param nominal: parameters the controller side assumes: action scaling, mixer and the
        decoupled-moment conversion use them; the randomized vehicle is only in the physics.
    :param init: distribution of training starts.
    :param physics: physics backend name (``"ode"``).
    :param physics_kwargs: keyword arguments of that backend.
    :param dt: control period [s] (200 Hz).
    """

    alpha: float = ObservationConfig.alpha  # the standalone builder's default: one source for both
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
        # the ranges: sb3_quadmarl/validation.py, section "env"; init and nominal check their own
        validation.check_fields("env", self)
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
    """A training env's options as an env that evaluates or analyses its policy takes them (the
    protocol, the zoo's eval env, the benchmarks): the same rewards and observation, on the
    nominal vehicle (no domain randomization), without ``max_episode_steps`` (gym.make's time
    limit, whose ``TimeLimit`` sits inside the zoo's Monitor, which then counts those episodes).
    Such an env keeps its own episode length and a fixed goal.
    """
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
    if value is None:
        return np.array(default, dtype=float)
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr
