"""The reproduction plan: methods, budgets and evaluation settings read from one YAML file
(``zoo_configs/reproduce.yml``), expanded into independent runs (one per method and seed)."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml

from sb3_quadmarl.physics import backend_names
from sb3_quadmarl.zoo import CONFIG_DIR, TASK_OF_ENV, ConfigError

PLAN_FILE = CONFIG_DIR / "reproduce.yml"


@dataclass(frozen=True)
class Method:
    """One training scheme. :param name: ``sarl``, ``dtde`` or ``ctde``. :param algo: zoo
    algorithm name. :param env: env id. :param conf: zoo config file (relative to ``zoo_configs/``)."""

    name: str
    algo: str
    env: str
    conf: str

    @property
    def conf_path(self) -> Path:
        path = Path(self.conf)
        return path if path.is_absolute() else CONFIG_DIR / path

    @property
    def task(self) -> str:
        return TASK_OF_ENV[self.env]


@dataclass(frozen=True)
class Evaluation:
    """:param eval_freq: env steps between noise-free evaluations (learning curves).
    :param n_eval_episodes: episodes per evaluation. :param checkpoint_freq: env steps between
    resumable checkpoints. :param protocol_starts: starts per psi0 of the final protocol.
    :param yaw0_deg: initial heading errors. :param physics: backends of the final protocol.
    :param trajectory_start: protocol start recorded for the trajectory figure."""

    eval_freq: int = 10_000
    n_eval_episodes: int = 5
    checkpoint_freq: int = 20_000
    protocol_starts: int = 100
    yaw0_deg: tuple[float, ...] = (30.0, 150.0)
    physics: tuple[str, ...] = ("ode", "pybullet")
    trajectory_start: int = 0


@dataclass(frozen=True)
class RunSpec:
    """One training run: a method, a seed, a step budget and hyperparameter overrides."""

    method: Method
    seed: int
    n_timesteps: int
    hyperparams: dict[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return f"{self.method.name}_seed{self.seed}"


@dataclass(frozen=True)
class Plan:
    budget: str
    runs: list[RunSpec]
    evaluation: Evaluation


def _checked(section: dict, allowed: set[str], where: str) -> dict:
    if not isinstance(section, dict):
        raise ConfigError(f"{where} must be a mapping, got {type(section).__name__}")
    unknown = sorted(set(section) - allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; valid: {sorted(allowed)}")
    return section


def load_plan(
    budget: str,
    path: Path = PLAN_FILE,
    methods: list[str] | None = None,
    seeds: list[int] | None = None,
    n_timesteps: int | None = None,
    hyperparams: dict[str, Any] | None = None,
    evaluation: dict[str, Any] | None = None,
) -> Plan:
    """The runs of ``budget``, optionally narrowed (methods, seeds) or overridden (steps,
    hyperparameters, evaluation settings). Runs are ordered seed-major, so that every method
    has results early."""
    if not Path(path).exists():
        raise ConfigError(f"plan file {path} does not exist")
    data = _checked(yaml.safe_load(Path(path).read_text()), {"methods", "budgets", "evaluation"}, str(path))
    all_methods = {
        name: Method(name=name, **_checked(m, {"algo", "env", "conf"}, f"{path}: methods.{name}"))
        for name, m in data["methods"].items()
    }
    budgets = data["budgets"]
    if budget not in budgets:
        raise ConfigError(f"unknown budget {budget!r}; {path} has {sorted(budgets)}")
    b = _checked(budgets[budget], {"n_timesteps", "seeds", "hyperparams"}, f"{path}: budgets.{budget}")
    eval_keys = {f.name for f in fields(Evaluation)}
    ev = {**_checked(data.get("evaluation", {}), eval_keys, f"{path}: evaluation"), **_checked(evaluation or {}, eval_keys, "evaluation override")}
    for key in ("yaw0_deg", "physics"):
        if key in ev:
            ev[key] = tuple(ev[key])
    unknown_physics = sorted(set(ev.get("physics", ())) - set(backend_names()))
    if unknown_physics:  # found now, not after hours of training
        raise ConfigError(f"evaluation: unknown physics backend(s) {unknown_physics}; available: {backend_names()}")
    chosen = list(all_methods) if methods is None else methods
    for name in chosen:
        if name not in all_methods:
            raise ConfigError(f"unknown method {name!r}; choose from {list(all_methods)}")
    steps = int(n_timesteps if n_timesteps is not None else b["n_timesteps"])
    overrides = {**(b.get("hyperparams") or {}), **(hyperparams or {})}
    if "buffer_size" in overrides:  # a buffer larger than the run is only a larger checkpoint
        overrides["buffer_size"] = min(int(overrides["buffer_size"]), max(steps, 1))
    runs = [
        RunSpec(all_methods[m], int(seed), steps, overrides)
        for seed in (b["seeds"] if seeds is None else seeds)
        for m in chosen
    ]
    return Plan(budget, runs, Evaluation(**ev))
