"""Policy regularization: CAPS temporal L_T and spatial L_S (Mysore et al. 2021), the paper's
magnitude term L_M and, beyond the paper, the mirror-symmetry term L_sym (Yu, Turk & Liu 2018),
with D the mean squared difference, as in the authors' released code."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import torch as th
from torch.nn import functional as F


def distance(a: th.Tensor, b: th.Tensor) -> th.Tensor:
    """D(a, b): the mean squared difference over the batch and the action components."""
    return F.mse_loss(a, b.expand_as(a))




def perturb(observations: th.Tensor, sigma: float) -> th.Tensor:
    """s_bar ~ N(s, sigma): L_S perturbs the observation (the released code, the action)."""
    return observations + sigma * th.randn_like(observations)


class MirrorMap:
    """A symmetry g of the env (:class:`sb3_quadmarl.envs.symmetry.Symmetry`) as tensors:
    g(o) and rho(g) a are signed permutations of the joint observation and action."""

    def __init__(self, symmetry, device: th.device | str = "cpu") -> None:
        self.name = symmetry.name
        self.obs_index = th.as_tensor(symmetry.obs_index, dtype=th.long, device=device)
        self.obs_sign = th.as_tensor(symmetry.obs_sign, dtype=th.float32, device=device)
        self.action_index = th.as_tensor(symmetry.action_index, dtype=th.long, device=device)
        self.action_sign = th.as_tensor(symmetry.action_sign, dtype=th.float32, device=device)

    def obs(self, observations: th.Tensor) -> th.Tensor:
        return observations.index_select(1, self.obs_index) * self.obs_sign

    def action(self, actions: th.Tensor) -> th.Tensor:
        return actions.index_select(1, self.action_index) * self.action_sign


@dataclass(frozen=True)
class CAPSGroup:
    """The regularizer weights of one agent and the part of the joint action it owns.

    :param prefix: log-key prefix (``""`` for a single agent, else ``"<agent>/"``).
    :param mirrors: indices of the :class:`MirrorMap` s that hold for this agent (L_sym: their mean).
    """

    prefix: str
    actions: slice
    lambda_t: float
    lambda_s: float
    lambda_m: float
    lambda_sym: float = 0.0
    mirrors: tuple[int, ...] = ()


def caps_penalty(actor: Callable[[th.Tensor], th.Tensor], observations: th.Tensor, next_observations: th.Tensor,
                 nominal_action: th.Tensor, sigma: float, groups: list[CAPSGroup],
                 mirrors: Sequence[MirrorMap] = ()) -> tuple[th.Tensor, list[th.Tensor | float], dict[str, float]]:
    """pi(s_t) and, per agent, lambda_T L_T + lambda_S L_S + lambda_M L_M (paper eq. J_caps) +
    lambda_sym L_sym, and each term's value for logging. The actor runs once, on s_t and every
    input its terms need stacked; terms of weight 0 are not computed (no RNG drawn).

    :param actor: the joint actor. :param observations: s_t. :param next_observations: s_{t+1}.
    :param nominal_action: a_bar. :param sigma: L_S's perturbation.
    :param groups: each agent's weights. :param mirrors: the env's mirrors L_sym reads.
    """
    used = sorted({m for g in groups if g.lambda_sym > 0 for m in g.mirrors})
    inputs = {"s": observations}
    if any(g.lambda_t > 0 for g in groups):
        inputs["next"] = next_observations
    if any(g.lambda_s > 0 for g in groups):
        inputs["perturbed"] = perturb(observations, sigma)
    inputs.update({m: mirrors[m].obs(observations) for m in used})
    outputs = dict(zip(inputs, actor(th.cat(list(inputs.values()))).split(observations.shape[0])))  # one pass for all of them
    actions = outputs["s"]
    mirrored = {m: (outputs[m], mirrors[m].action(actions)) for m in used}
    penalties: list[th.Tensor | float] = []
    logs: dict[str, float] = {}

    def symmetry_term(g: CAPSGroup) -> th.Tensor:  # L_sym = D(pi(g s), rho(g) pi(s)), averaged over the agent's mirrors
        return sum(distance(mirrored[m][0][:, g.actions], mirrored[m][1][:, g.actions]) for m in g.mirrors) / len(g.mirrors)

    for g in groups:
        penalty: th.Tensor | float = 0.0
        a = actions[:, g.actions]
        terms = (
            ("caps_temporal", g.lambda_t, lambda: distance(a, outputs["next"][:, g.actions])),  # L_T = D(pi(s_t), pi(s_{t+1}))
            ("caps_spatial", g.lambda_s, lambda: distance(a, outputs["perturbed"][:, g.actions])),  # L_S = D(pi(s_t), pi(s_bar))
            ("caps_magnitude", g.lambda_m, lambda: distance(a, nominal_action[g.actions])),  # paper eq. L_M = D(pi(s_t), a_bar)
            ("symmetry", g.lambda_sym, lambda: symmetry_term(g)),
        )
        for name, weight, term in terms:
            if weight > 0:
                value = term()
                penalty = penalty + weight * value
                logs[f"train/{g.prefix}{name}"] = value.item()
        penalties.append(penalty)
    return actions, penalties, logs
