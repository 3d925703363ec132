"""rl_zoo3 integration: our algorithms, config names and optuna samplers in the zoo, resumable
experiments, and a check of hyperparameter files before anything runs."""

from __future__ import annotations

import argparse
import contextlib
import inspect
import json
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import optuna
import rl_zoo3
import rl_zoo3.exp_manager
import rl_zoo3.hyperparams_opt
import rl_zoo3.train
import torch as th
import yaml
from rl_zoo3.utils import StoreDict
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

import sb3_quadmarl  # noqa: F401  (registers the envs)
from sb3_quadmarl import validation
from sb3_quadmarl.caps_td3 import CAPSTD3, CAPSTD3Policy
from sb3_quadmarl.common.schedules import SGDRSchedule
from sb3_quadmarl.envs.config import TIME_LIMIT, QuadrotorEnvConfig
from sb3_quadmarl.matd3 import MATD3, MATD3Policy
from sb3_quadmarl.resume import MODEL, CheckpointOptions, TrainingCheckpoint, checkpoint_dir, remove_checkpoint, restore_checkpoint

Manager = rl_zoo3.exp_manager.ExperimentManager
OUR_ALGOS = {"caps_td3": CAPSTD3, "matd3": MATD3}
CLI_ALGOS = ("caps_td3", "matd3", "td3")
TASK_OF_ENV = {"QuadrotorSARL-v0": "sarl", "QuadrotorMARL-v0": "marl"}  # env id -> task of the env core
DEFAULT_ENV = {"matd3": "QuadrotorMARL-v0", "caps_td3": "QuadrotorSARL-v0", "td3": "QuadrotorSARL-v0"}  # for a left-out --env
DEFAULT_ALGO = {"QuadrotorMARL-v0": "matd3", "QuadrotorSARL-v0": "caps_td3"}  # for a left-out --algo
CONFIG_DIR = Path(__file__).resolve().parent.parent / "zoo_configs"
# keys the zoo consumes itself (rl_zoo3 2.9 ExperimentManager._preprocess_hyperparams)
ZOO_KEYS = {"n_timesteps", "policy", "policy_kwargs", "replay_buffer_class", "replay_buffer_kwargs", "noise_type", "noise_std", "n_envs",
            "normalize", "frame_stack", "env_wrapper", "vec_env_wrapper", "callback", "env_kwargs", "monitor_kwargs"}
# names usable inside a policy_kwargs string, next to the zoo's own nn, th, np
CONFIG_NAMESPACE = {"CAPSTD3Policy": CAPSTD3Policy, "MATD3Policy": MATD3Policy, "SGDRSchedule": SGDRSchedule, "AdamW": th.optim.AdamW}
COMMAND_FILE = "train_argv.json"  # in <run>/<env>/, beside the zoo's config.yml and args.yml


class ConfigError(ValueError):
    """A hyperparameter file or override that cannot train."""


class CheckedStoreDict(StoreDict):
    """The zoo's ``k:v`` dict action, naming a value that does not evaluate as Python."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: list[str], option_string: str | None = None) -> None:
        for word in values:
            key, _, value = word.partition(":")
            try:
                eval(value)  # exactly what StoreDict does next
            except Exception as exc:  # noqa: BLE001 - whatever the expression raised
                raise ConfigError(f"{option_string} {word}: {value!r} does not evaluate as a Python value ({type(exc).__name__}: {exc}); "
                                  f"quote a string: {key}:\"'{value}'\"") from exc
        super().__call__(parser, namespace, values, option_string)


def _sample_regularized_td3_params(trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """Optuna sampler for CAPS-TD3 / MATD3: learning rate, discount, tau, exploration noise and the regularizer weights."""
    hyperparams = _convert_regularized_td3_params({
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 1e-3, log=True),
        "one_minus_gamma": trial.suggest_float("one_minus_gamma", 0.003, 0.03, log=True),
        "tau": trial.suggest_float("tau", 0.001, 0.02, log=True), "noise_std": trial.suggest_float("noise_std", 0.05, 0.5),
        **{name: trial.suggest_float(name, 0.0, 1.0) for name in ("lambda_t", "lambda_s", "lambda_m")},
    })
    hyperparams.pop("noise_type")
    hyperparams["action_noise"] = NormalActionNoise(np.zeros(n_actions), hyperparams.pop("noise_std") * np.ones(n_actions))
    return hyperparams


def _convert_regularized_td3_params(params: dict[str, Any]) -> dict[str, Any]:
    """Sampled values -> hyperparameters, as in a config file."""
    out = dict(params)
    return out | {"gamma": 1.0 - out.pop("one_minus_gamma"), "noise_type": "normal"}


@dataclass
class TrainingControl:
    """How zoo runs in this process checkpoint and resume (an ExperimentManager's own attributes take precedence).

    :param checkpoint: when runs write ``<run>/checkpoint`` (:mod:`sb3_quadmarl.resume`).
    :param resume_from: a run folder to continue in place, from its checkpoint; None starts anew.
    :param argv: the command line that made the run, kept beside its config for ``--resume``.
    """

    checkpoint: CheckpointOptions = field(default_factory=CheckpointOptions)
    resume_from: Path | None = None
    argv: list[str] | None = None


CONTROL = TrainingControl()
LAST_EXPERIMENT: Manager | None = None  # the last one that learned (train.py reads it)


def _resume_from(exp: Manager) -> Path | None:
    return None if (run := getattr(exp, "resume_from", CONTROL.resume_from)) is None else Path(run)


def _create_callbacks(self: Manager) -> None:
    """The zoo's callbacks, a ProtocolEvalCallback saving into the run folder, and a TrainingCheckpoint last."""
    from sb3_quadmarl.callbacks import ProtocolEvalCallback

    _zoo["create_callbacks"](self)
    for cb in self.callbacks:
        if isinstance(cb, ProtocolEvalCallback) and cb.best_model_save_path is None:
            cb.best_model_save_path = self.save_path
    if issubclass(rl_zoo3.ALGOS[self.algo], OffPolicyAlgorithm) and not self.optimize_hyperparameters:
        self.callbacks.append(TrainingCheckpoint(self.save_path, getattr(self, "checkpoint_options", CONTROL.checkpoint), self.callbacks))


def _setup_experiment(self: Manager) -> tuple[Any, dict] | None:
    """The zoo's setup; to resume, in the run's own folder from its checkpoint."""
    if (run := _resume_from(self)) is not None:
        if (folder := checkpoint_dir(run)) is None:
            raise ConfigError(f"{run} has no checkpoint to resume from")
        self.save_path, self.params_path = str(run), str(run / self.env_name)
        self.trained_agent, self.continue_training = str(folder / MODEL), True
    out = _zoo["setup_experiment"](self)
    if run is not None and out is not None:
        restore_checkpoint(out[0], self.callbacks, run)
    return out


def _save_config(self: Manager, saved_hyperparams: dict) -> None:
    """The zoo's config.yml and args.yml, and the command line; a resumed run keeps its own."""
    if _resume_from(self) is not None:
        return
    _zoo["_save_config"](self, saved_hyperparams)
    if CONTROL.argv is not None:
        (Path(self.params_path) / COMMAND_FILE).write_text(json.dumps(CONTROL.argv))


def _learn(self: Manager, model: BaseAlgorithm) -> None:
    """The zoo's learn, a resumed run going on to its ``-n``; a checkpoint stop is kept in ``self.interrupted``."""
    global LAST_EXPERIMENT
    LAST_EXPERIMENT, self.interrupted = self, None
    if not any(isinstance(cb, TrainingCheckpoint) for cb in self.callbacks):
        _zoo["learn"](self, model)
        return
    kwargs: dict[str, Any] = {"callback": self.callbacks}
    if self.log_interval != -1:  # the zoo's rule: -1 is the algorithm's default, below it no logging
        kwargs["log_interval"] = self.log_interval if self.log_interval > -1 else None
    resumed = _resume_from(self) is not None
    try:
        model.learn(self.n_timesteps - model.num_timesteps if resumed else self.n_timesteps, reset_num_timesteps=not resumed, **kwargs)
    except KeyboardInterrupt as exc:  # a TrainingInterrupted, or a second Ctrl-C: the last checkpoint stands
        self.interrupted = exc
    finally:
        self.callbacks[0].on_training_end()
        with contextlib.suppress(EOFError):
            model.env.close()


def _save_trained_model(self: Manager, model: BaseAlgorithm) -> None:
    """The zoo's final save (else into a printed fallback folder); a finished run's checkpoint is removed."""
    try:
        _zoo["save_trained_model"](self, model)
    except OSError as exc:
        fallback = Path(tempfile.gettempdir()) / f"sb3_quadmarl-rescued-{Path(self.save_path).name}-{int(time.time())}"
        fallback.mkdir(parents=True, exist_ok=True)
        model.save(fallback / self.env_name)
        if hasattr(model, "save_replay_buffer"):
            model.save_replay_buffer(fallback / "replay_buffer.pkl")
        print(f"error: could not save the model to {self.save_path} ({exc}); saved it to {fallback} instead")
        return
    if getattr(self, "interrupted", None) is None:
        remove_checkpoint(self.save_path)


_PATCHES = {"create_callbacks": _create_callbacks, "setup_experiment": _setup_experiment, "_save_config": _save_config,
            "learn": _learn, "save_trained_model": _save_trained_model}
# the zoo's own methods (kept across re-imports of this module)
_zoo = {name: getattr(getattr(Manager, name), "zoo_original", getattr(Manager, name)) for name in _PATCHES}
for _name, _patch in _PATCHES.items():
    _patch.zoo_original = _zoo[_name]


def register() -> None:
    """Make rl_zoo3 know our algorithms, config names and samplers, and run its experiments with our
    callbacks, checkpoints and saved command (idempotent; importing this module does none of it)."""
    rl_zoo3.ALGOS.update(OUR_ALGOS)
    for name, patch in _PATCHES.items():
        setattr(Manager, name, patch)
    vars(rl_zoo3.exp_manager).update(CONFIG_NAMESPACE)
    for name in OUR_ALGOS:
        rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER[name] = _sample_regularized_td3_params
        rl_zoo3.hyperparams_opt.HYPERPARAMS_CONVERTER[name] = _convert_regularized_td3_params


def algorithm_class(algo: str) -> type:
    """The algorithm class of a zoo name (ours, or the zoo's own such as ``td3``), registered or not.

    :param algo: a zoo algorithm name; ``KeyError`` for one neither knows.
    """
    return OUR_ALGOS[algo] if algo in OUR_ALGOS else rl_zoo3.ALGOS[algo]


def _accepted_kwargs(cls: type) -> set[str]:
    """The named parameters of ``cls.__init__`` along its MRO, as far as ``**kwargs`` forwards them."""
    names: set[str] = set()
    for klass in cls.__mro__:
        if "__init__" not in vars(klass):
            continue
        params = inspect.signature(vars(klass)["__init__"]).parameters.values()
        names |= {p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and p.name != "self"}
        if not any(p.kind == p.VAR_KEYWORD for p in params):
            break
    return names


def load_config(path: Path, env_id: str) -> dict[str, Any]:
    """The entry for ``env_id`` (or ``default``) of a zoo YAML file, with clear errors.

    :param path: the zoo config file.
    :param env_id: the env id.
    """
    if not path.exists():
        raise ConfigError(f"config file {path} does not exist")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"config file {path} is not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"config file {path} must map env ids to hyperparameters, got {type(data).__name__}")
    if (entry := data.get(env_id, data.get("default"))) is None:
        raise ConfigError(f"config file {path} has no entry for {env_id} (nor a 'default' one); it has {sorted(data)}")
    if not isinstance(entry, dict):
        raise ConfigError(f"entry {env_id} of {path} must be a mapping, got {type(entry).__name__}")
    return dict(entry)


def check_env_kwargs(env_id: str, env_kwargs: dict[str, Any] | None, where: str) -> None:
    """Build our env's configuration from ``env_kwargs``, naming unknown options and values out of range.

    :param env_id: the env id.
    :param env_kwargs: the env options given.
    :param where: what the error names as the source (file and env id).
    """
    if env_id in TASK_OF_ENV and env_kwargs:
        try:
            if TIME_LIMIT in env_kwargs:
                validation.check("env", TIME_LIMIT, env_kwargs[TIME_LIMIT])
            QuadrotorEnvConfig.from_kwargs(**{k: v for k, v in env_kwargs.items() if k != TIME_LIMIT})
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{where}: env_kwargs: {exc}") from exc


def check_hyperparams(algo: str, hyperparams: dict[str, Any], where: str) -> None:
    """Refuse unknown keys, numbers read as strings, values out of range and bad policy_kwargs (one ``ConfigError`` line).

    :param algo: a zoo algorithm name.
    :param hyperparams: the merged config entry and overrides.
    :param where: what the error names as the source (file and env id).
    """
    cls = algorithm_class(algo)
    accepted = _accepted_kwargs(cls) - {"env", "policy", "_init_setup_model"}
    if unknown := sorted(set(hyperparams) - accepted - ZOO_KEYS):
        raise ConfigError(f"{where}: unknown key(s) {unknown} for {algo}; accepted: {sorted(accepted | ZOO_KEYS)}")
    if "n_timesteps" not in hyperparams:
        raise ConfigError(f"{where}: 'n_timesteps' is required")
    for key, value in hyperparams.items():
        if isinstance(value, str):
            try:
                float(value)
            except ValueError:
                pass
            else:
                raise ConfigError(f"{where}: {key} = {value!r} is read as a string; write it with a decimal point (e.g. 1.0e-4) so YAML reads a number")
    for key, value in hyperparams.items():
        try:
            validation.check("hyperparameter", key, value)
        except ValueError as exc:
            raise ConfigError(f"{where}: {exc}") from exc
    kwargs = hyperparams.get("policy_kwargs")
    if isinstance(kwargs, str):
        try:
            kwargs = eval(kwargs, {**vars(rl_zoo3.exp_manager), **CONFIG_NAMESPACE})  # the zoo's namespace once registered
        except Exception as exc:  # noqa: BLE001 - report whatever the expression raised
            raise ConfigError(f"{where}: policy_kwargs {hyperparams['policy_kwargs']!r} does not evaluate: {exc}") from exc
    if kwargs is not None:
        if not isinstance(kwargs, dict):
            raise ConfigError(f"{where}: policy_kwargs must be a dict, got {type(kwargs).__name__}")
        policy = hyperparams.get("policy", "MlpPolicy")
        policy_cls = cls.policy_aliases.get(policy) if isinstance(policy, str) else policy
        if policy_cls is not None:
            allowed = _accepted_kwargs(policy_cls) - {"observation_space", "action_space", "lr_schedule"}
            if bad := sorted(set(kwargs) - allowed):
                raise ConfigError(f"{where}: unknown policy_kwargs {bad} for {policy_cls.__name__}; accepted: {sorted(allowed)}")
