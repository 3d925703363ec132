"""Exact resume: a run's whole training state in ``<run>/checkpoint`` (what the model zip leaves out:
replay buffer, random streams, the env mid-episode, callback state, TensorBoard folder, gradient steps
owed), and training that goes on from it as if it had never stopped (seeded, one torch thread: the same bytes).
"""

from __future__ import annotations

import copy
import json
import os
import random
import shutil
import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import cloudpickle
import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import HumanOutputFormat, TensorBoardOutputFormat, configure
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

CHECKPOINT = "checkpoint"
STATE = "state.pkl"
INFO = "state.json"  # written last: a checkpoint folder without it is incomplete
MODEL = "model.zip"
BUFFER = "replay_buffer.pkl"

# model attributes the zip does not carry exactly, or that SB3 resets when it loads
MODEL_ATTRS = ("num_timesteps", "_n_updates", "_episode_num", "_last_obs", "_last_original_obs", "_last_episode_starts",
               "ep_info_buffer", "ep_success_buffer", "_current_progress_remaining", "action_noise")
# callback attributes that link to other objects, rebuilt by the run itself
CALLBACK_LINKS = {"model", "training_env", "logger", "parent", "locals", "globals", "pbar", "callback",
                  "callback_on_new_best", "callback_after_eval", "callbacks"}
LAYER_LINKS = {"env", "venv", "envs", "results_writer"}  # the next layer, and the Monitor's open csv


@dataclass
class CheckpointOptions:
    """When a run writes its checkpoint.

    :param save_freq: env steps between checkpoints; 0 keeps only those on Ctrl-C, deadline or stop step.
    :param deadline: ``time.time()`` after which the run checkpoints and stops (None: never).
    :param stop_at_step: step count at which the run checkpoints and stops (None: never).
    :param on_save: called after each checkpoint is written (a runner records its wall time there).
    """

    save_freq: int = 20_000
    deadline: float | None = None
    stop_at_step: int | None = None
    on_save: Callable[[], None] | None = None


class TrainingInterrupted(KeyboardInterrupt):
    """Training stopped at a checkpoint (Ctrl-C, deadline or stop step); a KeyboardInterrupt, which rl_zoo3 saves on."""

    def __init__(self, step: int, reason: str) -> None:
        super().__init__(f"training stopped at step {step} ({reason}); the checkpoint resumes it")
        self.step, self.reason = step, reason


def checkpoint_dir(run_dir: Path) -> Path | None:
    """The run's complete checkpoint folder (the previous one if a save was cut off), or None."""
    folders = (Path(run_dir) / CHECKPOINT, Path(run_dir) / f"{CHECKPOINT}.old")
    return next((folder for folder in folders if all((folder / name).exists() for name in (INFO, MODEL, STATE))), None)


def remove_checkpoint(run_dir: Path) -> None:
    """Delete the run's checkpoint folders (once its final model supersedes them)."""
    for name in (CHECKPOINT, f"{CHECKPOINT}.old"):
        shutil.rmtree(Path(run_dir) / name, ignore_errors=True)


def checkpoint_info(run_dir: Path) -> dict | None:
    """``state.json`` of the run's checkpoint (num_timesteps, time, reason), or None."""
    return None if (folder := checkpoint_dir(run_dir)) is None else json.loads((folder / INFO).read_text())


def _layers(venv: VecEnv) -> list[Any]:
    """Every layer of a vectorized env, outermost first, down to each env itself."""
    layers, obj = [], venv
    while isinstance(obj, VecEnvWrapper):
        layers.append(obj)
        obj = obj.venv
    layers.append(obj)
    for env in getattr(obj, "envs", []):
        while isinstance(env, gym.Wrapper):
            layers.append(env)
            env = env.env
        layers.append(env)
    return layers


def _monitor_csv(layer: Any) -> Path | None:
    writer = getattr(layer, "results_writer", None) if isinstance(layer, Monitor) else None
    return None if writer is None else Path(writer.file_handler.name)


def _env_state(venv: VecEnv) -> list[dict]:
    """The attributes of every layer of ``venv`` (less the links between layers), with each Monitor's csv so far."""
    states = []
    for layer in _layers(venv):
        state = {"type": type(layer).__qualname__, "attrs": {k: v for k, v in vars(layer).items() if k not in LAYER_LINKS}}
        if (csv := _monitor_csv(layer)) is not None:
            layer.results_writer.file_handler.flush()
            state["monitor_csv"] = csv.read_text()
        states.append(state)
    return states


def _restore_env_state(venv: VecEnv, states: list[dict]) -> None:
    """Put ``_env_state(venv)``'s result back into an env built the same way, in place."""
    layers = _layers(venv)
    if (kinds := [type(layer).__qualname__ for layer in layers]) != [s["type"] for s in states]:
        raise ValueError(f"the env is not built as at the checkpoint: layers {kinds}, checkpoint {[s['type'] for s in states]}")
    for layer, state in zip(layers, states):
        vars(layer).update(state["attrs"])
        if "monitor_csv" in state and _monitor_csv(layer) is not None:  # rows after the checkpoint are dropped
            handle = layer.results_writer.file_handler
            handle.seek(0)
            handle.truncate()
            handle.write(state["monitor_csv"])
            handle.flush()


def _callback_state(callback: BaseCallback) -> dict:
    return {key: ("venv", _env_state(value)) if isinstance(value, VecEnv) else ("value", value)
            for key, value in vars(callback).items() if key not in CALLBACK_LINKS}


def _dump(state: dict, path: Path) -> None:
    try:
        payload = cloudpickle.dumps(state)
    except Exception as exc:  # noqa: BLE001 - name the part that cannot be saved
        for part, value in state.items():
            try:
                cloudpickle.dumps(value)
            except Exception:  # noqa: BLE001
                raise TypeError(f"cannot checkpoint the run: its {part} cannot be pickled ({exc})") from exc
        raise
    path.write_bytes(payload)


def _save_checkpoint(model: BaseAlgorithm, callbacks: list[BaseCallback], run_dir: Path, pending_gradient_steps: int, reason: str) -> None:
    """Write the whole training state, at the end of a rollout, into ``<run_dir>/checkpoint`` (by renames)."""
    new, final, old = run_dir / f"{CHECKPOINT}.new", run_dir / CHECKPOINT, run_dir / f"{CHECKPOINT}.old"
    shutil.rmtree(new, ignore_errors=True)
    new.mkdir(parents=True)
    model.save(new / MODEL)
    if getattr(model, "replay_buffer", None) is not None:
        model.save_replay_buffer(new / BUFFER)
    formats = model.logger.output_formats if model.logger is not None else []
    state = {
        "rng": {"python": random.getstate(), "numpy": np.random.get_state(), "torch": th.get_rng_state()},
        "spaces": {"action": model.action_space._np_random, "observation": model.observation_space._np_random},  # not .np_random: it seeds a fresh one
        "model": {name: getattr(model, name) for name in MODEL_ATTRS if hasattr(model, name)},
        "train_env": _env_state(model.get_env()),
        "callbacks": [(type(cb).__qualname__, _callback_state(cb)) for cb in callbacks if not isinstance(cb, TrainingCheckpoint)],
        "logger": {"dir": model.logger.get_dir() if model.logger is not None else None,
                   "tensorboard": any(isinstance(f, TensorBoardOutputFormat) for f in formats),
                   "stdout": any(isinstance(f, HumanOutputFormat) for f in formats)},
        "pending_gradient_steps": pending_gradient_steps,
    }
    _dump(state, new / STATE)
    (new / INFO).write_text(json.dumps({"num_timesteps": model.num_timesteps, "time": time.time(), "reason": reason}))
    shutil.rmtree(old, ignore_errors=True)
    if final.exists():
        os.replace(final, old)
    os.replace(new, final)
    shutil.rmtree(old, ignore_errors=True)


def restore_checkpoint(model: BaseAlgorithm, callbacks: list[BaseCallback], run_dir: Path) -> None:
    """Put the checkpoint's state into ``model`` (loaded from its ``model.zip`` and buffer) and the run's callbacks.

    :param model: the model.
    :param callbacks: the run's callbacks, in order.
    :param run_dir: the run folder.
    """
    folder = checkpoint_dir(run_dir)
    if folder is None:
        raise FileNotFoundError(f"{run_dir} has no complete checkpoint to resume from")
    state = cloudpickle.loads((folder / STATE).read_bytes())
    saved = state["callbacks"]
    ours = [cb for cb in callbacks if not isinstance(cb, TrainingCheckpoint)]
    if (kinds := [type(cb).__qualname__ for cb in ours]) != [kind for kind, _ in saved]:
        raise ValueError(f"the run's callbacks are not those of its checkpoint: {kinds} vs {[kind for kind, _ in saved]}")
    for callback, (_, cb_state) in zip(ours, saved):
        for key, (kind, value) in cb_state.items():
            if kind == "venv":
                _restore_env_state(getattr(callback, key), value)
            else:
                setattr(callback, key, value)
    _restore_env_state(model.get_env(), state["train_env"])
    for name, value in state["model"].items():
        setattr(model, name, value)
    model.action_space._np_random = state["spaces"]["action"]
    model.observation_space._np_random = state["spaces"]["observation"]
    random.setstate(state["rng"]["python"])
    np.random.set_state(state["rng"]["numpy"])
    th.set_rng_state(state["rng"]["torch"])
    log = state["logger"]
    if log["tensorboard"] and log["dir"]:  # the same TensorBoard run goes on
        model.set_logger(configure(log["dir"], ["stdout", "tensorboard"] if log["stdout"] else ["tensorboard"]))
    for callback in callbacks:
        if isinstance(callback, TrainingCheckpoint):  # a copy of the noise: learn() resets the model's in place
            callback.owed = (state["pending_gradient_steps"], copy.deepcopy(state["model"].get("action_noise")))


class TrainingCheckpoint(BaseCallback):
    """Checkpoint the run every ``save_freq`` steps; checkpoint and stop on Ctrl-C, deadline or stop step (:class:`TrainingInterrupted`).

    :param run_dir: the run folder (the checkpoint goes to ``<run_dir>/checkpoint``).
    :param options: when to checkpoint and stop.
    :param callbacks: the run's callbacks, whose state goes into the checkpoint (this one is skipped).
    """

    def __init__(self, run_dir: str | Path, options: CheckpointOptions | None = None, callbacks: list[BaseCallback] | None = None) -> None:
        super().__init__(verbose=0)
        self.run_dir = Path(run_dir)
        self.options = options or CheckpointOptions()
        self.callbacks = callbacks if callbacks is not None else []
        self.owed: tuple[int, Any] | None = None  # set by restore_checkpoint
        self._interrupted, self._previous_handler, self._last_rollout_end = False, None, 0

    def _on_training_start(self) -> None:
        self._last_rollout_end = self.model.num_timesteps
        if threading.current_thread() is threading.main_thread():
            self._previous_handler = signal.signal(signal.SIGINT, self._on_sigint)
        if self.owed is not None:
            (steps, noise), self.owed = self.owed, None
            self.model.action_noise = noise  # learn() reset it; the run had not
            if steps > 0:
                self.model.train(batch_size=self.model.batch_size, gradient_steps=steps)

    def _on_sigint(self, signum: int, frame: Any) -> None:  # noqa: ARG002
        self._interrupted = True
        signal.signal(signal.SIGINT, signal.default_int_handler)  # a second Ctrl-C stops at once

    def _on_step(self) -> bool:
        return True

    def _stop_reason(self, n: int) -> str | None:
        if self._interrupted:
            return "Ctrl-C"
        if self.options.deadline is not None and time.time() >= self.options.deadline:
            return "deadline"
        if self.options.stop_at_step is not None and n >= self.options.stop_at_step:
            return "stop step"
        return None

    def _on_rollout_end(self) -> None:
        model, n, freq = self.model, self.model.num_timesteps, self.options.save_freq
        reason = self._stop_reason(n)
        if (freq > 0 and n // freq > self._last_rollout_end // freq) or reason:
            owed = 0 if n <= max(0, model.learning_starts) else model.gradient_steps if model.gradient_steps >= 0 else n - self._last_rollout_end
            try:
                _save_checkpoint(model, self.callbacks, self.run_dir, owed, reason or "periodic")
            except OSError as exc:
                if reason is not None:
                    raise
                print(f"warning: checkpoint at step {n} not written ({exc}); the previous one is kept")
            else:
                if self.options.on_save is not None:
                    self.options.on_save()
        self._last_rollout_end = n
        if reason is not None:
            self._on_training_end()
            raise TrainingInterrupted(n, reason)

    def _on_training_end(self) -> None:  # the previous SIGINT handler back
        if self._previous_handler is not None:
            signal.signal(signal.SIGINT, self._previous_handler)
            self._previous_handler = None
