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

from sb3_quadmarl import validation


def fp32_output(x: th.Tensor) -> th.autocast | nullcontext:
    """A context that switches autocast off for the output layer, where it is on."""
    device = x.device.type
    if th.is_autocast_enabled(device):
        return th.autocast(device_type=device, enabled=False)
    return nullcontext()


class Fp32Linear(nn.Linear):
    """``nn.Linear`` that computes in fp32 even under autocast (the same parameters and state
    dict as the Linear it replaces, so fp32 training is unchanged bit for bit), plus a constant
    ``offset`` (0 unless :func:`with_fp32_output` sets one; see ``q_offset`` there)."""

    offset: float = 0.0

    def forward(self, x: th.Tensor) -> th.Tensor:
        with fp32_output(x):
            y = super().forward(x.float())
        return y + self.offset if self.offset else y


def with_fp32_output(net: nn.Sequential, q_offset: float = 0.0) -> nn.Sequential:
    """``net`` with its last ``nn.Linear`` turned into an :class:`Fp32Linear` in place.

    :param q_offset: a constant added to the output, outside the weights: neither trained nor
        weight-decayed. A critic then fits Q - q_offset, which stays small near the goal where
        Q ~ 90-100, instead of carrying that level in its weights; with an offset near that value
        the same network fits a value function at that scale several times more closely
        (tests/test_precision.py, benchmarks/value_offset_fit.py).
    """
    last = max(i for i, m in enumerate(net) if isinstance(m, nn.Linear))
    net[last].__class__ = Fp32Linear
    net[last].offset = float(q_offset)
    return net


def check_q_offset(q_offset: float | list[float], n_agents: int | None = None) -> float | list[float]:
    """``q_offset`` (in Q's units) as a float, or with ``n_agents`` also as a list of one per agent;
    ``ValueError`` naming it unless it is finite numbers of that count."""
    if n_agents is not None and isinstance(q_offset, (list, tuple)):
        if len(q_offset) != n_agents:
            raise ValueError(f"q_offset must be one number or one per agent ({n_agents}), got {list(q_offset)!r}")
        return [check_q_offset(v) for v in q_offset]
    validation.Range().check(q_offset, "q_offset", "policy option")
    return float(q_offset)
