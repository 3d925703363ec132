"""How closely a critic-sized net fits a value function at the near-goal scale, with and without q_offset.

A regression stand-in for the critic near the goal: Q(x) = 92 + 0.5 sum_j tanh(x W)_j - 0.03 a (1 + x_0)
over x in [-1, 1]^D, a the last column. The structure reads a too, so dQ/da is that structure's
share (a few tenths) plus the slope; with ``--slope-only`` the structure reads x without a, and
the action's whole effect on Q is the slope, a few hundredths, as the quadrotor's near the goal.
The same ReLU net (the runs' 128 x 128 critic) and optimizer (AdamW, torch defaults, lr 3e-4) fit
it from fresh batches, once carrying the value in its weights, once with AdamW's weight decay off,
once with the value as a constant offset outside the weights (``q_offset``,
sb3_quadmarl/common/precision.py). Reported on 4096 fresh points: the mean error (bias), its rms,
the rms error of dQ/da and the share of points where dQ/da has the true sign. A fourth case
(``--cases``; not in the default three) is the project's critic head with ``critic_advantage``
(:class:`~sb3_quadmarl.matd3.policies.MultiAgentCritic`: V(x without a) + h(x) - h(x with a = 0)),
beside the plain head; ``--noise`` adds Gaussian noise to every target, as a TD target's, and
``--action-noise`` jitters the action the net reads in the fit (Q smoothed along a).

    python benchmarks/value_offset_fit.py --steps 20000 --json docs/results/precision150k/value_offset_fit.json
    python benchmarks/value_offset_fit.py --steps 20000 --slope-only --noise N --seeds 0 1 --cases "AdamW, q_offset 92" "AdamW, q_offset 92, critic_advantage" --json docs/results/critic_advantage/value_offset_fit_slope_noiseN.json   # N = 0, 0.3
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np
import torch as th
from torch import nn

from sb3_quadmarl.common.precision import with_fp32_output
from sb3_quadmarl.matd3.policies import MultiAgentCritic

CASES = {  # name: (AdamW weight decay, q_offset, critic_advantage)
    "AdamW (weight decay 0.01)": (0.01, 0.0, False),
    "Adam (weight decay 0)": (0.0, 0.0, False),
    "AdamW, q_offset 92": (0.01, 92.0, False),
    "AdamW, q_offset 92, critic_advantage": (0.01, 92.0, True),
}


def advantage_head(dim: int, width: int, q_offset: float) -> nn.Module:
    """One agent's decomposed Q-head, observation x[:, :-1] and action x[:, -1:], as a net of x."""
    obs, act = gym.spaces.Box(-1, 1, (dim - 1,), np.float32), gym.spaces.Box(-1, 1, (1,), np.float32)
    critic = MultiAgentCritic(obs, act, [(0, dim - 1)], [(0, 1)], [width, width], n_critics=1, q_offset=q_offset, advantage=[True])

    class Head(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.critic = critic

        def forward(self, x: th.Tensor) -> th.Tensor:
            return self.critic(x[:, :-1], x[:, -1:])[0, 0]

    return Head()


def fit(weight_decay: float, q_offset: float, steps: int, dim: int = 25, width: int = 128, batch: int = 256, seed: int = 0,
        advantage: bool = False, noise: float = 0.0, slope_only: bool = False, action_noise: float = 0.0) -> dict:
    features = th.randn(dim, 8, generator=th.Generator().manual_seed(0))
    if slope_only:
        features[-1] = 0.0

    def value(x: th.Tensor) -> th.Tensor:
        return 92.0 + 0.5 * th.tanh(x @ features).sum(1, keepdim=True) - 0.03 * x[:, -1:] * (1 + x[:, :1])

    th.manual_seed(seed)
    if advantage:
        net = advantage_head(dim, width, q_offset)
    else:
        net = with_fp32_output(nn.Sequential(nn.Linear(dim, width), nn.ReLU(), nn.Linear(width, width), nn.ReLU(), nn.Linear(width, 1)), q_offset)
    optimizer = th.optim.AdamW(net.parameters(), lr=3e-4, weight_decay=weight_decay)
    start = time.perf_counter()
    for _ in range(steps):
        x = th.rand(batch, dim) * 2 - 1
        target = value(x) + noise * th.randn(batch, 1) if noise else value(x)
        if action_noise:  # the net fits the target at a jittered action: Q smoothed along a
            x[:, -1:] = (x[:, -1:] + action_noise * th.randn(batch, 1)).clamp(-1, 1)
        loss = (net(x) - target).pow(2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    x = (th.rand(4096, dim) * 2 - 1).requires_grad_(True)
    q = net(x)
    dq = th.autograd.grad(q.sum(), x)[0][:, -1]
    x_true = x.detach().requires_grad_(True)
    true = value(x_true)
    dq_true = th.autograd.grad(true.sum(), x_true)[0][:, -1]
    error = (q - true).detach()
    return {
        "bias": error.mean().item(),
        "rms": error.pow(2).mean().sqrt().item(),
        "dq_da_rms_error": (dq - dq_true).pow(2).mean().sqrt().item(),
        "dq_da_sign_right": ((dq * dq_true) > 0).float().mean().item(),
        "seconds": time.perf_counter() - start,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="AdamW steps per fit")
    parser.add_argument("--noise", type=float, default=0.0, help="s.d. of Gaussian noise on every target (a TD target's)")
    parser.add_argument("--slope-only", action="store_true", help="the structure does not read the action: dQ/da is the 0.03 slope alone")
    parser.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES)[:3])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--width", type=int, default=128, help="hidden width (the runs' critics: 128)")
    parser.add_argument("--batch", type=int, default=256, help="batch size (the runs': 256)")
    parser.add_argument("--action-noise", type=float, default=0.0, help="s.d. of the jitter on the action column the net reads in the fit")
    parser.add_argument("--json", help="write the rows here")
    args = parser.parse_args()
    for flag, value in (("--noise", args.noise), ("--action-noise", args.action_noise)):
        if value < 0:
            parser.error(f"{flag} must be >= 0 (a standard deviation), got {value}")
    th.set_num_threads(1)
    rows = []
    for name, seed in ((name, seed) for seed in args.seeds for name in args.cases):
        weight_decay, q_offset, advantage = CASES[name]
        row = {"case": name, "steps": args.steps, "noise": args.noise, "slope_only": args.slope_only, "seed": seed,
               "width": args.width, "batch": args.batch, "action_noise": args.action_noise,
               **fit(weight_decay, q_offset, args.steps, seed=seed, advantage=advantage, noise=args.noise, slope_only=args.slope_only,
                     width=args.width, batch=args.batch, action_noise=args.action_noise)}
        print(json.dumps(row), flush=True)
        rows.append(row)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
