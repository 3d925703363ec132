"""Mixed precision that keeps the critic's value resolution.

Under bf16 autocast a layer's output has 8 significant bits: near the goal the critics sit at
Q ~ 60-100, where one bf16 step is 0.25-0.5, while holding a 5 cm offset for good instead of none
is worth about 0.16 and an action's effect on Q is a few hundredths. The TD targets and the
critic's fit are then quantized coarser than the signal the actor needs. So every critic's output
layer runs in fp32 (its input cast up, autocast off); the hidden layers keep bf16, whose relative
rounding does not grow with the value (tests/test_precision.py).
"""

from __future__ import annotations

from contextlib import nullcontext

import torch as th
from torch import nn


def fp32_output(x: th.Tensor) -> th.autocast | nullcontext:
    """A context that switches autocast off for the output layer, where it is on."""
    device = x.device.type
    if th.is_autocast_enabled(device):
        return th.autocast(device_type=device, enabled=False)
    return nullcontext()


class Fp32Linear(nn.Linear):
    """``nn.Linear`` that computes in fp32 even under autocast (the same parameters and state
    dict as the Linear it replaces, so fp32 training is unchanged bit for bit)."""

    def forward(self, x: th.Tensor) -> th.Tensor:
        with fp32_output(x):
            return super().forward(x.float())


def with_fp32_output(net: nn.Sequential) -> nn.Sequential:
    """``net`` with its last ``nn.Linear`` turned into an :class:`Fp32Linear` in place."""
    last = max(i for i, m in enumerate(net) if isinstance(m, nn.Linear))
    net[last].__class__ = Fp32Linear
    return net
