"""Optimizer defaults: the fused AdamW kernel where torch has it."""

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
    """``optimizer_kwargs`` as given, or ``{"fused": True}`` for our default AdamW when torch can:
    one kernel per step instead of a dozen passes over the parameters (the same update rule).
    Any other optimizer (SB3's Adam included) is left exactly as SB3 builds it."""
    if optimizer_kwargs is not None or optimizer_class is not th.optim.AdamW:
        return optimizer_kwargs
    return {"fused": True} if _fused_supported(optimizer_class, device) else None


class frozen:
    """Switch off gradients of a module's parameters for a block: the actor update reads the
    critic but must not train it, so its weight gradients need not be computed at all."""

    def __init__(self, module: th.nn.Module) -> None:
        self.params = [p for p in module.parameters() if p.requires_grad]

    def __enter__(self) -> None:
        for p in self.params:
            p.requires_grad_(False)

    def __exit__(self, *exc: Any) -> None:
        for p in self.params:
            p.requires_grad_(True)


class CachedTrainingMode:
    """Mixin for TD3 policies: SB3's loop calls ``set_training_mode`` twice per env step (eval for
    the rollout, train for the update), and each call walks every submodule recursively. Set
    the same ``training`` flags from a flat list instead (none of our modules overrides
    ``train()``, so the result is identical)."""

    def set_training_mode(self, mode: bool) -> None:
        modules = self.__dict__.get("_mode_modules")
        if modules is None:
            modules = [*self.actor.modules(), *self.critic.modules()]
            overriding = [m for m in modules if type(m).train is not th.nn.Module.train]
            if overriding:  # a module with its own train(): take SB3's walk
                return super().set_training_mode(mode)
            self.__dict__["_mode_modules"] = modules
        for m in modules:
            m.training = mode
        self.training = mode


def clip_grad_norm(grads: list[th.Tensor], max_norm: float) -> None:
    """``torch.nn.utils.clip_grad_norm_`` on these gradients, skipping the scaling pass when its
    factor would be 1 (the usual case with the paper's bound of 100): the same result."""
    if not grads:
        return
    total = th.nn.utils.get_total_norm(grads)
    coef = max_norm / (total + 1e-6)
    if coef.item() < 1.0:
        for g in grads:
            g.mul_(coef)
