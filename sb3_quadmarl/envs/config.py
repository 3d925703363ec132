"""Every number that defines the envs, in one place, with its meaning and unit; the valid range
of each is in :data:`sb3_quadmarl.validation.RANGES`, checked when a configuration is built."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from sb3_quadmarl import validation
from sb3_quadmarl.dynamics.params import QuadrotorParams
from sb3_quadmarl.envs.observation_builder import ObservationConfig


@dataclass(frozen=True)
class InitialStateDistribution:
    """Training starts, each quantity uniform and independent per axis around the goal.

    :param hover_probability: chance that a start is at the goal position and level.
    :param position: half-width of the position cube around x_d [m].
    :param velocity: half-width of the initial velocity per axis [m/s].
    :param tilt_deg: half-width of the initial roll and pitch [deg].
    :param body_rate: half-width of the initial body rate per axis [rad/s].
    :param yaw_error_deg: half-width of the initial heading error against b1d [deg]; 180 is a
        uniform heading, so large commanded yaw errors are trained (the released code never
        trains them).
    :param integral_position: half-width of the initial position integral e_Ix per goal-frame
        axis [m s]. The paper starts every episode at zero, so a policy never trains on the
        wound-up integral that a long hover off the goal builds (docs/results.md).
    :param integral_heading: half-width of the initial heading integral e_Ib1 [rad s].
    """

    hover_probability: float = 0.1
    position: float = 0.5
    velocity: float = 1.0
    tilt_deg: float = 50.0
    body_rate: float = math.pi / 2
    yaw_error_deg: float = 180.0
    integral_position: float = 0.0
    integral_heading: float = 0.0

    def __post_init__(self) -> None:
        validation.check_fields("init", self)  # the ranges: sb3_quadmarl/validation.py, section "init"


@dataclass(frozen=True)
class QuadrotorEnvConfig:
    """Configuration shared by ``QuadrotorSARL-v0`` and ``QuadrotorMARL-v0``.

    Every field can be passed as a ``gym.make`` keyword.

    Flight bounds double as observation scales, so each observed error lies in [-1, 1] until
    the vehicle leaves the bounds (a crash):

    :param x_lim: position-error bound and scale [m].
    :param v_lim: velocity-error bound and scale [m/s].
    :param W_lim: body-rate bound and scale [rad/s]; 2 pi leaves room for a fast 150 deg yaw.
    :param I_lim: scale of the integral observations, which are clipped to [-1, 1] [m s, rad s].
    :param alpha: leak of the integral errors, e_I_dot = -alpha e_I + e (paper eq. SS).
    :param alpha_b1: the heading integral's own leak [1/s], beyond the paper (``None``, the
        default: ``alpha``). The paper's 0.01 /s keeps a start's turn in e_Ib1 for the whole
        flight, where a policy that uses it as integral control holds the heading off until it
        unwinds; the position integral keeps ``alpha``, which it needs for the hover thrust.
    :param k_x: weight of ||e_x||^2. The other ``k_*`` weight ||e_Ix||^2, ||e_v||^2, |e_b1|,
        |e_Ib1|, |e_b3|, ||e_W||^2 (SARL), e_W3^2 (yaw agent) and ||e_w12||^2 (translation
        agent), all on the normalized errors (angles divided by pi).
    :param k_x_abs: weight of the L1 norm of the normalized e_x in the SARL and translation
        rewards, beyond the paper: unlike ||e_x||^2, its gradient does not vanish at the goal.
    :param crash_penalty: reward of the step that leaves the flight bounds (the episode ends).
    :param tau_max: MARL action scale of each component of tau [N m].
    :param M3_max: MARL action scale of M3 [N m]; ``None`` takes the nominal vehicle's yaw
        moment capacity at hover, 4 c_tf (m g / 4 - T_min).
    :param heading_error_obs: append (e_b1, e_Ib1) to the SARL observation and to o2, as the
        released code does. On by default: the yaw integral cannot be recovered from the
        paper's observation, and steady heading errors are what it removes.
    :param domain_randomization: draw m, d, J, c_tf, c_tw within ``±randomization_spread`` at
        every reset (training); switch off for evaluation.
    :param randomization_spread: relative half-width of domain randomization.
    :param nominal: parameters the controller side assumes: action scaling, mixer and the
        decoupled-moment conversion use them; the randomized vehicle is only in the physics.
    :param init: distribution of training starts.
    :param heading_step_rate: mean rate of commanded-heading steps during an episode [1/s],
        beyond the paper (0: none, as in the paper). At each step the heading error is drawn
        anew as a start's (uniform in ``init.yaw_error_deg`` about the vehicle's heading); the
        position goal and the integrals are kept. More turns per episode without shorter
        episodes; a training option only (:func:`evaluation_env_kwargs`).
    :param motor_time_constant: first-order lag of each motor's thrust behind its (clipped)
        command [s], beyond the paper (0: the paper's instant motors). The physics gets each
        control period's mean thrust of the lag, exact for a command held over the period, and
        the motors start at the vehicle's hover thrust. Real motors lag by tens of ms (PyBullet's
        realistic preset: 30 ms); training against it is a training option only
        (:func:`evaluation_env_kwargs`): the protocol's training env keeps the paper's motors.
    :param physics: physics backend name (``"ode"``).
    :param physics_kwargs: keyword arguments of that backend.
    :param dt: control period [s] (200 Hz).
    :param training_dt: the control period of training episodes [s], beyond the paper (``None``:
        ``dt``); an env given it steps at it, and a training option only
        (:func:`evaluation_env_kwargs`): the protocol and every evaluation env fly at ``dt``. A
        policy maps the state to an action at any rate, and the observation's integrals and the
        rewards are in seconds, so a policy trained at 100 Hz flies at 200 Hz as it is. At 200 Hz one
        step's action moves the yaw return by about 0.02 (docs/results.md, "twenty-third sitting"),
        under what the yaw critic resolves; a longer period lengthens each action's effect and the
        horizon of gamma in seconds (measured: the recipe trained at 100 Hz turned slower, same
        section). ``max_episode_steps`` counts steps: give it as well to keep 10 s episodes (1000
        at 100 Hz).
    """

    # the observation's scales and integrals: the standalone builder's defaults, one source for both
    x_lim: float = ObservationConfig.x_lim
    v_lim: float = ObservationConfig.v_lim
    W_lim: float = ObservationConfig.W_lim
    I_lim: float = ObservationConfig.I_lim
    alpha: float = ObservationConfig.alpha
    alpha_b1: float | None = ObservationConfig.alpha_b1
    k_x: float = 7.0
    k_x_abs: float = 0.0
    k_Ix: float = 0.04
    k_v: float = 0.25
    k_b1: float = 2.0
    k_Ib1: float = 0.06
    k_b3: float = 3.5
    k_W: float = 0.25
    k_W3: float = 0.25
    k_w12: float = 0.25
    crash_penalty: float = 1.0
    tau_max: float = 1.0
    M3_max: float | None = None
    heading_error_obs: bool = True
    domain_randomization: bool = True
    randomization_spread: float = 0.05
    nominal: QuadrotorParams = field(default_factory=QuadrotorParams)
    init: InitialStateDistribution = field(default_factory=InitialStateDistribution)
    heading_step_rate: float = 0.0
    motor_time_constant: float = 0.0
    physics: str = "ode"
    physics_kwargs: dict = field(default_factory=dict)
    dt: float = 0.005
    training_dt: float | None = None

    def __post_init__(self) -> None:
        if isinstance(self.init, dict):
            object.__setattr__(self, "init", _build(InitialStateDistribution, self.init, "init"))
        if isinstance(self.nominal, dict):
            object.__setattr__(self, "nominal", QuadrotorParams(**self.nominal))
        # the ranges: sb3_quadmarl/validation.py, section "env"; init and nominal check their own
        validation.check_fields("env", self)
        if self.training_dt is not None:  # after the check, so an error names the option given
            object.__setattr__(self, "dt", self.training_dt)
        if not isinstance(self.init, InitialStateDistribution):
            raise ValueError(f"env option init must be a dict of init options or an InitialStateDistribution, got {self.init!r}")
        if not isinstance(self.nominal, QuadrotorParams):
            raise ValueError(f"env option nominal must be a QuadrotorParams or a dict of its fields, got {self.nominal!r}")
        validation.check_below("init", self.init, self)  # training starts inside the flight bounds
        if self.motor_time_constant > 0 and self.physics != "ode":  # it would stack on the backend's own lag
            raise ValueError(f"env option motor_time_constant lags the ODE env's motors; the {self.physics!r} backend models "
                             f"its own motors (physics_kwargs), got motor_time_constant={self.motor_time_constant!r} with it")

    @property
    def yaw_moment_scale(self) -> float:
        """M3 per unit of the yaw action [N m]."""
        if self.M3_max is not None:
            return self.M3_max
        p = self.nominal
        return 4.0 * p.c_tf * (p.hover_thrust - p.T_min)

    @classmethod
    def from_kwargs(cls, **kwargs) -> "QuadrotorEnvConfig":
        """Build from ``gym.make`` keywords, naming any unknown one."""
        return _build(cls, kwargs, "env")


TIME_LIMIT = "max_episode_steps"  # gym.make's own keyword, not a QuadrotorEnvConfig field
TRAINING_ONLY = (TIME_LIMIT, "heading_step_rate", "motor_time_constant", "training_dt")


def evaluation_env_kwargs(env_kwargs: dict | None) -> dict:
    """A training env's options as an env that evaluates or analyses its policy takes them (the
    protocol, the zoo's eval env, the benchmarks): the same rewards and scales, on the nominal
    vehicle (no domain randomization), less the options that shape training episodes only,
    ``TRAINING_ONLY``: ``max_episode_steps`` (gym.make's time limit, whose ``TimeLimit`` sits inside
    the zoo's Monitor, which then counts those episodes), ``heading_step_rate``,
    ``motor_time_constant`` and ``training_dt``. Such an env
    keeps its own episode length and a fixed goal.
    """
    kept = {k: v for k, v in (env_kwargs or {}).items() if k not in TRAINING_ONLY}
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
