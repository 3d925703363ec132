"""What a MARL model's yaw actor commands over the heading error, at rest and level.

The yaw agent observes o2 = (b1, e_W3, e_b1, e_Ib1) (paper, DTDE structure, with the heading error
fields). Here b1 = (cos psi, sin psi, 0) in the goal frame, e_b1 = psi, e_W3 = e_Ib1 = 0, for psi
over [-180, 180] deg, and the table gives M3 (the action in [-1, 1]) and, for an equivariant yaw
actor (``equivariant_actor``), its plain network's output pi(o) before the group average. Where
pi(o) and pi(g o) both sit at the same tanh bound, the output average is exactly 0 and passes no
gradient: a heading the actor cannot leave. |dM3/dtheta|, the norm of M3's gradient in the yaw
actor's weights, says how far the actor loss can move M3 at each heading: near 0 wherever the
squash saturates, whichever side of the mean it is on (``equivariant_average``).

    python benchmarks/yaw_sweep.py RUN_DIR [RUN_DIR ...] --which final --json out.json
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch as th

from steady_state import MODELS, load_run, write_rows
from sb3_quadmarl.common.equivariance import GroupAveragedNet
from sb3_quadmarl.envs.observation_builder import yaw_layout
from sb3_quadmarl.matd3.policies import MultiAgentActor


def _grad_norms(yaw: th.nn.Module, obs: th.Tensor) -> np.ndarray:
    """|dM3/dtheta| at each observation: how far the actor loss can move M3 there (0 where the
    squash is saturated, or where an output average cancels two saturated images)."""
    params = [p for p in yaw.parameters() if p.requires_grad]
    norms = []
    for o in obs:
        grads = th.autograd.grad(yaw(o[None])[0, 0], params, allow_unused=True)
        norms.append(float(th.sqrt(sum((g ** 2).sum() for g in grads if g is not None))))
    return np.asarray(norms)


def yaw_sweep(model, step_deg: float = 15.0) -> dict:
    """M3 over psi for ``model``'s yaw agent (the last agent of a MATD3 actor), and the plain net's output."""
    layout = yaw_layout(heading_error_obs=True)
    actor = getattr(model, "actor", None)
    if not isinstance(actor, MultiAgentActor) or actor.obs_slices[-1][1] - actor.obs_slices[-1][0] != layout.size:
        raise ValueError(f"yaw_sweep needs a MARL model whose yaw agent observes {[name for name, _ in layout.fields]}, "
                         f"got a {type(model).__name__}")
    yaw = actor.agents[-1]
    deg = np.arange(-180.0, 180.0 + step_deg / 2, step_deg)
    psi = np.deg2rad(deg)
    inside = (deg != 0.0) & (np.abs(deg) < 180.0)
    fields = layout.slices()  # e_W3 and e_Ib1 stay 0
    obs = np.zeros((len(psi), layout.size))
    obs[:, fields["b1"]] = np.stack([np.cos(psi), np.sin(psi), np.zeros_like(psi)], axis=1)
    obs[:, fields["e_b1"]] = psi[:, None] / np.pi
    obs = th.as_tensor(obs, dtype=th.float32)
    with th.no_grad():
        m3 = yaw(obs)[:, 0].numpy()
        plain = yaw.net(obs)[:, 0].numpy() if isinstance(yaw, GroupAveragedNet) else m3
    return {"psi_deg": deg.tolist(), "M3": m3.round(4).tolist(), "plain_net": plain.round(4).tolist(),
            "grad_norm": _grad_norms(yaw, obs).round(6).tolist(),
            "equivariant": isinstance(yaw, GroupAveragedNet), "average": getattr(yaw, "average", None),
            # off the goal and short of the far side, where the mirror maps the heading onto itself
            "still_fraction": float(np.mean(np.abs(m3[inside]) < 0.01)),
            "turns_toward_goal": float(np.mean(np.sign(m3[inside]) == -np.sign(psi[inside])))}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--which", choices=MODELS, default="final")
    p.add_argument("--step-deg", type=float, default=15.0)
    p.add_argument("--json", type=Path)
    args = p.parse_args()
    rows = []
    for run_dir in args.runs:
        row = {"run": str(run_dir), "which": args.which, **yaw_sweep(load_run(run_dir, args.which).model, args.step_deg)}
        rows.append(row)
        print(f"{run_dir}: M3 turns toward the goal at {100 * row['turns_toward_goal']:.0f} % of headings, |M3| < 0.01 at {100 * row['still_fraction']:.0f} % (0 < |psi| < 180 deg)")
        print("  psi  ", " ".join(f"{d:5.0f}" for d in row["psi_deg"]))
        print("  M3   ", " ".join(f"{v:5.2f}" for v in row["M3"]))
        if row["equivariant"]:
            print("  plain", " ".join(f"{v:5.2f}" for v in row["plain_net"]))
        print("  |dM3/dtheta|", " ".join(f"{v:.0e}" for v in row["grad_norm"]))
    write_rows(args.json, rows)


if __name__ == "__main__":
    main()
