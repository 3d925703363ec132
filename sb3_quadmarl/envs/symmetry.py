"""Mirror symmetries of the joint-action env (beyond the paper), read by the symmetry term L_sym.

A reflection through a vertical plane S of the goal frame (x' = S x, R' = S R S_b, W' = -S_b W,
S_b = diag(1, -1, 1)) maps the physics onto itself: vectors become S v, pseudovectors (e_w12, tau)
det(S) S v, and pseudoscalars (e_b1, e_Ib1, e_W3, M3) change sign. A mirror that moves b1d = e1
maps the translation agent only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sb3_quadmarl.envs.observation_builder import ObservationLayout

# the vertical mirrors of the goal frame: name -> S (a signed permutation, det S = -1)
MIRRORS: dict[str, np.ndarray] = {
    "y": np.diag([1.0, -1.0, 1.0]),  # through the b1d-e3 plane: keeps the heading command
    "x": np.diag([-1.0, 1.0, 1.0]),
    "xy": np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),  # the diagonal: x and y swap
}
BODY_MIRROR = np.diag([1.0, -1.0, 1.0])  # S_b: the body frame's own reflection through b1-b3

# how a field (or an action component) transforms under a mirror S
VECTOR, PSEUDOVECTOR, SCALAR, PSEUDOSCALAR = "vector", "pseudovector", "scalar", "pseudoscalar"
FIELD_KINDS = {
    "e_x": VECTOR, "e_Ix": VECTOR, "e_v": VECTOR, "b1": VECTOR, "b3": VECTOR,
    "e_w12": PSEUDOVECTOR, "e_b3": SCALAR, "e_W3": PSEUDOSCALAR, "e_b1": PSEUDOSCALAR, "e_Ib1": PSEUDOSCALAR,
}
HEADING_FIELDS = frozenset({"b1", "e_b1", "e_Ib1"})  # measured from b1d: only a mirror that keeps e1 maps them


@dataclass(frozen=True)
class Symmetry:
    """One mirror as signed permutations of the joint observation and action: g(o)[k] = obs_sign[k] o[obs_index[k]].

    :param name: the mirror (a key of :data:`MIRRORS`). :param S: its 3x3 goal-frame matrix.
    :param obs_index: :param obs_sign: the observation's permutation and signs.
    :param action_index: :param action_sign: the action's.
    :param agents: the agents it maps exactly; the others' components are left as they are.
    """

    name: str
    S: np.ndarray
    obs_index: np.ndarray
    obs_sign: np.ndarray
    action_index: np.ndarray
    action_sign: np.ndarray
    agents: tuple[str, ...]

    def apply_obs(self, obs: np.ndarray) -> np.ndarray:
        return obs[..., self.obs_index] * self.obs_sign

    def apply_action(self, action: np.ndarray) -> np.ndarray:
        return action[..., self.action_index] * self.action_sign


def _signed_permutation(kinds: list[tuple[str, int]], S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(index, sign) of the map of a vector made of ``kinds`` (kind, size) blocks under S."""
    det = round(float(np.linalg.det(S)))
    index, sign, start = [], [], 0
    for kind, size in kinds:
        if kind in (VECTOR, PSEUDOVECTOR):
            if size != 3:
                raise ValueError(f"a {kind} has 3 components, got {size}")
            block = S * (det if kind == PSEUDOVECTOR else 1)
            for row in block:  # one nonzero per row: out[i] = row[j] v[j]
                j = int(np.flatnonzero(row)[0])
                index.append(start + j)
                sign.append(row[j])
        else:
            s = det if kind == PSEUDOSCALAR else 1
            index.extend(range(start, start + size))
            sign.extend([s] * size)
        start += size
    return np.array(index), np.array(sign, dtype=float)


def _maps(layout: ObservationLayout, S: np.ndarray) -> bool:
    keeps_heading = bool(np.allclose(S[:, 0], [1.0, 0.0, 0.0]))
    return all(name in FIELD_KINDS and (keeps_heading or name not in HEADING_FIELDS) for name, _ in layout.fields)


def mirror_symmetries(agents: list[tuple[str, ObservationLayout, list[tuple[str, int]]]]) -> tuple[Symmetry, ...]:
    """The :data:`MIRRORS` that map at least one agent onto itself, as joint signed permutations.

    :param agents: per agent in joint order: (name, observation layout, action (kind, size) blocks);
        an agent with a field of no known kind (SARL's R, e_W) is mapped by no mirror.
    """
    out = []
    for name, S in MIRRORS.items():
        parts, holds = [], []
        obs_start = act_start = 0
        for agent, layout, action_kinds in agents:
            act_size = sum(size for _, size in action_kinds)
            if _maps(layout, S):
                i, s = _signed_permutation([(FIELD_KINDS[f], n) for f, n in layout.fields], S)
                a, t = _signed_permutation(action_kinds, S)
                holds.append(agent)
            else:
                i, s, a, t = np.arange(layout.size), np.ones(layout.size), np.arange(act_size), np.ones(act_size)
            parts.append((i + obs_start, s, a + act_start, t))
            obs_start, act_start = obs_start + layout.size, act_start + act_size
        if holds:
            out.append(Symmetry(name, S.copy(), *(np.concatenate(p) for p in zip(*parts)), tuple(holds)))
    return tuple(out)


def mirror_state(S_goal: np.ndarray, x: np.ndarray, v: np.ndarray, R: np.ndarray, W: np.ndarray, goal_frame: np.ndarray, x_d: np.ndarray):
    """The mirror image (x', v', R', W') of a world-frame state about the goal's plane S_goal, S_w = G S G^T."""
    S_w = goal_frame @ S_goal @ goal_frame.T
    return x_d + S_w @ (x - x_d), S_w @ v, S_w @ R @ BODY_MIRROR, -BODY_MIRROR @ W
