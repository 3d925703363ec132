"""The export's ``manifest.json``: what a vehicle needs to run the exported actors, and their origin."""

from __future__ import annotations

import dataclasses
import hashlib
import math
import subprocess
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
from torch import nn

from sb3_quadmarl.deploy.actors import ActionMap
from sb3_quadmarl.deploy.sources import ExportSource
from sb3_quadmarl.dynamics.mixer import mixer_matrix
from sb3_quadmarl.envs import observation_builder
from sb3_quadmarl.envs.config import QuadrotorEnvConfig
from sb3_quadmarl.envs.tasks import QuadrotorTask

MANIFEST_VERSION = 1
MANIFEST = "manifest.json"
BUILDER_FILE = "observation_builder.py"


def jsonable(value: Any) -> Any:
    """``value`` as JSON-ready data: containers recursively, arrays as lists, classes by name,
    dataclasses as dicts, anything else by ``repr``."""
    if value is None or isinstance(value, (bool, str, int)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else repr(value)
    if isinstance(value, (np.generic, np.ndarray)):
        return jsonable(value.tolist())
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, slice):
        return [value.start, value.stop]
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, type):
        return f"{value.__module__}.{value.__qualname__}"
    if dataclasses.is_dataclass(value):
        return {f.name: jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    return repr(value)


def sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def code_version(formats_modules: tuple[str, ...] = ()) -> dict[str, str | None]:
    """The versions of sb3_quadmarl (and its git commit), torch and numpy.

    :param formats_modules: extra modules whose ``__version__`` to record (``onnx``, ...).
    """
    import torch

    import sb3_quadmarl

    try:
        out = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=Path(sb3_quadmarl.__file__).parent, capture_output=True, text=True, timeout=10)
        commit = out.stdout.strip() or None if out.returncode == 0 else None
    except (OSError, subprocess.TimeoutExpired):
        commit = None
    versions = {"sb3_quadmarl": sb3_quadmarl.__version__, "git": commit, "torch": torch.__version__, "numpy": np.__version__}
    for name in formats_modules:
        versions[name] = getattr(__import__(name), "__version__", None)
    return versions


def network_description(network: nn.Module) -> dict[str, Any]:
    """Widths and layers of an MLP, and the size of the group it is averaged over (1: none).

    :param network: an ``nn.Sequential`` of Linear layers and activations, or its group average.
    """
    group_size = getattr(network, "group_size", 1)
    network = getattr(network, "net", network)
    layers = list(network.children()) if isinstance(network, nn.Sequential) else []
    linears = [m for m in layers if isinstance(m, nn.Linear)]
    return {
        "group_average": group_size,
        "inputs": linears[0].in_features if linears else None,
        "hidden": [m.out_features for m in linears[:-1]],
        "outputs": linears[-1].out_features if linears else None,
        "layers": [type(m).__name__ for m in layers],
    }


def model_config(source: ExportSource) -> dict[str, Any]:
    """The trained model's settings: class, policy, networks, recipe, steps and seed."""
    model = source.model
    keys = ("mode", "gamma", "tau", "learning_rate", "batch_size", "policy_delay", "target_policy_noise", "target_noise_clip",
            "lambda_t", "lambda_s", "lambda_m", "lambda_sym", "mirror_batch", "critic_zoom", "agent_gamma", "equivariant_actor", "caps_sigma", "max_grad_norm", "mixed_precision", "agent_names", "seed", "num_timesteps")
    config = {"algo": source.algo, "class": jsonable(type(model)), "policy_class": jsonable(type(model.policy))}
    config.update({k: jsonable(getattr(model, k)) for k in keys if hasattr(model, k) and not callable(getattr(model, k))})
    config["policy_kwargs"] = jsonable(model.policy_kwargs)
    if source.hyperparams is not None:
        config["hyperparams"] = jsonable(source.hyperparams)
    return config


def downstream(task: QuadrotorTask, cfg: QuadrotorEnvConfig) -> dict[str, Any]:
    """What the env does with the actors' physical actions (a vehicle must do the same)."""
    p = cfg.nominal
    vehicle = {"m": p.m, "d": p.d, "J": p.J.tolist(), "c_tf": p.c_tf, "c_tw": p.c_tw, "g": p.g, "T_min": p.T_min, "T_max": p.T_max}
    out: dict[str, Any] = {"control_rate_hz": 1.0 / cfg.dt, "nominal_vehicle": vehicle}
    if task.name == "marl":
        out["steps"] = [
            "M1 = b1 . tau + J3 W2 W3, M2 = b2 . tau - J3 W3 W1 (b1, b2: columns of G^T R; tau in the goal frame; W: body rate; J3 nominal)",
            "(f, M1, M2, M3) -> motor thrusts by the mixer with per-motor limits, |M1|, |M2| first, then f, then M3 "
            "(sb3_quadmarl.dynamics.mixer.allocate_thrusts)",
            "each motor command clipped to [T_min, T_max]",
        ]
        out["mixer"] = {"T = A (f, M1, M2, M3)": mixer_matrix(p.d, p.c_tf).tolist()}
    else:
        out["steps"] = ["each motor command clipped to [T_min, T_max]"]
    out["motor_layout"] = "motor 1 on +b1, 2 on +b2, 3 on -b1, 4 on -b2; motors 2 and 4 give +M3 (paper frame, e3 down)"
    return out


def build_manifest(source: ExportSource, task: QuadrotorTask, cfg: QuadrotorEnvConfig, networks: dict[str, nn.Module],
                   maps: dict[str, ActionMap], fmt: str, files: dict[str, str], extra_versions: tuple[str, ...] = ()) -> dict[str, Any]:
    """The manifest of one export (without file hashes; :func:`add_hashes` adds them).

    :param source: the exported model and its training settings.
    :param task: the env's task. :param cfg: the env's configuration.
    :param networks: each agent's MLP. :param maps: each agent's action map.
    :param fmt: ``torchscript`` or ``onnx``. :param files: each agent's file name.
    :param extra_versions: modules whose versions to record besides torch and numpy.
    """
    obs_cfg = observation_builder.ObservationConfig(task.name, cfg.alpha, cfg.dt)
    agents = []
    for agent, layout in zip(task.agents, task.layouts):
        agents.append({
            "name": agent.name, "file": files[agent.name],
            "input": {"name": "obs", "shape": ["batch", agent.obs_dim], "dtype": "float32"},
            "output": {"name": "action", "shape": ["batch", agent.action_dim], "dtype": "float32", "units": "physical (see action)"},
            "observation": {"joint_slice": [agent.obs_slice.start, agent.obs_slice.stop], "fields": [list(f) for f in layout.fields]},
            "action": {"joint_slice": [agent.action_slice.start, agent.action_slice.stop], **maps[agent.name].to_dict()},
            "network": network_description(networks[agent.name]),
        })
    fields = sorted({name for layout in task.layouts for name, _ in layout.fields})
    return {
        "manifest_version": MANIFEST_VERSION,
        "format": fmt,
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "code_version": code_version(extra_versions),
        "source": {"model": jsonable(source.model_path), "run_dir": jsonable(source.run_dir), "algo": source.algo, "env_id": source.env_id},
        "task": task.name,
        "agents": agents,
        "observation": {
            **obs_cfg.to_dict(),
            "x_lim": observation_builder.X_LIM, "v_lim": observation_builder.V_LIM,  # the builder's fixed scales
            "W_lim": observation_builder.W_LIM, "I_lim": observation_builder.I_LIM,
            "builder": {"file": BUILDER_FILE, "class": "ObservationBuilder"},
            "frame": "errors in the goal frame G = rotation about e3 taking e1 to the horizontal b1d; paper frame, e3 down, SI units",
            "clip": [-1.0, 1.0],
            "integrals": {
                "rule": "e_I_dot = -alpha e_I + e, trapezoidal over each control period dt",
                "alpha": obs_cfg.alpha, "dt": obs_cfg.dt, "scale_and_clip": observation_builder.I_LIM,
                "start": "zero at reset unless given; carried over (turned into the new goal frame) on a goal shift",
            },
            "fields": {name: observation_builder.FIELD_TABLE[name][2] for name in fields},
            "crash_bounds": "the env ends an episode when a normalized e_x, e_v or e_W component reaches +-1",
        },
        "downstream": downstream(task, cfg),
        "model_config": model_config(source),
        "env_config": {"env_id": source.env_id, "env_kwargs": jsonable(source.env_kwargs), "resolved": jsonable(cfg)},
    }


def add_hashes(manifest: dict[str, Any], folder: Path) -> dict[str, Any]:
    """The manifest with the SHA-256 of every file it names in ``folder``."""
    for agent in manifest["agents"]:
        agent["sha256"] = sha256(folder / agent["file"])
    manifest["observation"]["builder"]["sha256"] = sha256(folder / BUILDER_FILE)
    return manifest
