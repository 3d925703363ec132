"""Optimizer utilities: fused AdamW, frozen parameters, training-mode switches, gradient clipping."""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import torch as th


@lru_cache(maxsize=None)
def _fused_supported(optimizer_class: type, device: str) -> bool:
    try:
        optimizer_class([th.nn.Parameter(th.zeros(1, device=device))], fused=True)
    except (RuntimeError, TypeError, ValueError):
        return False
    return True


def optimizer_defaults(optimizer_class: type[th.optim.Optimizer], optimizer_kwargs: dict[str, Any] | None, device: str = "cpu") -> dict[str, Any] | None:
    """``optimizer_kwargs`` as given, or ``{"fused": True}`` for AdamW where torch can (the same
    update rule in one kernel); any other optimizer is left as SB3 builds it."""
    if optimizer_kwargs is not None or optimizer_class is not th.optim.AdamW:
        return optimizer_kwargs
    return {"fused": True} if _fused_supported(optimizer_class, device) else None


class frozen:
    """Switch off gradients of a module's parameters for a block (the actor update reads the
    critic but does not train it)."""

    def __init__(self, module: th.nn.Module) -> None:
        self.params = [p for p in module.parameters() if p.requires_grad]

    def __enter__(self) -> None:
        for p in self.params:
            p.requires_grad_(False)

    def __exit__(self, *exc: Any) -> None:
        for p in self.params:
            p.requires_grad_(True)


class CachedTrainingMode:
    """Mixin for TD3 policies: ``set_training_mode`` sets the ``training`` flags from a flat list
    of the actor's and critic's modules instead of walking them (SB3's walk where a module has
    its own ``train()``)."""

    def set_training_mode(self, mode: bool) -> None:
        modules = self.__dict__.get("_mode_modules")
        if modules is None:
            modules = [*self.actor.modules(), *self.critic.modules()]
            if any(type(m).train is not th.nn.Module.train for m in modules):
                return super().set_training_mode(mode)
            self.__dict__["_mode_modules"] = modules
        for m in modules:
            m.__dict__["training"] = mode  # a plain attribute: what nn.Module.__setattr__ would store, without its checks
        self.__dict__["training"] = mode


def clip_grad_norms(groups: list[list[th.Tensor]], max_norm: float) -> None:
    """``torch.nn.utils.clip_grad_norm_`` on each group of gradients on its own, all groups' norms
    in one pass: each group scaled by min(1, max_norm / (its norm + 1e-6)) (a factor of 1 leaves
    its gradients as they are, bit for bit)."""
    groups = [g for g in groups if g]
    if not groups:
        return
    grads = [g for group in groups for g in group]
    norms = th._foreach_norm(grads)
    totals, start = [], 0
    for group in groups:  # each group's total norm, as get_total_norm computes it
        totals.append(th.linalg.vector_norm(th.stack(norms[start:start + len(group)]), 2.0))
        start += len(group)
    coefs = (max_norm / (th.stack(totals) + 1e-6)).clamp(max=1.0)
    th._foreach_mul_(grads, [coef for coef, group in zip(coefs, groups) for _ in group])
