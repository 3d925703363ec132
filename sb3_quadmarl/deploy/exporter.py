"""Export a trained model: one file per agent, the observation builder and the manifest, checked
against ``model.predict`` before the temporary folder is renamed to ``out_dir``."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import torch as th

from sb3_quadmarl.deploy.actors import ExportError, action_maps, physical_actors
from sb3_quadmarl.deploy.manifest import BUILDER_FILE, MANIFEST, add_hashes, build_manifest
from sb3_quadmarl.deploy.sources import ExportSource
from sb3_quadmarl.deploy.policy import ExportedPolicy
from sb3_quadmarl.deploy.writers import FORMATS, SUFFIX, write_actor
from sb3_quadmarl.envs import observation_builder
from sb3_quadmarl.envs.gym_env import QuadrotorEnv
from sb3_quadmarl.envs.tasks import TASKS

CHECK_SAMPLES = 256  # sampled joint observations the export must reproduce
CHECK_ATOL = 1e-4  # physical units (N, N m); float32 round-off is ~1e-5 at 50 N


def _checked_env(source: ExportSource) -> QuadrotorEnv:
    env = source.make_env()
    unwrapped = env.unwrapped
    if not isinstance(unwrapped, QuadrotorEnv):
        raise ExportError(f"env {source.env_id} is no quadrotor env, so it has no agent spec to split the model into and no "
                          "observation builder; export needs QuadrotorSARL-v0 or QuadrotorMARL-v0")
    model = source.model
    for what in ("observation_space", "action_space"):
        mine, theirs = getattr(model, what), getattr(unwrapped, what)
        if mine != theirs:
            raise ExportError(f"the model has {what} {mine} but {source.env_id} with env_kwargs {source.env_kwargs} has {theirs}; "
                              "pass the env options it was trained with (--env-kwargs)")
    return unwrapped


def _reference(source: ExportSource, env: QuadrotorEnv, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Sampled joint observations and the model's physical actions on them."""
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1.0, 1.0, (n, env.observation_space.shape[0])).astype(np.float32)
    actions, _ = source.model.predict(obs, deterministic=True)
    return obs, np.asarray(env.action_to_physical(actions))


def _joint(outputs: dict[str, np.ndarray], env: QuadrotorEnv, n: int) -> np.ndarray:
    joint = np.zeros((n, env.action_space.shape[0]))
    for agent in env.agents:
        joint[:, agent.action_slice] = outputs[agent.name]
    return joint


def _check(what: str, got: np.ndarray, want: np.ndarray) -> None:
    err = float(np.abs(got - want).max())
    if not err <= CHECK_ATOL:
        raise ExportError(f"{what} differs from model.predict by {err:.3g} (physical units) on sampled observations; the policy is not one export understands")


def export(source: ExportSource, fmt: str, out_dir: Path) -> Path:
    """Write ``source``'s actors in ``fmt`` to ``out_dir``; returns the manifest's path.

    :param source: the model and the env it was trained in (:func:`~sb3_quadmarl.deploy.sources.load_source`).
    :param fmt: ``"torchscript"`` or ``"onnx"``.
    :param out_dir: the folder to create; it must not exist.
    :raises ExportError: an existing ``out_dir``, a model that does not fit its env, a missing library.
    """
    out_dir = Path(out_dir)
    if out_dir.exists():
        raise ExportError(f"output path {out_dir} exists; remove it or choose another (export never overwrites)")
    if fmt not in FORMATS:
        raise ExportError(f"unknown format {fmt!r}; available: {list(FORMATS)}")
    env = _checked_env(source)
    task = TASKS[env.task_name](env.config)  # the env's own task, built from its config
    actors = physical_actors(source.model, task)
    obs, want = _reference(source, env, CHECK_SAMPLES)
    with th.no_grad():
        direct = {name: actors[name](th.as_tensor(obs[:, agent.obs_slice])).numpy() for name, agent in zip(actors, env.agents)}
    _check("the exported actors (before writing)", _joint(direct, env, CHECK_SAMPLES), want)

    files = {name: f"{name}{SUFFIX[fmt]}" for name in actors}
    networks = {name: actor.network for name, actor in actors.items()}
    manifest = build_manifest(source, task, env.config, networks, action_maps(task), fmt, files, ("onnx", "onnxscript") if fmt == "onnx" else ())
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.partial-", dir=out_dir.parent))
    try:
        embedded = json.dumps(manifest, indent=1)
        for (name, actor), agent_entry in zip(actors.items(), manifest["agents"]):
            agent_entry.update(write_actor(actor, agent_entry["input"]["shape"][1], fmt, tmp / files[name], embedded))
        shutil.copyfile(observation_builder.__file__, tmp / BUILDER_FILE)
        (tmp / MANIFEST).write_text(json.dumps(add_hashes(manifest, tmp), indent=2) + "\n")
        _check(f"the written {fmt} files", ExportedPolicy(tmp).physical(obs), want)
        if out_dir.exists():
            raise ExportError(f"output path {out_dir} appeared while exporting; remove it or choose another")
        umask = os.umask(0)
        os.umask(umask)
        tmp.chmod(0o777 & ~umask)  # mkdtemp's folder is private; the export is an ordinary one
        tmp.rename(out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out_dir / MANIFEST

