#!/usr/bin/env python
"""The authors' released CTDE actors flown through this project's protocol, as the reproduction's runs are.

Yu & Lee published their code and trained actors in the gym-rotor repository,
https://github.com/fdcl-gwu/gym-rotor. The ACC 2024 paper's code is its branch ``ACC24`` (its
``main`` is a later code base); that branch's ``models/`` folder holds the CTDE pair flown here,
actor weights only (PyTorch state dicts), seed 789:
``CTDE_2180.0k_steps_agent_0_solved_789.pth`` (the translation agent) and
``CTDE_1440.0k_steps_agent_1_solved_789.pth`` (the yaw agent). Get them and fly them:

    git clone --branch ACC24 https://github.com/fdcl-gwu/gym-rotor
    python benchmarks/released_actor.py gym-rotor/models --presets realistic matched --json released.json

The record holds one row per physics, PyBullet preset and psi0 (the protocol's
:class:`~sb3_quadmarl.evaluation.protocol.ProtocolRow`), as in
``docs/results/released_actor/protocol.json``, which this command writes with
``--json docs/results/released_actor/protocol.json``, and each file's sha256, which tells the
released files (``348c26ca...`` and ``e7233c3c...``, in the order above) from others of the same
layout. ``--presets`` with no preset flies the ODE env alone; ``--n-starts`` flies fewer starts.

The actors see their own observation layout (gym-rotor ``utils/trajectory_generation.py``,
``get_error_state``) built from this env's observation: o1 = (e_x / 1 m, e_v / 2 m/s, b3,
(W1 b1 + W2 b2) / pi, e_Ix), o2 = (b1, W3 / pi, e_b1 / pi, e_Ib1), with integrals of their own
(leak 0.1 /s, over 10, as their evaluation keeps them). Their commands are in N and N m (thrust
through their affine map, tau and M3 as they are); this env's mixer then enforces the per-motor
limits that their training env does not (it clips only the total thrust), so M3 is capped at
0.258 N m here.
"""

from __future__ import annotations

import argparse
import json
import math
import hashlib
import pickle
import sys
import time
from pathlib import Path

import numpy as np
import torch as th

from sb3_quadmarl.envs.config import QuadrotorEnvConfig
from sb3_quadmarl.envs.observations import decode_physical
from sb3_quadmarl.envs.tasks import MARLTask
from sb3_quadmarl.evaluation.protocol import ProtocolConfig, run_protocol

CTDE_FILES = ("CTDE_2180.0k_steps_agent_0_solved_789.pth", "CTDE_1440.0k_steps_agent_1_solved_789.pth")  # translation, yaw
ACTOR_SHAPES = ((15, 4), (6, 1))  # (observation, action) sizes of the translation and yaw actors
# gym-rotor's observation scales and integrals (args_parse.py, trajectory_generation.py)
X_LIM, V_LIM, W_LIM, I_LIM, LEAK = 1.0, 2.0, math.pi, 10.0, 0.1


def models_folder(path: Path) -> Path:
    """The folder holding :data:`CTDE_FILES`: ``path`` itself, or ``path/models`` (a gym-rotor clone)."""
    if not path.exists():
        raise ValueError(f"{path} does not exist; give the models/ folder of a gym-rotor clone at branch ACC24")
    if not path.is_dir():
        raise ValueError(f"{path} is not a folder; give the models/ folder of a gym-rotor clone at branch ACC24")
    if not (path / CTDE_FILES[0]).exists() and (path / "models" / CTDE_FILES[0]).exists():
        return path / "models"
    return path


def read_weights(models: Path) -> list[dict[str, th.Tensor]]:
    """The two CTDE actors' state dicts (translation, yaw) from the folder ``models`` (or a clone
    holding ``models/``), each checked to be gym-rotor's fc1-fc2-fc3 actor of its agent's sizes;
    ``ValueError`` naming the file and what is wrong otherwise."""
    folder = models_folder(Path(models))
    out = []
    for name, (n_obs, n_act) in zip(CTDE_FILES, ACTOR_SHAPES):
        path = folder / name
        if not path.is_file():
            raise ValueError(f"{path} does not exist: {folder} is not the models/ folder of gym-rotor's branch ACC24 "
                             "(git clone --branch ACC24 https://github.com/fdcl-gwu/gym-rotor)")
        try:
            state = th.load(path, map_location="cpu", weights_only=True)
        except (RuntimeError, pickle.UnpicklingError, EOFError, OSError) as exc:
            raise ValueError(f"{path} is not a PyTorch state dict: {exc}") from exc
        shapes = {k: tuple(v.shape) for k, v in state.items()} if isinstance(state, dict) else {}
        try:
            (h1, i1), (h2, i2), (o3, i3) = (shapes[f"fc{i}.weight"] for i in (1, 2, 3))
            fits = (i1, o3, i2, i3) == (n_obs, n_act, h1, h2) and all(shapes[f"fc{i}.bias"] == (n,) for i, n in ((1, h1), (2, h2), (3, o3)))
        except (KeyError, ValueError):
            fits = False
        if not fits:
            raise ValueError(f"{path} is not a gym-rotor actor (fc1, fc2, fc3) with {n_obs} inputs and {n_act} outputs; its tensors: {shapes}")
        out.append(state)
    return out


def sha256(path: Path) -> str:
    """The hex sha256 of the file at ``path``."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def actor_net(state_dict: dict[str, th.Tensor]) -> th.nn.Sequential:
    """gym-rotor's actor, fc1 -> ReLU -> fc2 -> ReLU -> fc3 -> tanh, with ``state_dict`` loaded."""
    w1, w2, w3 = (state_dict[f"fc{i}.weight"] for i in (1, 2, 3))
    net = th.nn.Sequential(th.nn.Linear(w1.shape[1], w1.shape[0]), th.nn.ReLU(), th.nn.Linear(w2.shape[1], w2.shape[0]), th.nn.ReLU(),
                           th.nn.Linear(w3.shape[1], w3.shape[0]), th.nn.Tanh())
    net.load_state_dict({f"{k}.{p}": state_dict[f"fc{i}.{p}"] for k, i in ((0, 1), (2, 2), (4, 3)) for p in ("weight", "bias")})
    return net.double().eval()


class ReleasedCTDE:
    """The released CTDE pair as a predictor for this env's MARL observation (SB3's ``predict``).

    :param weights: the translation and yaw actors' state dicts (:func:`read_weights`).
    :param config: the env's configuration (its observation scales, its vehicle's motor range).
    """

    def __init__(self, weights: list[dict[str, th.Tensor]], config: QuadrotorEnvConfig | None = None) -> None:
        self.config = config or QuadrotorEnvConfig()
        self.task = MARLTask(self.config)
        self.translation, self.yaw = (actor_net(w) for w in weights)
        self.I_x = self.I_b1 = self.integrand_x = self.integrand_b1 = None

    def _integrate(self, e_x: np.ndarray, e_b1: np.ndarray, episode_start: np.ndarray, dt: float) -> None:
        """Their evaluation's integrals (trapezoid of -leak I + e over one step, before acting), zeroed at each start."""
        n = len(e_x)
        if self.I_x is None or len(self.I_x) != n:
            self.I_x, self.integrand_x, self.I_b1, self.integrand_b1 = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n), np.zeros(n)
        for a in (self.I_x, self.integrand_x, self.I_b1, self.integrand_b1):
            a[episode_start] = 0.0
        new_x, new_b1 = -LEAK * self.I_x + e_x, -LEAK * self.I_b1 + e_b1
        self.I_x += (self.integrand_x + new_x) * dt / 2.0
        self.I_b1 += (self.integrand_b1 + new_b1) * dt / 2.0
        self.integrand_x, self.integrand_b1 = new_x, new_b1

    def observations(self, obs: np.ndarray, episode_start: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Their o1 (15) and o2 (6) for a batch of this env's observations (N, obs_dim), after one step of
        their integrals (zeroed first where ``episode_start``)."""
        n = len(obs)
        s = decode_physical(obs, self.task.layouts)
        b1, b2, b3, W = s["b1"], s["b2"], s["b3"], s["W"]
        b1c = np.array([1.0, 0.0, 0.0]) - b3[:, :1] * b3  # -hat(b3)^2 b1d, b1d = e1 in the goal frame
        b1c /= np.linalg.norm(b1c, axis=1, keepdims=True)
        angle = np.arccos(np.clip(np.einsum("ij,ij->i", b1c, b1), -1.0, 1.0))
        e_b1 = np.where(np.cross(b1c, b1)[:, 2] < 0.0, -angle, angle)  # their sign: (b1c x b1) . e3
        starts = np.ones(n, dtype=bool) if episode_start is None or self.I_x is None else np.asarray(episode_start, dtype=bool)
        self._integrate(s["e_x"], e_b1, starts, self.config.dt)
        o1 = np.concatenate([s["e_x"] / X_LIM, s["e_v"] / V_LIM, b3, (W[:, :1] * b1 + W[:, 1:2] * b2) / W_LIM,
                             np.clip(self.I_x / I_LIM, -1.0, 1.0)], axis=1)
        o2 = np.concatenate([b1, W[:, 2:3] / W_LIM, e_b1[:, None] / math.pi, np.clip(self.I_b1[:, None] / I_LIM, -1.0, 1.0)], axis=1)
        return o1, o2

    def predict(self, observation: np.ndarray, state=None, episode_start=None, deterministic: bool = True):
        o1, o2 = self.observations(np.asarray(observation, dtype=np.float64).reshape(-1, self.task.obs_dim), episode_start)
        with th.no_grad():
            a1, a2 = self.translation(th.from_numpy(o1)).numpy(), self.yaw(th.from_numpy(o2)).numpy()
        # their thrust map, f = 4 (avrg + scale a_f) over [T_min, T_max], is this env's: a_f passes as it is
        physical = np.concatenate([np.zeros((len(a1), 1)), a1[:, 1:4], a2[:, :1]], axis=1)  # tau, M3 [N m] as they are
        action = self.task.physical_to_action(physical)
        action[:, 0] = a1[:, 0]
        action = np.clip(action, -1.0, 1.0).astype(np.float32)
        return (action[0] if np.ndim(observation) == 1 else action), None


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("models", type=Path,
                   help="the folder holding the two CTDE .pth files: models/ of a gym-rotor clone at branch ACC24 (or the clone itself)")
    p.add_argument("--n-starts", type=int, default=100, help="protocol starts per psi0 (the protocol's: 100)")
    p.add_argument("--presets", nargs="*", choices=["realistic", "matched"], default=["realistic"],
                   help="PyBullet gap presets flown after the ODE env (the reproduction's condition is realistic); none: the ODE env alone")
    p.add_argument("--json", type=Path, default=None, help="write the record (command, files, rows) here; refused if it exists")
    args = p.parse_args(argv)
    if args.n_starts < 1:
        p.error(f"--n-starts must be >= 1, got {args.n_starts}")
    if args.json is not None and args.json.exists():
        p.error(f"{args.json} exists; remove it first")
    try:
        weights = read_weights(args.models)
    except ValueError as exc:
        p.error(str(exc))
    folder = models_folder(args.models)
    th.set_num_threads(1)
    policy = ReleasedCTDE(weights)
    config = ProtocolConfig(n_starts=args.n_starts)
    rows = []
    for physics, preset in [("ode", None)] + [("pybullet", preset) for preset in args.presets]:
        kwargs = {"physics": physics}
        if preset is not None:  # realistic: the reproduction's PyBullet condition (sb3_quadmarl/experiments/runs.py)
            kwargs["physics_kwargs"] = {"preset": preset, "seed": 0}
        t0 = time.perf_counter()
        for row in run_protocol(policy, "marl", config, env_kwargs=kwargs):
            rows.append({"physics": physics, "preset": preset, **row.to_dict()})
            print(f"{physics:8s} {preset or '':10s} psi0 {row.yaw0_deg:5.1f}: e_x {row.ex_cm:6.2f} cm, e_b1 {row.eb1_deg:6.2f} deg, crashes {row.crashes}/{row.n_starts}, "
                  f"final {row.ex_final_cm} cm / {row.eb1_final_deg} deg", flush=True)
        print(f"  ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        meta = {"command": "python " + " ".join([Path(sys.argv[0]).as_posix(), *(argv if argv is not None else sys.argv[1:])]),
                "actors": [f"models/{name}" for name in CTDE_FILES], "sha256": {name: sha256(folder / name) for name in CTDE_FILES}, "date": time.strftime("%Y-%m-%d")}
        args.json.write_text(json.dumps({**meta, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
