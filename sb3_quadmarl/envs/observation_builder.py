"""The observation pipeline: measured state, goal and integrals to o1/o2 or the SARL observation.

numpy only: the export copies this file next to the actors, and the envs run the same code.
Paper frame (e3 down), SI units; errors in the goal frame G (the rotation about e3 taking e1 to b1d).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

TASKS = ("sarl", "marl")

# The paper's flight bounds, which are also the observation scales (leaving [-1, 1] is a crash).
X_LIM = 1.0  # position-error bound and scale [m]
V_LIM = 2.0  # velocity-error bound and scale [m/s]
W_LIM = 2.0 * math.pi  # body-rate bound and scale [rad/s]; 2 pi leaves room for a fast 150 deg yaw
I_LIM = 10.0  # scale of the integrals [m s, rad s]; the normalized integrals are clipped to [-1, 1]


@dataclass(frozen=True)
class ObservationLayout:
    """Ordered named fields of a flat observation.

    :param fields: (field name, size) pairs in observation order.
    """

    fields: tuple[tuple[str, int], ...]

    @property
    def size(self) -> int:
        return sum(n for _, n in self.fields)

    def slices(self) -> dict[str, slice]:
        """Each field's slice inside the flat observation."""
        starts = list(itertools.accumulate((n for _, n in self.fields), initial=0))
        return {name: slice(start, start + n) for (name, n), start in zip(self.fields, starts)}

    def decode(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """The fields of ``obs`` (..., size) by name."""
        return {name: np.asarray(obs)[..., sl] for name, sl in self.slices().items()}


def agent_layouts(task: str) -> dict[str, ObservationLayout]:
    """Each agent's layout by name, in joint-observation order, for ``task`` ``"sarl"`` or ``"marl"``.

    SARL: o = (e_x, e_Ix, e_v, R, e_W); MARL (DTDE structure): o1 = (e_x, e_Ix, e_v, b3, e_w12) in R^15 and
    o2 = (b1, e_W3) in R^4 (paper); o and o2 end with (e_b1, e_Ib1), as the released code.
    """
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; available: {list(TASKS)}")
    if task == "sarl":
        return {"sarl": ObservationLayout((("e_x", 3), ("e_Ix", 3), ("e_v", 3), ("R", 9), ("e_W", 3), ("e_b1", 1), ("e_Ib1", 1)))}
    return {"translation": ObservationLayout((("e_x", 3), ("e_Ix", 3), ("e_v", 3), ("b3", 3), ("e_w12", 3))),
            "yaw": ObservationLayout((("b1", 3), ("e_W3", 1), ("e_b1", 1), ("e_Ib1", 1)))}


def horizontal_heading(b1d: np.ndarray) -> np.ndarray:
    """The desired heading ``b1d`` (a finite 3-vector not along e3) projected onto the horizontal plane, normalized."""
    b1 = np.asarray(b1d, dtype=float)
    h = np.array([b1[0], b1[1], 0.0])
    if (norm := np.linalg.norm(h)) < 1e-6 * max(np.linalg.norm(b1), 1e-300):
        raise ValueError(f"goal b1 must not be parallel to e3 (it sets the heading), got {b1}")
    return h / norm


def heading_frame(b1: np.ndarray) -> np.ndarray:
    """R_G: the rotation about e3 taking e1 to the horizontal unit heading ``b1``."""
    angle = np.arctan2(b1[1], b1[0])
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def goal_frame(b1d: np.ndarray) -> np.ndarray:
    """R_G of a desired heading ``b1d`` (any finite 3-vector not along e3)."""
    return heading_frame(horizontal_heading(b1d))


def carry_integral(I_x: np.ndarray, old_frame: np.ndarray, new_frame: np.ndarray) -> np.ndarray:
    """A goal-frame position integral (3,) [m s] re-expressed from ``old_frame`` in ``new_frame``."""
    return (new_frame.T @ old_frame) @ I_x


class ErrorState:
    """Error arrays of ``n`` vehicles in the goal frame (FIELD_TABLE), and the integrals I_x, I_b1.

    :param n: number of vehicles.
    """

    def __init__(self, n: int) -> None:
        self.e_x, self.e_v, self.e_W, self.e_w12, self.I_x = (np.zeros((n, 3)) for _ in range(5))
        self.e_b1, self.e_b3, self.I_b1 = np.zeros(n), np.zeros(n), np.zeros(n)
        self.R_rel = np.tile(np.eye(3), (n, 1, 1))


def compute_errors(x, v, R, W, x_d, v_d, W_d, R_goal, e_x, e_v, e_W, R_rel, e_w12, e_b1, e_b3):
    """Fill the (N, ...) error arrays (:class:`ErrorState`) from the state and goal frames R_goal, in place.

    Scalar loops, so that ``envs/errors.py`` compiles this very function with numba.
    """
    for k in range(x.shape[0]):
        G, Rk = R_goal[k], R_rel[k]
        for i in range(3):  # e_x = G^T (x - x_d), e_v = G^T (v - v_d), e_Omega = Omega - Omega_d
            e_x[k, i] = G[0, i] * (x[k, 0] - x_d[k, 0]) + G[1, i] * (x[k, 1] - x_d[k, 1]) + G[2, i] * (x[k, 2] - x_d[k, 2])
            e_v[k, i] = G[0, i] * (v[k, 0] - v_d[k, 0]) + G[1, i] * (v[k, 1] - v_d[k, 1]) + G[2, i] * (v[k, 2] - v_d[k, 2])
            e_W[k, i] = W[k, i] - W_d[k, i]
        for i in range(3):  # R_rel = G^T R
            for j in range(3):
                Rk[i, j] = G[0, i] * R[k, 0, j] + G[1, i] * R[k, 1, j] + G[2, i] * R[k, 2, j]
        for i in range(3):  # omega_12 = Omega_1 b1 + Omega_2 b2 (paper, decoupled b3 dynamics)
            e_w12[k, i] = e_W[k, 0] * Rk[i, 0] + e_W[k, 1] * Rk[i, 1]
        # b1c = (I - b3 b3^T) b1d with b1d = e1 in G; e_b1 = signed angle from b1c to b1 about b3
        b3x, b3y, b3z = Rk[0, 2], Rk[1, 2], Rk[2, 2]
        c0, c1, c2 = 1.0 - b3x * b3x, -b3x * b3y, -b3x * b3z
        cross_dot_b3 = (c1 * Rk[2, 0] - c2 * Rk[1, 0]) * b3x + (c2 * Rk[0, 0] - c0 * Rk[2, 0]) * b3y
        cross_dot_b3 += (c0 * Rk[1, 0] - c1 * Rk[0, 0]) * b3z
        e_b1[k] = math.atan2(cross_dot_b3, c0 * Rk[0, 0] + c1 * Rk[1, 0] + c2 * Rk[2, 0])
        e_b3[k] = math.atan2(math.sqrt(b3x * b3x + b3y * b3y), b3z)  # angle between b3 and b3d = e3


def leaky_integral_step(I: np.ndarray, e_prev: np.ndarray, e: np.ndarray, alpha: float, dt: float) -> None:
    """e_I_dot = -alpha e_I + e (paper eq. SS), trapezoidal over one step ``dt`` from ``e_prev`` to ``e``; ``I`` in place."""
    a = 0.5 * alpha * dt
    I *= (1.0 - a) / (1.0 + a)
    I += (0.5 * dt / (1.0 + a)) * (e_prev + e)


def advance_integrals(err: ErrorState, e_x_prev: np.ndarray, e_b1_prev: np.ndarray, alpha: float, dt: float) -> None:
    """Integrate e_x, e_b1 into ``err.I_x``, ``err.I_b1`` over one period; keep them in ``e_x_prev``, ``e_b1_prev``."""
    leaky_integral_step(err.I_x, e_x_prev, err.e_x, alpha, dt)
    leaky_integral_step(err.I_b1, e_b1_prev, err.e_b1, alpha, dt)
    e_x_prev[:], e_b1_prev[:] = err.e_x, err.e_b1


def clip_unit(a: np.ndarray) -> np.ndarray:
    """``a`` clipped to [-1, 1]."""
    return np.minimum(np.maximum(a, -1.0), 1.0)  # np.clip costs 3x more on tiny arrays


# each field's size, normalization (errors over their bounds, angles over pi, integrals over I_LIM) and meaning
FIELD_TABLE = {
    "e_x": (3, lambda err: err.e_x / X_LIM, "G^T (x - x_d) / x_lim"),
    "e_Ix": (3, lambda err: clip_unit(err.I_x / I_LIM), "leaky integral of e_x [m s] (goal frame) / I_lim, clipped"),
    "e_v": (3, lambda err: err.e_v / V_LIM, "G^T (v - v_d) / v_lim"),
    "R": (9, lambda err: err.R_rel.transpose(0, 2, 1).reshape(err.R_rel.shape[0], 9), "G^T R, flattened column by column (b1, b2, b3 in the goal frame)"),
    "e_W": (3, lambda err: err.e_W / W_LIM, "(Omega - Omega_d) / W_lim (body frame)"),
    "e_W3": (1, lambda err: err.e_W[:, 2:3] / W_LIM, "(Omega_3 - Omega_d3) / W_lim"),
    "b1": (3, lambda err: err.R_rel[:, :, 0], "first column of G^T R"),
    "b3": (3, lambda err: err.R_rel[:, :, 2], "third column of G^T R"),
    "e_w12": (3, lambda err: err.e_w12 / W_LIM, "(e_W1 b1 + e_W2 b2) / W_lim, b1 and b2 columns of G^T R (the rate of b3)"),
    "e_b1": (1, lambda err: err.e_b1[:, None] / math.pi, "signed angle from b1c = (I - b3 b3^T) e1 to b1 about b3 (goal frame) / pi"),
    "e_Ib1": (1, lambda err: clip_unit(err.I_b1[:, None] / I_LIM), "leaky integral of e_b1 [rad s] / I_lim, clipped"),
    "e_b3": (1, lambda err: err.e_b3[:, None] / math.pi, "angle between b3 and e3 / pi"),
}
BOUNDED_FIELDS = ("e_x", "e_v", "e_W")  # leaving [-1, 1] in any of these is a crash


class FeatureMatrix:
    """The normalized fields ``names`` side by side in one (N, K) array, clipped to [-1, 1].

    :param names: the fields to compute (keys of :data:`FIELD_TABLE`).
    :param n: number of vehicles.
    """

    def __init__(self, names: tuple[str, ...], n: int) -> None:
        layout = ObservationLayout(tuple((name, FIELD_TABLE[name][0]) for name in names))
        self.names, self.columns = names, layout.slices()
        self.values = np.zeros((n, layout.size))
        self._bounded = np.concatenate([np.arange(layout.size)[self.columns[f]] for f in BOUNDED_FIELDS])

    def columns_of(self, layouts: tuple[ObservationLayout, ...]) -> np.ndarray:
        """Column indices that make up the concatenated observation of ``layouts``."""
        idx = np.arange(self.values.shape[1])
        return np.concatenate([idx[self.columns[name]] for layout in layouts for name, _ in layout.fields])

    def update(self, err: ErrorState) -> np.ndarray:
        """Recompute every field from ``err``; returns the (N, K) values."""
        out = self.values
        for name in self.names:
            out[:, self.columns[name]] = FIELD_TABLE[name][1](err)
        return np.minimum(np.maximum(out, -1.0, out=out), 1.0, out=out)

    def out_of_bounds(self) -> np.ndarray:
        """Crash: a normalized position, velocity or body-rate error reached its bound."""
        return np.abs(self.values[:, self._bounded]).max(axis=1) >= 1.0


@dataclass(frozen=True)
class ObservationConfig:
    """What a trained model's observation depends on (the manifest's ``observation``).

    :param task: ``"sarl"`` (one observation) or ``"marl"`` (o1 for translation, o2 for yaw).
    :param alpha: leak of the integrals, e_I_dot = -alpha e_I + e [1/s].
    :param dt: control period [s]; :meth:`ObservationBuilder.step` integrates over it.
    """

    task: str
    alpha: float = 0.01
    dt: float = 0.005

    def __post_init__(self) -> None:
        if self.task not in TASKS:
            raise ValueError(f"unknown task {self.task!r}; available: {list(TASKS)}")
        if not self.dt > 0:
            raise ValueError(f"observation option dt must be positive, got {self.dt!r}")
        if not self.alpha >= 0:
            raise ValueError(f"observation option alpha must be >= 0, got {self.alpha!r}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "ObservationConfig":
        """From :meth:`to_dict`'s output (a manifest's ``observation`` entry); extra keys are ignored."""
        return cls(**{k: v for k, v in data.items() if k in cls.__dataclass_fields__})


def _vector(value: Any, name: str, shape: tuple[int, ...] = (3,)) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr


class ObservationBuilder:
    """The env's observation of one vehicle from its measured state: :meth:`reset`, then :meth:`step`
    every control period, :meth:`set_goal` to shift the goal, as the env's calls; each returns the
    agents' float32 observations by name.

    :param config: the observation's settings (``ObservationConfig.from_dict(manifest["observation"])``).
    """

    def __init__(self, config: ObservationConfig) -> None:
        self.config = config
        self.layouts = agent_layouts(config.task)
        names = {name for layout in self.layouts.values() for name, _ in layout.fields} | set(BOUNDED_FIELDS)
        self._features = FeatureMatrix(tuple(sorted(names)), 1)
        self._columns = {agent: self._features.columns_of((layout,)) for agent, layout in self.layouts.items()}
        self._err = ErrorState(1)
        self._goal, self._frame = np.zeros((3, 3)), np.eye(3)[None]  # x_d, v_d, W_d as rows; R_G
        self._e_x_prev, self._e_b1_prev, self._ready = np.zeros((1, 3)), np.zeros(1), False

    @classmethod
    def from_manifest(cls, manifest: dict[str, Any]) -> "ObservationBuilder":
        """The builder an export's ``manifest.json`` (loaded as a dict) describes."""
        return cls(ObservationConfig.from_dict(manifest["observation"]))

    def reset(self, x, v, R, W, x_d, b1d=(1.0, 0.0, 0.0), v_d=(0.0, 0.0, 0.0), W_d=(0.0, 0.0, 0.0), I_x=(0.0, 0.0, 0.0), I_b1: float = 0.0) -> dict[str, np.ndarray]:
        """Start from the measured x, v, R, W (SI units) and the goal; nothing is integrated.

        :param x_d: goal position [m]. :param b1d: desired heading, any vector not along e3.
        :param v_d: goal velocity. :param W_d: goal body rate.
        :param I_x: initial position integral, goal frame [m s]. :param I_b1: initial heading integral [rad s].
        """
        self._set_goal(x_d, b1d, v_d, W_d)
        self._err.I_x[0], self._err.I_b1[0] = _vector(I_x, "I_x"), float(I_b1)
        self._ready = True
        return self._refresh(x, v, R, W)

    def step(self, x, v, R, W) -> dict[str, np.ndarray]:
        """One control period later, from the measured x, v, R, W; integrates the errors over ``dt``."""
        self._check_ready()
        self._errors(x, v, R, W)
        advance_integrals(self._err, self._e_x_prev, self._e_b1_prev, self.config.alpha, self.config.dt)
        return self._observe()

    def set_goal(self, x, v, R, W, x_d=None, b1d=None, v_d=None, W_d=None) -> dict[str, np.ndarray]:
        """Shift the goal (``None`` keeps a part) at the measured x, v, R, W; the integrals carry over
        into the new goal frame, nothing is integrated."""
        self._check_ready()
        old, goal = self._frame[0].copy(), self._goal
        self._set_goal(goal[0] if x_d is None else x_d, b1d, goal[1] if v_d is None else v_d, goal[2] if W_d is None else W_d)
        self._err.I_x[0] = carry_integral(self._err.I_x[0], old, self._frame[0])
        return self._refresh(x, v, R, W)

    def joint_observation(self) -> np.ndarray:
        """The agents' observations concatenated: what the env's ``obs`` is (float32)."""
        return np.concatenate([self._agent_obs(agent) for agent in self.layouts])

    def out_of_bounds(self) -> bool:
        """Whether the env would call the latest state a crash (a bounded error at +-1)."""
        return bool(self._features.out_of_bounds()[0])

    def _check_ready(self) -> None:
        if not self._ready:
            raise RuntimeError("call reset() before step() or set_goal()")

    def _set_goal(self, x_d, b1d, v_d, W_d) -> None:
        if b1d is not None:
            self._frame = goal_frame(_vector(b1d, "b1d"))[None]
        self._goal = np.stack([_vector(x_d, "x_d"), _vector(v_d, "v_d"), _vector(W_d, "W_d")])

    def _refresh(self, x, v, R, W) -> dict[str, np.ndarray]:
        self._errors(x, v, R, W)
        self._e_x_prev[:], self._e_b1_prev[:] = self._err.e_x, self._err.e_b1
        return self._observe()

    def _errors(self, x, v, R, W) -> None:
        x, v, W, R = _vector(x, "x")[None], _vector(v, "v")[None], _vector(W, "W")[None], _vector(R, "R", (3, 3))[None]
        g, e = self._goal, self._err
        compute_errors(x, v, R, W, g[0:1], g[1:2], g[2:3], self._frame, e.e_x, e.e_v, e.e_W, e.R_rel, e.e_w12, e.e_b1, e.e_b3)

    def _observe(self) -> dict[str, np.ndarray]:
        self._features.update(self._err)
        return {agent: self._agent_obs(agent) for agent in self.layouts}

    def _agent_obs(self, agent: str) -> np.ndarray:
        return self._features.values[0, self._columns[agent]].astype(np.float32)
