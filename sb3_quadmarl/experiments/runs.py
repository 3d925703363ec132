"""One resumable run: train with rl_zoo3's experiment manager, checkpoint, evaluate. A run folder is the
zoo's layout plus ``checkpoint/`` while training and ``result.json`` once done (the run is then skipped)."""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_quadmarl import zoo
from sb3_quadmarl.callbacks import BEST_PROTOCOL_INFO, BEST_PROTOCOL_MODEL
from sb3_quadmarl.envs.config import evaluation_env_kwargs
from sb3_quadmarl.evaluation.protocol import ProtocolConfig, run_protocol
from sb3_quadmarl.experiments.plan import Evaluation, RunSpec
from sb3_quadmarl.resume import CheckpointOptions, TrainingInterrupted, checkpoint_dir, remove_checkpoint

RESULT = "result.json"
TRAJECTORIES = "trajectories.json"
RESTORED = "restored_from"  # in result.json: the published runs.json it was rebuilt from (no model files)


def eval_curve(run_dir: Path) -> dict[str, list] | None:
    """The run's eval curve from the zoo's ``evaluations.npz``: {"timesteps", "mean_return"}, None before the first.

    :param run_dir: the run folder.
    """
    evals = np.load(path) if (path := run_dir / "evaluations.npz").exists() else None
    if evals is None or not len(evals["timesteps"]):
        return None
    return {"timesteps": evals["timesteps"].tolist(), "mean_return": evals["results"].mean(axis=1).tolist()}


def run_hyperparams(spec: RunSpec) -> dict[str, Any]:
    """The method's zoo config with the run's overrides, as the zoo merges them (checked).

    :param spec: the run.
    """
    zoo.register()
    hyperparams = {**zoo.load_config(spec.method.conf_path, spec.method.env), **spec.overrides}
    where = f"{spec.method.conf_path} [{spec.method.env}] + method and budget overrides"
    zoo.check_hyperparams(spec.method.algo, hyperparams, where)
    zoo.check_env_kwargs(spec.method.env, hyperparams.get("env_kwargs"), where)
    return hyperparams


def train_run(spec: RunSpec, run_dir: Path, ev: Evaluation, options: CheckpointOptions) -> bool:
    """Train or resume one run with rl_zoo3's experiment manager (True once its final model is saved)."""
    final = run_dir / f"{spec.method.env}.zip"
    if final.exists():
        return True
    resumed = checkpoint_dir(run_dir) is not None
    if not resumed and run_dir.exists():  # it died before its first checkpoint: keep what it made, start over
        aside = run_dir.with_name(f"{run_dir.name}.failed-{time.strftime('%Y%m%d-%H%M%S')}")
        os.replace(run_dir, aside)
        print(f"{run_dir} had no checkpoint: moved to {aside}, starting over")
    from rl_zoo3.exp_manager import ExperimentManager

    hyperparams = spec.overrides
    args = argparse.Namespace(method=spec.method.name, algo=spec.method.algo, env=spec.method.env, seed=spec.seed,
                              n_timesteps=spec.n_timesteps, conf_file=str(spec.method.conf_path), hyperparams=hyperparams)
    exp = ExperimentManager(
        args, spec.method.algo, spec.method.env, str(run_dir.parent), tensorboard_log=str(run_dir / "tb"),
        n_timesteps=spec.n_timesteps, eval_freq=ev.eval_freq, n_eval_episodes=ev.n_eval_episodes, hyperparams=hyperparams,
        eval_env_kwargs=evaluation_env_kwargs(run_hyperparams(spec).get("env_kwargs") or {}),
        trained_agent="", seed=spec.seed, verbose=0, config=str(spec.method.conf_path),
    )
    exp.save_path, exp.params_path = str(run_dir), str(run_dir / spec.method.env)  # one fixed folder per run
    exp.checkpoint_options, exp.resume_from = options, run_dir if resumed else None
    model, _ = exp.setup_experiment()
    remaining = spec.n_timesteps - model.num_timesteps
    if remaining > 0:
        try:
            model.learn(remaining, callback=exp.callbacks, reset_num_timesteps=not resumed, tb_log_name=spec.method.name)
        except TrainingInterrupted:
            return False
        finally:
            model.env.close()
    tmp = run_dir / f"tmp_{final.name}"
    model.save(tmp)
    os.replace(tmp, final)
    remove_checkpoint(run_dir)  # the replay buffer is the bulk of it
    return True


def evaluate_policy_protocol(policy: Any, task: str, ev: Evaluation, env_kwargs: dict | None = None, record: bool = False,
                             per_start: bool = False) -> tuple[dict, dict]:
    """The protocol rows of ``policy`` per physics of ``ev`` (PyBullet: realistic preset, seed 0), and the trajectories.

    :param policy: a model or controller with ``predict``.
    :param task: ``sarl`` or ``marl``.
    :param ev: the evaluation settings.
    :param env_kwargs: the env options the policy was trained with.
    :param record: whether to record the trajectory of ``ev.trajectory_start``.
    :param per_start: whether each row also keeps every start's own values (``per_start``).
    """
    config = ProtocolConfig(n_starts=ev.protocol_starts, yaw0_deg=tuple(ev.yaw0_deg))
    rows, trajectories = {}, {}
    for physics in ev.physics:
        kwargs = {**(env_kwargs or {}), "physics": physics}
        if physics == "pybullet":
            kwargs["physics_kwargs"] = {"preset": "realistic", "seed": 0}
        result = run_protocol(policy, task, config, env_kwargs=kwargs,
                              record_start=ev.trajectory_start if record else None, per_start=per_start)
        rows[physics] = [r.to_dict() for r in result]
        if record:
            trajectories[physics] = max(result, key=lambda r: r.yaw0_deg).trajectory
    return rows, trajectories


def code_version() -> str | None:
    """The git commit of this checkout (with ``-dirty`` for uncommitted changes), if it is one."""
    from sb3_quadmarl.deploy.manifest import code_version as versions

    return versions()["git"]


def evaluate_run(spec: RunSpec, run_dir: Path, ev: Evaluation, wall_s: float, trained_by: list[str | None], cpu_s: float | None) -> dict:
    """The protocol of the final, best-return and best-protocol models, written to ``result.json`` with the training times."""
    import rl_zoo3

    env_kwargs = run_hyperparams(spec).get("env_kwargs") or {}
    cls = rl_zoo3.ALGOS[spec.method.algo]
    protocol, trajectories = {}, {}
    for which, fname in (("final", f"{spec.method.env}.zip"), ("best", "best_model.zip"), ("best_protocol", BEST_PROTOCOL_MODEL)):
        path = run_dir / fname
        if not path.exists():
            continue
        model: BaseAlgorithm = cls.load(path, device="cpu")
        protocol[which], traj = evaluate_policy_protocol(model, spec.method.task, ev, env_kwargs, record=which == "final")
        trajectories.update(traj)
    result = {
        "method": spec.method.name, "arm": spec.arm, "recipe": spec.recipe, "algo": spec.method.algo, "env": spec.method.env, "seed": spec.seed,
        "train_steps": spec.n_timesteps, "hyperparams": spec.hyperparams, "wall_s": wall_s, "cpu_s": cpu_s, "code": code_version(), "trained_by": trained_by,
        "evaluation": asdict(ev), "eval_curve": eval_curve(run_dir), "protocol": protocol,
        "best_protocol_step": json.loads(info.read_text())["num_timesteps"] if (info := run_dir / BEST_PROTOCOL_INFO).exists() else None,
    }
    (run_dir / TRAJECTORIES).write_text(json.dumps(trajectories))
    tmp = run_dir / f"tmp_{RESULT}"
    tmp.write_text(json.dumps(result, indent=1))
    os.replace(tmp, run_dir / RESULT)
    return json.loads(tmp.with_name(RESULT).read_text())  # as a later invocation reads it


def run_job(spec: RunSpec, root: Path, ev: Evaluation, deadline: float | None = None, threads: int | None = None,
            stop_at_step: int | None = None) -> dict | None:
    """Train or resume one run, then evaluate it; its result, or None when it stopped early or another process holds it.

    :param spec: the run.
    :param root: the runs folder.
    :param ev: the evaluation settings.
    :param deadline: ``time.time()`` at which training checkpoints and stops (None: never).
    :param threads: torch threads (None: leave as is).
    :param stop_at_step: step at which training checkpoints and stops (None: never).
    """
    run_dir = Path(root) / spec.name
    if (run_dir / RESULT).exists():
        return json.loads((run_dir / RESULT).read_text())
    with run_lock(Path(root), spec.name) as mine:
        if not mine:  # another process is training this run
            return None
        if (run_dir / RESULT).exists():  # finished while we waited for the lock
            return json.loads((run_dir / RESULT).read_text())
        if threads:
            th.set_num_threads(threads)
        wall_file = run_dir / "wall_s.json"  # training time summed over invocations, and the code each one ran
        record = json.loads(wall_file.read_text()) if wall_file.exists() else {"wall_s": 0.0, "cpu_s": 0.0}
        code, start, before = code_version(), time.time(), record["wall_s"]  # the code that trains, not the code at evaluation
        cpu_start, cpu_before = time.process_time(), record.get("cpu_s")  # None: an earlier invocation did not count it
        record["code_per_invocation"] = [*record.get("code_per_invocation", []), code]

        def note_wall() -> None:  # at every checkpoint too: a killed invocation keeps its time up to the last one
            record["wall_s"] = before + time.time() - start
            record["cpu_s"] = None if cpu_before is None else cpu_before + time.process_time() - cpu_start
            run_dir.mkdir(parents=True, exist_ok=True)
            wall_file.write_text(json.dumps(record))

        done = train_run(spec, run_dir, ev, CheckpointOptions(max(ev.checkpoint_freq, 1), deadline, stop_at_step, note_wall))
        note_wall()
        return evaluate_run(spec, run_dir, ev, record["wall_s"], record["code_per_invocation"], record["cpu_s"]) if done else None


@contextmanager
def run_lock(root: Path, name: str) -> Iterator[bool]:
    """An exclusive, non-blocking lock on run ``name`` (a file in ``<root>/.locks``); yields whether this process holds it."""
    lock = root / ".locks" / name
    lock.parent.mkdir(parents=True, exist_ok=True)
    with open(lock, "w") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            yield False
            return
        yield True  # closing the file releases the lock
