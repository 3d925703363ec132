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


def normalized_fields(err: ErrorState, cfg: QuadrotorEnvConfig) -> dict[str, np.ndarray]:
    """Every observable quantity, scaled so that it lies in [-1, 1] inside the flight bounds.

    R is flattened column by column (b1, b2, b3), as the released code does.
    """
    R = err.R_rel
    return {
        "e_x": err.e_x / cfg.x_lim,
        "e_Ix": np.clip(err.I_x / cfg.I_lim, -1.0, 1.0),
        "e_v": err.e_v / cfg.v_lim,
        "R": R.transpose(0, 2, 1).reshape(R.shape[0], 9),
        "e_W": err.e_W / cfg.W_lim,
        "e_W3": err.e_W[:, 2:3] / cfg.W_lim,
        "b1": R[:, :, 0],
        "b3": R[:, :, 2],
        "e_w12": err.e_w12 / cfg.W_lim,
        "e_b1": err.e_b1[:, None] / math.pi,
        "e_Ib1": np.clip(err.I_b1[:, None] / cfg.I_lim, -1.0, 1.0),
        "e_b3": err.e_b3[:, None] / math.pi,
    }


def build_observation(layouts: tuple[ObservationLayout, ...], values: dict[str, np.ndarray], out: np.ndarray) -> np.ndarray:
    """Concatenate the layouts' fields (o1 || o2 for MARL) into ``out`` (N, size), clipped to [-1, 1]."""
    start = 0
    for layout in layouts:
        for name, n in layout.fields:
            out[:, start : start + n] = values[name]
            start += n
    np.clip(out, -1.0, 1.0, out=out)
    return out
