#!/usr/bin/env python
"""A screen for critic options on the quadrotor's own data: fit a fresh critic offline to a run's
replay buffer, its actor frozen, and compare the fitted yaw critic's dQ/dM3 mid-turn with the true one.

The recipe's yaw critic points the actor the wrong way mid-turn about half the time (docs/results.md,
twenty-fifth sitting); a training run per critic option costs 0.5 CPU h a seed, and the regression
stand-in (``value_offset_fit.py``) has a fifth of the real critic's slope error. This takes a
checkpointed MATD3 run (``<run>/checkpoint`` with its ``replay_buffer.pkl``), and for each ``--cases``
option and ``--seeds`` seed builds a fresh critic with that option (or sets an option of the TD
step, ``slope_penalty_<w>``: ``critic_action_penalty`` w on the yaw critic), then takes ``--updates`` critic
updates of the run's own TD step (its batch hook, n-step targets, twin minimum, target smoothing;
the Polyak target every ``policy_delay`` updates) on the buffer. The actor and its target are the
checkpoint's actor, frozen: the critic evaluates that one policy (policy evaluation, no actor updates).

The truth is the policy's own return: flown from the protocol's ``--yaw0`` (150 deg) starts, at each of
``--along`` times the true dQ1/dM3 is a central difference over rollouts
(``steady_state.rollout_action_gradient``, computed once and shared by every case); each fitted critic's
dQ1/dM3 is read at the same states and actions, with the drive (c(o) - c(g o)) / 2 that the
recipe's equivariant yaw actor follows (``steady_state.mirror_drive``). Reported per case and seed, for
both: the share of points with the true sign, the median |dQ/dM3| (true: the same points' median) and
the rms error, beside the same numbers for the checkpoint's own (online-trained) critic.

What it cannot show: the points' true dQ/dM3 all share one sign (turn harder), so a fit's share of
right signs is close to one draw per time, and a frozen policy's data are not the data a run with the
option would collect. ``slope_penalty_1`` scored a drive rms 2-8x below the plain fits' offline, and
trained online its drive pointed the wrong way at 77 % of the points (docs/results.md, twenty-seventh
sitting): a good screen score is needed for a training run, not sufficient.

    python benchmarks/critic_refit.py R/arm/ctde_seed2 --updates 30000 --seeds 0 1 \\
        --cases plain layer_norm_yaw --json docs/results/critic_refit/refit.json
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from pathlib import Path

import numpy as np
import torch as th
from stable_baselines3.common.utils import polyak_update

from sb3_quadmarl.experiments.runs import CHECKPOINT
from sb3_quadmarl.resume import BUFFER, MODEL
from steady_state import Run, actor, agent_q, fly, gradients_at, load_run, mirror_drive

YAW_AGENT, M3 = 1, 4
CASES = {  # name: (policy attributes of the fresh critic, model attributes, batch-size factor, learning-rate factor, mirror-invariant)
    "plain": ({}, {}, 1, 1.0, False),
    "layer_norm_yaw": ({"critic_layer_norm": [False, True]}, {}, 1, 1.0, False),
    "layer_norm_all": ({"critic_layer_norm": [True, True]}, {}, 1, 1.0, False),
    "batch_x2": ({}, {}, 2, 1.0, False),
    "lr_half": ({}, {}, 1, 0.5, False),
    "invariant": ({}, {}, 1, 1.0, True),
    **{f"slope_penalty_{w:g}": ({}, {"critic_action_penalty": [0.0, w]}, 1, 1.0, False) for w in (0.1, 1.0)},
}


class InvariantCritic(th.nn.Module):
    """A critic made exactly invariant under the mirror g that holds for every agent, as the true Q
    is: (Q(o, a) + Q(g o, g a)) / 2 for every head (this screen's case ``invariant``, not a
    policy option). Its dQ/dM3 is then its own drive (``steady_state.mirror_drive``)."""

    def __init__(self, critic: th.nn.Module, mirror) -> None:
        super().__init__()
        self.inner, self.mirror, self.n_critics = critic, mirror, critic.n_critics

    def forward(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        return (self.inner(obs, actions) + self.inner(self.mirror.obs(obs), self.mirror.action(actions))) / 2

    def agent_grads(self) -> list[list[th.Tensor]]:
        return self.inner.agent_grads()

    def set_training_mode(self, mode: bool) -> None:
        self.train(mode)


def true_points(run: Run, times: list[float], n_starts: int) -> list[dict]:
    """The true dQ1/dM3 at the flight's states (every start that stays up, at each time), with
    those states and the actor's actions there."""
    points = []
    for t in times:
        g = gradients_at(run, t, range(n_starts), agent=YAW_AGENT, dims=(M3,))
        _, obs, _, _ = fly(run, n_starts, t)
        kept = [r["start"] for r in g]
        for r, o in zip(g, obs[kept]):
            points.append({"seconds": t, "start": r["start"], "eb1_deg": r["eb1_deg"], "true": float(r["true"][0]), "obs": o})
    for p in points:
        p["action"] = actor(run.model, p["obs"][None])[0]
    return points


def critic_gradients(model, points: list[dict]) -> tuple[np.ndarray, np.ndarray | None]:
    """The model's critic's dQ1/dM3 at every point's state and action, and the drive an
    equivariant yaw actor follows there (``steady_state.mirror_drive``; None without a mirror)."""
    obs, act = np.stack([p["obs"] for p in points]), np.stack([p["action"] for p in points])
    drive = mirror_drive(model, obs, act).get("drive_dq_dM3")
    return agent_q(model, obs, act, agent=YAW_AGENT)[1][:, M3], None if drive is None else np.array(drive)


def scores(gradients: tuple[np.ndarray, np.ndarray | None], true_g: np.ndarray) -> dict:
    """Share of points with the true sign, median |dQ/dM3| and the rms error against the truth,
    of the critic's dQ1/dM3 and of the drive."""
    out = {}
    for prefix, g in zip(("", "drive_"), gradients):
        if g is not None:
            out.update({f"{prefix}sign_agrees": float(np.mean(np.sign(g) == np.sign(true_g))), f"{prefix}median_abs": float(np.median(np.abs(g))),
                        f"{prefix}rms_error": float(np.sqrt(np.mean((g - true_g) ** 2)))})
    return out


def fresh_critic(model, attributes: dict, seed: int, invariant: bool = False) -> None:
    """Replace the model's critic and target by a fresh pair built with ``attributes`` set on the
    policy (its other critic options kept), with a new optimizer of the policy's class at the run's learning rate;
    with ``invariant``, both wrapped in :class:`InvariantCritic`."""
    policy = model.policy
    lr = policy.critic.optimizer.param_groups[0]["lr"]  # the run's rate where it stopped
    for name, value in attributes.items():
        setattr(policy, name, value)
    th.manual_seed(seed)
    policy.critic = policy.make_critic()
    policy.critic_target = policy.make_critic()
    policy.critic_target.load_state_dict(policy.critic.state_dict())
    if invariant:
        policy.critic, policy.critic_target = (InvariantCritic(c, model._joint_mirrors[0]) for c in (policy.critic, policy.critic_target))
    policy.critic.optimizer = policy.optimizer_class(policy.critic.parameters(), lr=lr, **policy.optimizer_kwargs)
    policy.set_training_mode(True)
    policy.critic_target.set_training_mode(False)
    model._create_aliases()


def fit(model, updates: int, batch_size: int, lr_factor: float, seed: int) -> float:
    """``updates`` TD updates of the model's critic on its replay buffer, its actor frozen: the
    final loss."""
    model.actor_target.load_state_dict(model.actor.state_dict())  # evaluate the frozen actor itself
    for group in model.critic.optimizer.param_groups:
        group["lr"] *= lr_factor
    th.manual_seed(seed)
    np.random.seed(seed)
    for i in range(1, updates + 1):
        batch = model._prepare_batch(model.replay_buffer.sample(batch_size))
        with model._autocast():
            loss, _ = model._critic_loss(batch)
        model._optimize(model.critic, loss.float())
        if i % model.policy_delay == 0:
            polyak_update(model.critic.parameters(), model.critic_target.parameters(), model.tau)
    return loss.item()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", type=Path, help="a MATD3 run folder of benchmarks/reproduce.py with a checkpoint and its replay buffer")
    p.add_argument("--cases", nargs="+", default=["plain", "layer_norm_yaw"], choices=sorted(CASES))
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--updates", type=int, default=30000)
    p.add_argument("--yaw0", type=float, default=150.0, help="the protocol's initial heading error [deg] to fly from")
    p.add_argument("--along", type=float, nargs="+", default=[0.3, 0.6, 0.9, 1.2], help="flight times of the points [s]")
    p.add_argument("--starts", type=int, default=8)
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args()
    if args.updates < 1:
        p.error(f"--updates must be >= 1, got {args.updates}")
    if args.starts < 1:
        p.error(f"--starts must be >= 1, got {args.starts}")
    if min(args.along) <= 0:
        p.error(f"--along times must be > 0 s, got {args.along}")
    buffer = args.run_dir / CHECKPOINT / BUFFER
    if not buffer.exists():
        p.error(f"no replay buffer at {buffer}: the run must be checkpointed with its buffer")
    th.set_num_threads(1)
    base = load_run(args.run_dir, "final")
    if base.task != "marl":
        p.error(f"{args.run_dir} is a {base.task} run: the screen reads a MATD3 yaw critic")
    model_path = args.run_dir / CHECKPOINT / MODEL
    base.model = type(base.model).load(model_path, device="cpu")  # the checkpoint's actor, which the fits evaluate, even beside a final model
    base.yaw0_deg = args.yaw0
    points = true_points(base, args.along, args.starts)
    true_g = np.array([q["true"] for q in points])
    rows = [{"case": "checkpoint", "seed": None, **scores(critic_gradients(base.model, points), true_g)}]
    print(json.dumps(rows[-1]), flush=True)
    for case in args.cases:
        attributes, model_attributes, batch_factor, lr_factor, invariant = CASES[case]
        for seed in args.seeds:
            model = type(base.model).load(model_path, device="cpu")
            model.load_replay_buffer(buffer)
            fresh_critic(model, copy.deepcopy(attributes), seed, invariant)
            for name, value in model_attributes.items():  # options of the TD step itself
                setattr(model, name, copy.deepcopy(value))
            start = time.process_time()
            loss = fit(model, args.updates, batch_factor * model.batch_size, lr_factor, seed)
            rows.append({"case": case, "seed": seed, "updates": args.updates, "final_loss": loss,
                         "cpu_s": round(time.process_time() - start, 1), **scores(critic_gradients(model, points), true_g)})
            print(json.dumps(rows[-1]), flush=True)
    out = {"run": str(args.run_dir), "yaw0_deg": args.yaw0, "along": args.along,
           "points": [{k: v for k, v in q.items() if k not in ("obs", "action")} for q in points],
           "true_median_abs": float(np.median(np.abs(true_g))), "rows": rows}
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
