"""The physical errors that normalized observations encode (what model-based controllers read)."""

from __future__ import annotations

import math

import numpy as np

from sb3_quadmarl.envs.observation_builder import I_LIM, V_LIM, W_LIM, X_LIM, ObservationLayout


def decode_physical(obs: np.ndarray, layouts: tuple[ObservationLayout, ...]) -> dict[str, np.ndarray]:
    """The physical errors of observations (N, obs_dim) in the goal frame: e_x [m], e_v [m/s],
    e_Ix [m s], the body axes b1, b2, b3, the body rates W [rad/s], e_b1 [rad] and e_Ib1 [rad s].

    :param obs: the observations. :param layouts: the agents' layouts in joint-observation order.
    """
    parts, start = {}, 0
    for layout in layouts:
        parts.update(layout.decode(obs[:, start : start + layout.size]))
        start += layout.size
    out = {"e_x": parts["e_x"] * X_LIM, "e_v": parts["e_v"] * V_LIM, "e_Ix": parts["e_Ix"] * I_LIM}
    if "R" in parts:
        R = parts["R"].reshape(-1, 3, 3).transpose(0, 2, 1)  # columns b1, b2, b3
        b1, b2, b3 = R[:, :, 0], R[:, :, 1], R[:, :, 2]
        W = parts["e_W"] * W_LIM
    else:
        b1, b3 = parts["b1"], parts["b3"]
        b2 = np.cross(b3, b1)
        w12 = parts["e_w12"] * W_LIM  # = W1 b1 + W2 b2
        W = np.stack([np.einsum("ij,ij->i", w12, b1), np.einsum("ij,ij->i", w12, b2), parts["e_W3"][:, 0] * W_LIM], axis=1)
    out.update(b1=b1, b2=b2, b3=b3, W=W)
    out["e_b1"], out["e_Ib1"] = parts["e_b1"][:, 0] * math.pi, parts["e_Ib1"][:, 0] * I_LIM
    return out
