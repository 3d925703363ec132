"""Policy regularization: CAPS temporal L_T and spatial L_S (Mysore et al. 2021) and the
paper's magnitude term L_M (eq. L_M). D is the Euclidean distance per sample, then the mean
over the batch."""

from __future__ import annotations

from typing import Callable

import torch as th


def _distance(a: th.Tensor, b: th.Tensor) -> th.Tensor:
    return th.linalg.vector_norm(a - b, dim=-1).mean()


def temporal_smoothness(actions: th.Tensor, next_actions: th.Tensor) -> th.Tensor:
    """L_T = D(pi(s_t), pi(s_{t+1}))."""
    return _distance(actions, next_actions)


def spatial_smoothness(actor: Callable[[th.Tensor], th.Tensor], observations: th.Tensor, actions: th.Tensor, sigma: float) -> th.Tensor:
    """L_S = D(pi(s_t), pi(s_bar)), s_bar ~ N(s_t, sigma): the **observation** is perturbed
    (the released code perturbs the action, which makes the term inert)."""
    return _distance(actions, actor(observations + sigma * th.randn_like(observations)))


def magnitude(actions: th.Tensor, nominal_action: th.Tensor) -> th.Tensor:
    """L_M = D(pi(s_t), a_bar) toward the nominal action a_bar (paper eq. L_M)."""
    return _distance(actions, nominal_action)
