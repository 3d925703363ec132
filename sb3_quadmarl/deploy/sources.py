"""What to export: a model .zip or an rl_zoo3 run folder (``<env>/args.yml`` names its algorithm,
env id and env options), with the env it was trained in."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
from sb3_quadmarl.common import zoo_files
from sb3_quadmarl.common.model_files import saved_algorithm, saved_policy_class
from sb3_quadmarl.deploy.actors import ExportError


def algorithm_classes() -> dict[str, type]:
    """The loadable algorithms by zoo name."""
    from stable_baselines3 import TD3

    from sb3_quadmarl.caps_td3 import CAPSTD3
    from sb3_quadmarl.matd3 import MATD3

    return {"matd3": MATD3, "caps_td3": CAPSTD3, "td3": TD3}


@dataclass
class ExportSource:
    """A loaded model and everything known about how it was trained.

    :param model: the loaded model (on the CPU).
    :param algo: its zoo algorithm name (``matd3``, ``caps_td3``, ``td3``).
    :param env_id: the gymnasium id of its env.
    :param env_kwargs: the env options it was trained with.
    :param model_path: the .zip it was loaded from.
    :param run_dir: the zoo run folder, when there is one.
    :param hyperparams: the run's saved hyperparameters (``<env>/config.yml``), when there is one.
    """

    model: Any
    algo: str
    env_id: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    model_path: Path | None = None
    run_dir: Path | None = None
    hyperparams: dict[str, Any] | None = None

    def make_env(self) -> gym.Env:
        """The env the model was trained in (on the ODE physics: config, agents and action map do not depend on it)."""
        import sb3_quadmarl  # noqa: F401  (registers the envs)

        kwargs = {k: v for k, v in self.env_kwargs.items() if k not in ("physics", "physics_kwargs")}
        try:
            return gym.make(self.env_id, **kwargs)
        except gym.error.Error as exc:
            raise ExportError(f"cannot make env {self.env_id!r}: {exc}") from exc


def find_run_dir(path: Path) -> Path | None:
    """The zoo run folder ``path`` is or holds the .zip (directly or in ``checkpoint/``); else None."""
    if path.is_dir():
        candidate = path
    else:
        candidate = path.parent.parent if path.parent.name == "checkpoint" else path.parent
    return candidate if sorted(candidate.glob("*/args.yml")) else None


def detect_algo(model_path: Path) -> str:
    """The exportable algorithm (TD3's family) that saved the model .zip ``model_path``, from its policy class."""
    try:
        policy = saved_policy_class(model_path)
    except (OSError, ValueError) as exc:
        raise ExportError(str(exc)) from exc
    algo = saved_algorithm(policy, algorithm_classes())
    if algo is None:
        raise ExportError(f"{model_path}: its policy {policy.__module__}.{policy.__name__} belongs to no exportable algorithm "
                          f"{sorted(algorithm_classes())} (pass --algo to force one)")
    return algo


def run_settings(run_dir: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """A zoo run folder's ``<env>/args.yml`` and ``<env>/config.yml`` (empty if absent) as dicts;
    ``ExportError`` for a folder with no or several ``args.yml``, or one that does not read.

    :param run_dir: the run folder.
    """
    args_files = sorted(run_dir.glob("*/args.yml"))
    if len(args_files) != 1:
        raise ExportError(f"{run_dir}: expected one <env>/args.yml, found {[str(p) for p in args_files]}")
    config_file = args_files[0].parent / "config.yml"
    try:
        return zoo_files.read_zoo_yaml(args_files[0]), zoo_files.read_zoo_yaml(config_file) if config_file.exists() else {}
    except ValueError as exc:
        raise ExportError(str(exc)) from exc


def _model_in_run(run_dir: Path, env_id: str, best: bool) -> Path:
    path = run_dir / ("best_model.zip" if best else f"{env_id}.zip")
    if not path.exists():
        present = sorted(str(p.relative_to(run_dir)) for p in run_dir.rglob("*.zip"))
        raise ExportError(f"{path} does not exist; the run holds {present}: pass one of them as the model")
    return path


def load_source(path: Path, algo: str | None = None, env_id: str | None = None, env_kwargs: dict[str, Any] | None = None, best: bool = False) -> ExportSource:
    """Load the model at ``path`` (a .zip or a zoo run folder) with its env settings.

    :param path: a model .zip or a zoo run folder.
    :param algo: the algorithm (default: the run's, else read from the .zip).
    :param env_id: the env id (default: the run's; required for a bare .zip).
    :param env_kwargs: env options; given ones override the run's saved ``env_kwargs``.
    :param best: in a run folder, take ``best_model.zip`` instead of the final model.
    """
    path = Path(path)
    if not path.exists():
        raise ExportError(f"{path} does not exist")
    run_dir = find_run_dir(path)
    args, config = run_settings(run_dir) if run_dir is not None else ({}, {})
    env_id = env_id or args.get("env")
    if env_id is None:
        raise ExportError(f"{path} is a bare model (no zoo run folder around it): pass --env (and --env-kwargs it was trained with)")
    if path.is_dir():
        if run_dir is None:
            raise ExportError(f"{path} is a folder but not a zoo run (no <env>/args.yml in it)")
        path = _model_in_run(run_dir, env_id, best)
    if config.get("normalize"):
        raise ExportError(f"{run_dir} trained with VecNormalize (normalize: {config['normalize']}); exporting its statistics is not supported")
    algo = algo or args.get("algo") or detect_algo(path)
    classes = algorithm_classes()
    if algo not in classes:
        raise ExportError(f"algorithm {algo!r} does not export; exportable: {sorted(classes)}")
    kwargs = {**(config.get("env_kwargs") or {}), **(env_kwargs or {})}
    try:
        model = classes[algo].load(path, device="cpu")
    except Exception as exc:  # noqa: BLE001 - SB3 raises many kinds; name the file and the class
        raise ExportError(f"cannot load {path} as {algo} ({classes[algo].__name__}): {type(exc).__name__}: {exc}") from exc
    return ExportSource(model, algo, env_id, kwargs, path, run_dir, config or None)
