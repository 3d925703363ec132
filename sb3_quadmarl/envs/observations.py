"""Normalized observations: SARL's (e_x, e_Ix, e_v, R, e_W) and the decoupled o1, o2."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sb3_quadmarl.envs.config import QuadrotorEnvConfig
from sb3_quadmarl.envs.errors import ErrorState


@dataclass(frozen=True)
class ObservationLayout:
    """Ordered named fields of a flat observation; ``decode`` reads them back by name."""

    fields: tuple[tuple[str, int], ...]

    @property
    def size(self) -> int:
        return sum(n for _, n in self.fields)

    def slices(self) -> dict[str, slice]:
        out, start = {}, 0
        for name, n in self.fields:
            out[name] = slice(start, start + n)
            start += n
        return out

    def decode(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        obs = np.asarray(obs)
        return {name: obs[..., sl] for name, sl in self.slices().items()}


def sarl_layout(cfg: QuadrotorEnvConfig) -> ObservationLayout:
    """o = (e_x, e_Ix, e_v, R, e_W) in R^12 x SO(3) (paper, SARL framework) [+ (e_b1, e_Ib1)]."""
    extra = (("e_b1", 1), ("e_Ib1", 1)) if cfg.heading_error_obs else ()
    return ObservationLayout((("e_x", 3), ("e_Ix", 3), ("e_v", 3), ("R", 9), ("e_W", 3)) + extra)


def translation_layout(cfg: QuadrotorEnvConfig) -> ObservationLayout:
    """o1 = (e_x, e_Ix, e_v, b3, e_w12) in R^15 (paper, DTDE structure)."""
    return ObservationLayout((("e_x", 3), ("e_Ix", 3), ("e_v", 3), ("b3", 3), ("e_w12", 3)))


def yaw_layout(cfg: QuadrotorEnvConfig) -> ObservationLayout:
    """o2 = (b1, e_W3) in R^4 (paper, DTDE structure) [+ (e_b1, e_Ib1)]."""
    extra = (("e_b1", 1), ("e_Ib1", 1)) if cfg.heading_error_obs else ()
    return ObservationLayout((("b1", 3), ("e_W3", 1)) + extra)


def _clip_unit(a: np.ndarray) -> np.ndarray:
    return np.minimum(np.maximum(a, -1.0), 1.0)  # np.clip costs 3x more on tiny arrays


# every observable quantity, scaled so that it lies in [-1, 1] inside the flight bounds:
# errors over their bounds, angles over pi, integrals over I_lim
_FIELDS = {
    "e_x": lambda err, cfg: err.e_x / cfg.x_lim,
    "e_Ix": lambda err, cfg: _clip_unit(err.I_x / cfg.I_lim),
    "e_v": lambda err, cfg: err.e_v / cfg.v_lim,
    "R": lambda err, cfg: err.R_rel.transpose(0, 2, 1).reshape(err.R_rel.shape[0], 9),  # columns b1, b2, b3
    "e_W": lambda err, cfg: err.e_W / cfg.W_lim,
    "e_W3": lambda err, cfg: err.e_W[:, 2:3] / cfg.W_lim,
    "b1": lambda err, cfg: err.R_rel[:, :, 0],
    "b3": lambda err, cfg: err.R_rel[:, :, 2],
    "e_w12": lambda err, cfg: err.e_w12 / cfg.W_lim,
    "e_b1": lambda err, cfg: err.e_b1[:, None] / math.pi,
    "e_Ib1": lambda err, cfg: _clip_unit(err.I_b1[:, None] / cfg.I_lim),
    "e_b3": lambda err, cfg: err.e_b3[:, None] / math.pi,
}
FIELD_SIZES = {"e_x": 3, "e_Ix": 3, "e_v": 3, "R": 9, "e_W": 3, "e_W3": 1, "b1": 3, "b3": 3, "e_w12": 3, "e_b1": 1, "e_Ib1": 1, "e_b3": 1}
BOUNDED_FIELDS = ("e_x", "e_v", "e_W")  # leaving [-1, 1] in any of these is a crash


class FeatureMatrix:
    """All normalized fields of ``names`` side by side in one (N, K) array, clipped to [-1, 1];
    observations are a column gather from it, rewards two matrix products."""

    def __init__(self, names: tuple[str, ...], n: int) -> None:
        self.names = names
        self.columns: dict[str, slice] = {}
        start = 0
        for name in names:
            self.columns[name] = slice(start, start + FIELD_SIZES[name])
            start += FIELD_SIZES[name]
        self.values = np.zeros((n, start))
        self._bounded = np.concatenate([np.arange(start)[self.columns[f]] for f in BOUNDED_FIELDS])

    def columns_of(self, layouts: tuple[ObservationLayout, ...]) -> np.ndarray:
        """Column indices that make up the concatenated observation of ``layouts``."""
        idx = np.arange(self.values.shape[1])
        return np.concatenate([idx[self.columns[name]] for layout in layouts for name, _ in layout.fields])

    def update(self, err: ErrorState, cfg: QuadrotorEnvConfig) -> np.ndarray:
        out = self.values
        for name in self.names:
            out[:, self.columns[name]] = _FIELDS[name](err, cfg)
        return np.minimum(np.maximum(out, -1.0, out=out), 1.0, out=out)

    def out_of_bounds(self) -> np.ndarray:
        """Crash: a normalized position, velocity or body-rate error reached its bound."""
        return np.abs(self.values[:, self._bounded]).max(axis=1) >= 1.0
