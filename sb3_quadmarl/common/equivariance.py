"""Actors equivariant under the env's mirrors by construction (beyond the paper): the group average

    pi_G(o) = 1/|G| sum_{g in G} rho(g)^-1 pi(g o)

over the group G an agent's mirrors generate, the MLP evaluated on the |G| images in one batch.
A signed permutation is ``(index, sign)``: it maps v to ``sign[k] * v[index[k]]``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch as th
from torch import nn

SignedPermutation = tuple[np.ndarray, np.ndarray]
# one generator: (the map of the agent's observation, the map of its action)
Mirror = tuple[Sequence[int], Sequence[float], Sequence[int], Sequence[float]]
MAX_GROUP = 64  # a finite symmetry group of a quadrotor is small (the square's is 8)


def compose(a: SignedPermutation, b: SignedPermutation) -> SignedPermutation:
    """a after b: (a o b)(v)[k] = a_sign[k] b_sign[a_index[k]] v[b_index[a_index[k]]]."""
    (ia, sa), (ib, sb) = a, b
    return ib[ia], sa * sb[ia]


def invert(p: SignedPermutation) -> SignedPermutation:
    """The map back: v[index[k]] = sign[k] p(v)[k]."""
    index, sign = p
    inv_index, inv_sign = np.empty_like(index), np.empty_like(sign)
    inv_index[index] = np.arange(len(index))
    inv_sign[index] = sign
    return inv_index, inv_sign


def group_closure(mirrors: Sequence[Mirror]) -> list[tuple[SignedPermutation, SignedPermutation]]:
    """Every element of the group the mirrors generate, as (observation map, action map) pairs,
    the identity first."""
    gens = [((np.asarray(oi, dtype=np.int64), np.asarray(os_, dtype=np.float64)),
             (np.asarray(ai, dtype=np.int64), np.asarray(as_, dtype=np.float64))) for oi, os_, ai, as_ in mirrors]
    if not gens:
        raise ValueError("an equivariant actor needs at least one mirror")
    for (oi, os_), (ai, as_) in gens:
        for what, index, sign in (("observation", oi, os_), ("action", ai, as_)):
            if sorted(index.tolist()) != list(range(len(index))) or index.shape != sign.shape or not np.all(np.abs(sign) == 1):
                raise ValueError(f"a mirror's {what} map must be a signed permutation, got index {index.tolist()} and sign {sign.tolist()}")
    n_obs, n_act = len(gens[0][0][0]), len(gens[0][1][0])
    group = [((np.arange(n_obs), np.ones(n_obs)), (np.arange(n_act), np.ones(n_act)))]
    seen = {tuple(map(tuple, (*group[0][0], *group[0][1])))}
    for g in group:  # breadth first: the list grows while it is walked
        for h in gens:
            gh = (compose(h[0], g[0]), compose(h[1], g[1]))
            key = tuple(map(tuple, (*gh[0], *gh[1])))
            if key not in seen:
                seen.add(key)
                group.append(gh)
        if len(group) > MAX_GROUP:
            raise ValueError(f"the mirrors generate more than {MAX_GROUP} maps; they are not a finite symmetry group of one agent")
    return group


class GroupAveragedNet(nn.Module):
    """``net`` averaged over the group its agent's mirrors generate, so pi_G(g o) = rho(g) pi_G(o).

    :param net: the agent's MLP, o_i -> a_i.
    :param mirrors: the generators, each (observation index, observation sign, action index,
        action sign) on the agent's own observation and action.
    """

    def __init__(self, net: nn.Module, mirrors: Sequence[Mirror]) -> None:
        super().__init__()
        self.net = net
        group = group_closure(mirrors)
        inverses = [invert(act) for _, act in group]
        # derived from the mirrors (constructor arguments), so not part of the state dict
        self.register_buffer("obs_index", th.as_tensor(np.stack([o[0] for o, _ in group])), persistent=False)
        self.register_buffer("obs_sign", th.as_tensor(np.stack([o[1] for o, _ in group]), dtype=th.float32), persistent=False)
        self.register_buffer("act_index", th.as_tensor(np.stack([i for i, _ in inverses])), persistent=False)
        self.register_buffer("act_sign", th.as_tensor(np.stack([s for _, s in inverses]), dtype=th.float32), persistent=False)
        n_act = self.act_index.shape[1]  # act_index as columns of the flattened (|G| x n_act) outputs
        self.register_buffer("act_flat_index", (self.act_index + n_act * th.arange(len(group)).unsqueeze(1)).flatten(), persistent=False)

    @property
    def group_size(self) -> int:
        return int(self.obs_index.shape[0])

    def forward(self, obs: th.Tensor) -> th.Tensor:
        n, size = obs.shape[0], self.group_size
        images = obs.index_select(1, self.obs_index.flatten()).view(n, size, -1) * self.obs_sign  # (B, |G|, d): g o for every g
        out = self.net(images.view(n * size, -1)).view(n, size * self.act_index.shape[1])
        out = out.index_select(1, self.act_flat_index).view(n, size, -1)  # row g: pi(g o) permuted by rho(g)^-1
        return (out * self.act_sign).mean(dim=1)  # rho(g)^-1 pi(g o), averaged
