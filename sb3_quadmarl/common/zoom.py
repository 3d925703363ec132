"""The critics' zoomed observation: chosen fields again as clip(k o_c, -1, 1) (beyond the paper)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

Zoom = list[tuple[int, float]]  # (observation column, factor)


def zoom_columns(zoom: Mapping[str, float] | None, observation_columns: Mapping[str, Sequence[int]] | None, n_obs: int | None = None) -> Zoom:
    """``{field: factor}`` resolved to (column, factor) pairs through the env's field columns.

    :param zoom: factor per observation field name (e.g. ``{"e_x": 10, "e_b1": 18}``); ``None``
        or empty for none.
    :param observation_columns: the env's ``observation_columns`` (field name -> columns).
    :param n_obs: the model's observation size; refused when the fields do not cover it
        exactly (frame stacking changes the observation the fields name).
    """
    if not zoom:
        return []
    if observation_columns is None:
        raise ValueError("critic_zoom needs an env that names its observation fields (observation_columns), "
                         "as the quadrotor envs do; this env does not: set critic_zoom=None")
    n_named = sum(len(c) for c in observation_columns.values())
    if n_obs is not None and n_named != n_obs:
        raise ValueError(f"critic_zoom: the env's fields name {n_named} observation columns but the model's observation has "
                         f"{n_obs} (frame stacking?): it needs the env's own observation; set critic_zoom=None")
    unknown = sorted(set(zoom) - set(observation_columns))
    if unknown:
        raise ValueError(f"critic_zoom: unknown observation field(s) {unknown}; this env has {sorted(observation_columns)}")
    out = []
    for name, factor in zoom.items():
        if isinstance(factor, bool) or not isinstance(factor, (int, float)) or not np.isfinite(factor) or factor <= 0:
            raise ValueError(f"critic_zoom[{name!r}] must be a positive number, got {factor!r}")
        out.extend((int(c), float(factor)) for c in observation_columns[name])
    return out


class ZoomExtractor(BaseFeaturesExtractor):
    """Flat observation o, then clip(k_j o_{c_j}, -1, 1) for each (c_j, k_j) of ``zoom``.

    :param observation_space: a flat Box.
    :param zoom: (column, factor) pairs; empty gives the flat observation alone.
    """

    def __init__(self, observation_space: spaces.Box, zoom: Zoom | None = None) -> None:
        self.zoom = [(int(c), float(k)) for c, k in (zoom or [])]
        n_obs = int(np.prod(observation_space.shape))
        bad = [c for c, _ in self.zoom if not 0 <= c < n_obs]
        if bad:
            raise ValueError(f"zoom columns {bad} lie outside the observation's {n_obs} columns")
        super().__init__(observation_space, n_obs + len(self.zoom))
        self.register_buffer("zoom_index", th.tensor([c for c, _ in self.zoom], dtype=th.long), persistent=False)
        self.register_buffer("zoom_factor", th.tensor([k for _, k in self.zoom], dtype=th.float32), persistent=False)

    def forward(self, observations: th.Tensor) -> th.Tensor:
        flat = observations.flatten(start_dim=1) if observations.dim() > 1 else observations
        if not self.zoom:
            return flat
        fine = (flat.index_select(-1, self.zoom_index) * self.zoom_factor).clamp(-1.0, 1.0)
        return th.cat([flat, fine], dim=-1)
