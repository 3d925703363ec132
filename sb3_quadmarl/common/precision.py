"""Mixed precision whose critic output layers stay fp32 (the hidden layers keep bf16)."""

from __future__ import annotations

from contextlib import nullcontext

import torch as th
from torch import nn

from sb3_quadmarl import validation


def fp32_output(x: th.Tensor) -> th.autocast | nullcontext:
    """A context that switches autocast off for the output layer, where it is on."""
    device = x.device.type
    return th.autocast(device_type=device, enabled=False) if th.is_autocast_enabled(device) else nullcontext()


class Fp32Linear(nn.Linear):
    """``nn.Linear`` that computes in fp32 even under autocast (the same parameters and state
    dict), plus a constant ``offset``."""

    offset: float = 0.0

    def forward(self, x: th.Tensor) -> th.Tensor:
        with fp32_output(x):
            y = super().forward(x.float())
        return y + self.offset if self.offset else y


def with_fp32_output(net: nn.Sequential, q_offset: float = 0.0) -> nn.Sequential:
    """``net`` with its last ``nn.Linear`` turned into an :class:`Fp32Linear` in place.

    :param net: the network.
    :param q_offset: a constant added to the output outside the weights: neither trained nor
        weight-decayed, so a critic fits Q - q_offset.
    """
    last = max(i for i, m in enumerate(net) if isinstance(m, nn.Linear))
    net[last].__class__ = Fp32Linear
    net[last].offset = float(q_offset)
    return net


def check_q_offset(q_offset: float | list[float], n_agents: int | None = None) -> float | list[float]:
    """``q_offset`` as a float, or with ``n_agents`` also as a list of one per agent; a
    ``ValueError`` naming it otherwise."""
    if n_agents is not None and isinstance(q_offset, (list, tuple)):
        if len(q_offset) != n_agents:
            raise ValueError(f"q_offset must be one number or one per agent ({n_agents}), got {list(q_offset)!r}")
        return [check_q_offset(v) for v in q_offset]
    validation.Range().check(q_offset, "q_offset", "policy option")
    return float(q_offset)
