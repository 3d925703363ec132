"""The SARL and joint-action MARL tasks: action mapping, observation layout and reward."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from sb3_quadmarl.dynamics.mixer import allocate_thrusts
from sb3_quadmarl.dynamics.params import QuadrotorParams
from sb3_quadmarl.envs.config import QuadrotorEnvConfig
from sb3_quadmarl.envs.observation_builder import BOUNDED_FIELDS, ObservationLayout, agent_layouts
from sb3_quadmarl.envs.rewards import RewardWeights, sarl_reward, translation_reward, yaw_reward
from sb3_quadmarl.envs.symmetry import PSEUDOSCALAR, PSEUDOVECTOR, SCALAR, Symmetry, mirror_symmetries

TAU_MAX = 1.0  # MARL action scale of each component of tau [N m]: tau = TAU_MAX a_tau


def yaw_moment_scale(nominal: QuadrotorParams) -> float:
    """M3_max, the MARL action scale of M3 [N m] (M3 = M3_max a_M3): the ``nominal`` vehicle's yaw
    moment capacity at hover, 4 c_tf (m g / 4 - T_min)."""
    return 4.0 * nominal.c_tf * (nominal.hover_thrust - nominal.T_min)


@dataclass(frozen=True)
class AgentSpec:
    """One agent of the joint-action env: the part of the observation it sees and of the action it owns.

    :param name: agent name (``"translation"``, ``"yaw"``; ``"sarl"`` for the single agent).
    :param obs_slice: its observation o_i inside the joint observation.
    :param action_slice: its action a_i inside the joint action.
    :param nominal_action: the paper's nominal action a_bar for L_M, in the [-1, 1] action scale.
    """

    name: str
    obs_slice: slice
    action_slice: slice
    nominal_action: np.ndarray

    @property
    def obs_dim(self) -> int:
        return self.obs_slice.stop - self.obs_slice.start

    @property
    def action_dim(self) -> int:
        return self.action_slice.stop - self.action_slice.start


def _thrust_to_action(T: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return 2.0 * (np.asarray(T, dtype=float) - lo) / (hi - lo) - 1.0


def _action_to_thrust(a: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return lo + 0.5 * (np.asarray(a, dtype=float) + 1.0) * (hi - lo)


@njit(cache=True)
def decoupled_moments(f, tau, M3, R, W, J3):
    """(f, tau, M3) -> (f, M1, M2, M3), M1 = b1.tau + J3 W2 W3, M2 = b2.tau - J3 W3 W1 (paper sec. MARL).

    f, M3 (N,); tau (N, 3) and R (N, 3, 3) in one common frame; W (N, 3) body rates.
    """
    wrench = np.empty((f.shape[0], 4))
    for k in range(f.shape[0]):
        wrench[k, 0] = f[k]
        wrench[k, 1] = R[k, 0, 0] * tau[k, 0] + R[k, 1, 0] * tau[k, 1] + R[k, 2, 0] * tau[k, 2] + J3 * W[k, 1] * W[k, 2]
        wrench[k, 2] = R[k, 0, 1] * tau[k, 0] + R[k, 1, 1] * tau[k, 1] + R[k, 2, 1] * tau[k, 2] - J3 * W[k, 2] * W[k, 0]
        wrench[k, 3] = M3[k]
    return wrench


class QuadrotorTask:
    """Base of the two tasks; subclasses set ``layouts``, ``action_dim``, ``agents`` and ``reward_weights`` and define
    ``commanded_thrusts(actions, err, W)`` (motor commands (N, 4) [N]), ``action_to_physical`` and ``physical_to_action``."""

    name: str
    layouts: tuple[ObservationLayout, ...]
    action_dim: int
    action_components: tuple[tuple[str, str, str], ...]
    agents: tuple[AgentSpec, ...]
    reward_weights: tuple[RewardWeights, ...]  # one per agent; the scalar reward is their mean
    symmetries: tuple[Symmetry, ...] = ()  # the mirrors the task maps onto itself

    def __init__(self, cfg: QuadrotorEnvConfig) -> None:
        self.cfg = cfg
        self._T_lo, self._T_hi = cfg.nominal.T_min, cfg.nominal.T_max

    @property
    def field_names(self) -> tuple[str, ...]:
        """Normalized fields the observation, the reward and the crash test read."""
        names = {name for layout in self.layouts for name, _ in layout.fields} | set(BOUNDED_FIELDS)
        for w in self.reward_weights:
            names |= set(w.quadratic) | set(w.linear)
        return tuple(sorted(names))

    @property
    def obs_dim(self) -> int:
        return sum(layout.size for layout in self.layouts)

    @property
    def observation_columns(self) -> dict[str, list[int]]:
        """Each named field's columns in the joint observation (all of them for a shared field)."""
        out: dict[str, list[int]] = {}
        start = 0
        for layout in self.layouts:
            for name, sl in layout.slices().items():
                out.setdefault(name, []).extend(range(start + sl.start, start + sl.stop))
            start += layout.size
        return out

    @property
    def nominal_action(self) -> np.ndarray:
        """The joint nominal action (concatenation of the agents' a_bar)."""
        return np.concatenate([agent.nominal_action for agent in self.agents])

    def _allocate(self, wrench: np.ndarray) -> np.ndarray:
        p = self.cfg.nominal
        return allocate_thrusts(wrench, p.d, p.c_tf, p.T_min, p.T_max)


class SARLTask(QuadrotorTask):
    """One agent, action = 4 motor thrusts, a_i in [-1, 1] -> T_i in [T_min, T_max] (affine)."""

    name = "sarl"
    action_dim = 4
    action_components = tuple((f"T{i}", "N", f"thrust of motor {i}") for i in range(1, 5))

    def __init__(self, cfg: QuadrotorEnvConfig) -> None:
        super().__init__(cfg)
        (name, layout), = agent_layouts(self.name).items()
        self.layouts = (layout,)
        self.reward_weights = (sarl_reward(cfg),)
        hover = _thrust_to_action(np.full(4, cfg.nominal.hover_thrust), self._T_lo, self._T_hi)
        self.agents = (AgentSpec(name, slice(0, layout.size), slice(0, 4), hover),)

    def action_to_physical(self, action):
        """Motor thrusts T1..T4 [N]."""
        return _action_to_thrust(action, self._T_lo, self._T_hi)

    def commanded_thrusts(self, actions, err, W):
        return self.action_to_physical(actions)

    def physical_to_action(self, physical):
        return _thrust_to_action(physical, self._T_lo, self._T_hi)


class MARLTask(QuadrotorTask):
    """Joint action (a1 = (f, tau), a2 = M3) of the translation and yaw agents (decoupled yaw).

    a_f in [-1, 1] -> f in [4 T_min, 4 T_max] (affine), tau = TAU_MAX a_tau (goal frame),
    M3 = M3_max a_M3; then :func:`decoupled_moments` and the mixer with the per-motor limits.
    """

    name = "marl"
    action_dim = 5
    action_components = (
        ("f", "N", "total thrust along -b3"),
        ("tau_1", "N m", "attitude moment tau, goal-frame axis 1"),
        ("tau_2", "N m", "attitude moment tau, goal-frame axis 2"),
        ("tau_3", "N m", "attitude moment tau, goal-frame axis 3"),
        ("M3", "N m", "yaw moment about b3"),
    )

    def __init__(self, cfg: QuadrotorEnvConfig) -> None:
        super().__init__(cfg)
        (translation, o1), (yaw, o2) = agent_layouts(self.name).items()
        self.layouts = (o1, o2)
        self.reward_weights = (translation_reward(cfg), yaw_reward())
        a_f = _thrust_to_action(cfg.nominal.hover_thrust, self._T_lo, self._T_hi)
        self.agents = (
            AgentSpec(translation, slice(0, o1.size), slice(0, 4), np.array([a_f, 0.0, 0.0, 0.0])),
            AgentSpec(yaw, slice(o1.size, o1.size + o2.size), slice(4, 5), np.zeros(1)),
        )
        self._scale = np.array([1.0, TAU_MAX, TAU_MAX, TAU_MAX, yaw_moment_scale(cfg.nominal)])
        action_kinds = ([(SCALAR, 1), (PSEUDOVECTOR, 3)], [(PSEUDOSCALAR, 1)])  # (f, tau), M3
        self.symmetries = mirror_symmetries([(a.name, o, k) for a, o, k in zip(self.agents, self.layouts, action_kinds)])

    def commanded_thrusts(self, actions, err, W):
        phys = self.action_to_physical(actions)
        J3 = self.cfg.nominal.J[2, 2]  # the controller side does not know the randomized vehicle
        return self._allocate(decoupled_moments(phys[:, 0], phys[:, 1:4], phys[:, 4], err.R_rel, W, J3))

    def action_to_physical(self, action):
        """(f [N], tau [N m] (goal frame), M3 [N m])."""
        action = np.asarray(action, dtype=float)
        out = action * self._scale
        out[..., 0] = 4.0 * _action_to_thrust(action[..., 0], self._T_lo, self._T_hi)
        return out

    def physical_to_action(self, physical):
        physical = np.asarray(physical, dtype=float)
        out = physical / self._scale
        out[..., 0] = _thrust_to_action(physical[..., 0] / 4.0, self._T_lo, self._T_hi)
        return out


TASKS: dict[str, type[QuadrotorTask]] = {"sarl": SARLTask, "marl": MARLTask}
