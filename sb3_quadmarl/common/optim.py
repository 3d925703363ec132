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
