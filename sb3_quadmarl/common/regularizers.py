"""Policy regularization: CAPS temporal L_T and spatial L_S (Mysore et al. 2021), the
paper's magnitude term L_M (eq. L_M) and, beyond the paper, the mirror-symmetry term L_sym
(Yu, Turk & Liu 2018). :func:`caps_penalty` applies them per agent.

The paper leaves the distance D open; it is the mean squared difference (over the batch and the
agent's action components), as in the authors' released code. The Euclidean distance of the
CAPS paper has a gradient of constant size however small the difference, so where the Q
gradient is weak it pins the action to a constant: with it, the yaw agent's policy collapsed to
M3 = 0 in every state (output std 0.002 over its replay buffer after 160k CTDE steps), while the
same agent trained with TD3 alone learned to turn (docs/algorithms.md)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import torch as th
from torch.nn import functional as F


def _distance(a: th.Tensor, b: th.Tensor) -> th.Tensor:
    return F.mse_loss(a, b.expand_as(a))


def temporal_smoothness(actions: th.Tensor, next_actions: th.Tensor) -> th.Tensor:
    """L_T = D(pi(s_t), pi(s_{t+1}))."""
    return _distance(actions, next_actions)


def perturb(observations: th.Tensor, sigma: float) -> th.Tensor:
    """s_bar ~ N(s, sigma): L_S perturbs the **observation** (the released code perturbs the
    action, which leaves the term without a useful gradient)."""
    return observations + sigma * th.randn_like(observations)


def spatial_smoothness(actions: th.Tensor, perturbed_actions: th.Tensor) -> th.Tensor:
    """L_S = D(pi(s_t), pi(s_bar))."""
    return _distance(actions, perturbed_actions)


def magnitude(actions: th.Tensor, nominal_action: th.Tensor) -> th.Tensor:
    """L_M = D(pi(s_t), a_bar) toward the nominal action a_bar (paper eq. L_M)."""
    return _distance(actions, nominal_action)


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
        return observations[:, self.obs_index] * self.obs_sign

    def action(self, actions: th.Tensor) -> th.Tensor:
        return actions[:, self.action_index] * self.action_sign


def mirror_symmetry(mirrored_state_actions: th.Tensor, mirrored_actions: th.Tensor) -> th.Tensor:
    """L_sym = D(pi(g s), rho(g) pi(s)), one mirror g (beyond the paper; Yu, Turk & Liu 2018)."""
    return _distance(mirrored_state_actions, mirrored_actions)


@dataclass(frozen=True)
class CAPSGroup:
    """The regularizer weights of one agent and the part of the joint action it owns.

    :param prefix: log-key prefix (``""`` for a single agent, else ``"<agent>/"``).
    :param mirrors: indices of the :class:`MirrorMap` s that hold for this agent; L_sym is
        their mean.
    """

    prefix: str
    actions: slice
    lambda_t: float
    lambda_s: float
    lambda_m: float
    lambda_sym: float = 0.0
    mirrors: tuple[int, ...] = field(default=())


def caps_penalty(
    actor: Callable[[th.Tensor], th.Tensor],
    observations: th.Tensor,
    next_observations: th.Tensor,
    actions: th.Tensor,
    nominal_action: th.Tensor,
    sigma: float,
    groups: list[CAPSGroup],
    mirrors: Sequence[MirrorMap] = (),
) -> tuple[list[th.Tensor | float], dict[str, float]]:
    """Per agent, lambda_T L_T + lambda_S L_S + lambda_M L_M (paper eq. J_caps) + lambda_sym
    L_sym, and the value of each term for logging. Terms with weight 0 are not computed at all
    (no RNG drawn), so a zero-weight run is exactly TD3."""
    penalties: list[th.Tensor | float] = []
    logs: dict[str, float] = {}
    next_actions = actor(next_observations) if any(g.lambda_t > 0 for g in groups) else None
    perturbed = actor(perturb(observations, sigma)) if any(g.lambda_s > 0 for g in groups) else None
    used = sorted({m for g in groups if g.lambda_sym > 0 for m in g.mirrors})
    mirrored = {m: (actor(mirrors[m].obs(observations)), mirrors[m].action(actions)) for m in used}

    def symmetry_term(g: CAPSGroup) -> th.Tensor:
        return sum(mirror_symmetry(mirrored[m][0][:, g.actions], mirrored[m][1][:, g.actions]) for m in g.mirrors) / len(g.mirrors)

    for g in groups:
        penalty: th.Tensor | float = 0.0
        a = actions[:, g.actions]
        terms = (
            ("caps_temporal", g.lambda_t, lambda: temporal_smoothness(a, next_actions[:, g.actions])),
            ("caps_spatial", g.lambda_s, lambda: spatial_smoothness(a, perturbed[:, g.actions])),
            ("caps_magnitude", g.lambda_m, lambda: magnitude(a, nominal_action[g.actions])),
            ("symmetry", g.lambda_sym, lambda: symmetry_term(g)),
        )
        for name, weight, term in terms:
            if weight > 0:
                value = term()
                penalty = penalty + weight * value
                logs[f"train/{g.prefix}{name}"] = value.item()
        penalties.append(penalty)
    return penalties, logs
