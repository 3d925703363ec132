"""The reproduction plan: methods, recipes (a zoo config per method), budgets, evaluation settings and
arms (variants of the recipe, run in ``<runs-dir>/<arm>/``), expanded into one run per method, seed and arm."""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import yaml

from sb3_quadmarl.physics import backend_names
from sb3_quadmarl.zoo import CONFIG_DIR, TASK_OF_ENV, ConfigError

PLAN_FILE = CONFIG_DIR / "reproduce.yml"


@dataclass(frozen=True)
class Method:
    """One training scheme.

    :param name: ``sarl``, ``dtde`` or ``ctde``.
    :param algo: zoo algorithm name.
    :param env: env id.
    :param conf: zoo config file (relative to ``zoo_configs/``).
    :param hyperparams: the method's own overrides of every recipe's config, before the budget's.
    """

    name: str
    algo: str
    env: str
    conf: str
    hyperparams: dict[str, Any] = field(default_factory=dict)

    @property
    def conf_path(self) -> Path:
        return CONFIG_DIR / self.conf  # an absolute conf stays itself

    @property
    def task(self) -> str:
        return TASK_OF_ENV[self.env]


@dataclass(frozen=True)
class Evaluation:
    """How runs are evaluated and checkpointed.

    :param eval_freq: env steps between noise-free evaluations (learning curves).
    :param n_eval_episodes: episodes per evaluation.
    :param checkpoint_freq: env steps between resumable checkpoints.
    :param protocol_starts: starts per psi0 of the final protocol.
    :param yaw0_deg: initial heading errors of the final protocol.
    :param physics: backends of the final protocol.
    :param trajectory_start: protocol start recorded for the trajectory figure.
    """

    eval_freq: int = 10_000
    n_eval_episodes: int = 5
    checkpoint_freq: int = 20_000
    protocol_starts: int = 100
    yaw0_deg: tuple[float, ...] = (30.0, 150.0)
    physics: tuple[str, ...] = ("ode", "pybullet")
    trajectory_start: int = 0


@dataclass(frozen=True)
class Arm:
    """One variant of the recipe.

    :param name: its folder name.
    :param description: what it changes and why.
    :param hyperparams: overrides on top of the budget's.
    :param recipe: the recipe it trains (None: the budget's).
    """

    name: str
    description: str = ""
    hyperparams: dict[str, Any] = field(default_factory=dict)
    recipe: str | None = None


@dataclass(frozen=True)
class RunSpec:
    """One training run.

    :param method: the method (its ``conf`` the recipe's).
    :param seed: the seed.
    :param n_timesteps: env steps to train.
    :param hyperparams: overrides: the budget's, then the arm's, then the command line's.
    :param arm: the arm's name (None: no arm).
    :param recipe: the recipe's name.
    """

    method: Method
    seed: int
    n_timesteps: int
    hyperparams: dict[str, Any] = field(default_factory=dict)
    arm: str | None = None
    recipe: str = "paper"

    @property
    def overrides(self) -> dict[str, Any]:
        """What the run lays over its zoo config: the method's own overrides, then :attr:`hyperparams`."""
        return {**self.method.hyperparams, **self.hyperparams}

    @property
    def name(self) -> str:
        return run_name(self.method.name, self.seed, self.arm)


def run_name(method: str, seed: int, arm: str | None = None) -> str:
    """A run's folder under the runs folder: ``[<arm>/]<method>_seed<k>``."""
    return f"{method}_seed{seed}" if arm is None else f"{arm}/{method}_seed{seed}"


@dataclass(frozen=True)
class Plan:
    budget: str
    runs: list[RunSpec]
    evaluation: Evaluation
    arms: list[Arm] = field(default_factory=list)


def _checked(section: dict, allowed: set[str], where: str) -> dict:
    if not isinstance(section, dict):
        raise ConfigError(f"{where} must be a mapping, got {type(section).__name__}")
    unknown = sorted(set(section) - allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; valid: {sorted(allowed)}")
    return section


def load_plan(budget: str, path: Path = PLAN_FILE, methods: list[str] | None = None, seeds: list[int] | None = None,
              n_timesteps: int | None = None, hyperparams: dict[str, Any] | None = None, evaluation: dict[str, Any] | None = None,
              arms: list[str] | None = None) -> Plan:
    """The runs of ``budget``, ordered seed-major, then arm (every method and arm has results early).

    :param budget: a budget of the plan file.
    :param path: the plan file; one other than reproduce.yml without methods and evaluation takes theirs
        (with methods of its own, reproduce.yml's recipes of those methods).
    :param methods: the methods to run (default: all).
    :param seeds: the seeds to run (default: the budget's).
    :param n_timesteps: env steps per run (default: the budget's).
    :param hyperparams: overrides on top of the budget's and the arm's.
    :param evaluation: overrides of the evaluation settings.
    :param arms: the arms to run (default: all).
    """
    if not Path(path).exists():
        raise ConfigError(f"plan file {path} does not exist")
    data = _checked(yaml.safe_load(Path(path).read_text()), {"methods", "recipes", "budgets", "evaluation", "arms"}, str(path))
    if Path(path).resolve() != PLAN_FILE.resolve() and not {"methods", "evaluation"} <= set(data):
        base = yaml.safe_load(PLAN_FILE.read_text())
        own = data.get("methods")  # a plan of its own methods takes reproduce.yml's recipes for those methods only
        recipes = {name: {m: c for m, c in confs.items() if own is None or m in own} for name, confs in (base.get("recipes") or {}).items()}
        data = {"methods": base["methods"], "recipes": recipes, "evaluation": base.get("evaluation", {}), **data}
    all_methods = {
        name: Method(name=name, **_checked(m, {"algo", "env", "conf", "hyperparams"}, f"{path}: methods.{name}"))
        for name, m in data["methods"].items()
    }
    budgets = data["budgets"]
    if budget not in budgets:
        raise ConfigError(f"unknown budget {budget!r}; {path} has {sorted(budgets)}")
    b = _checked(budgets[budget], {"n_timesteps", "seeds", "hyperparams", "recipe"}, f"{path}: budgets.{budget}")
    eval_keys = {f.name for f in fields(Evaluation)}
    ev = {**_checked(data.get("evaluation", {}), eval_keys, f"{path}: evaluation"), **_checked(evaluation or {}, eval_keys, "evaluation override")}
    ev.update({key: tuple(ev[key]) for key in ("yaw0_deg", "physics") if key in ev})
    if unknown_physics := sorted(set(ev.get("physics", ())) - set(backend_names())):  # found now, not after hours of training
        raise ConfigError(f"evaluation: unknown physics backend(s) {unknown_physics}; available: {backend_names()}")
    chosen = list(all_methods) if methods is None else methods
    if unknown := [name for name in chosen if name not in all_methods]:
        raise ConfigError(f"unknown method {unknown[0]!r}; choose from {list(all_methods)}")
    steps = int(n_timesteps if n_timesteps is not None else b["n_timesteps"])
    all_arms = _arms(data.get("arms"), path)
    if unknown := [name for name in arms or [] if name not in {a.name for a in all_arms}]:
        raise ConfigError(f"unknown arm {unknown[0]!r}; {path} has {[a.name for a in all_arms]}")
    chosen_arms = [a for a in all_arms if arms is None or a.name in arms] or [None]

    def overrides(arm: Arm | None) -> dict[str, Any]:
        merged = {**(b.get("hyperparams") or {}), **(arm.hyperparams if arm else {}), **(hyperparams or {})}
        if "buffer_size" in merged:  # a buffer larger than the run is only a larger checkpoint
            merged["buffer_size"] = min(int(merged["buffer_size"]), max(steps, 1))
        return merged

    recipes = _recipes(data.get("recipes"), all_methods, path)

    def run(name: str, seed: int, arm: Arm | None) -> RunSpec:
        recipe = (arm.recipe if arm else None) or b.get("recipe") or "paper"
        if recipe not in recipes:
            raise ConfigError(f"unknown recipe {recipe!r}; {path} has {sorted(recipes)}")
        if name not in recipes[recipe]:
            raise ConfigError(f"recipe {recipe!r} has no config for method {name!r}")
        method = replace(all_methods[name], conf=recipes[recipe][name])
        return RunSpec(method, int(seed), steps, overrides(arm), None if arm is None else arm.name, recipe)

    runs = [run(m, seed, arm) for seed in (b["seeds"] if seeds is None else seeds) for arm in chosen_arms for m in chosen]
    return Plan(budget, runs, Evaluation(**ev), [a for a in chosen_arms if a is not None])


def _recipes(section: Any, methods: dict[str, Method], path: Path) -> dict[str, dict[str, str]]:
    """Recipe name -> method -> zoo config; ``paper`` is the methods' own."""
    recipes = {"paper": {name: m.conf for name, m in methods.items()}}
    if section is not None and not isinstance(section, dict):
        raise ConfigError(f"{path}: recipes must map a recipe name to a config file per method")
    for name, confs in (section or {}).items():
        if name == "paper":
            raise ConfigError(f"{path}: recipe 'paper' is the methods' own configs and cannot be redefined")
        confs = _checked(confs, set(methods), f"{path}: recipes.{name}")
        for method, conf in confs.items():
            if not (CONFIG_DIR / conf).exists():
                raise ConfigError(f"{path}: recipes.{name}.{method}: config file {CONFIG_DIR / conf} does not exist")
        recipes[name] = dict(confs)
    return recipes


def _arms(section: Any, path: Path) -> list[Arm]:
    if section is not None and not isinstance(section, dict):
        raise ConfigError(f"{path}: arms must be a mapping of arm name to its settings")
    out = []
    for name, arm in (section or {}).items():
        if not isinstance(name, str) or not name.replace("_", "").replace("-", "").isalnum():
            raise ConfigError(f"{path}: arm name {name!r} must be letters, digits, '_' or '-' (it names a folder)")
        arm = _checked(arm or {}, {"description", "hyperparams", "recipe"}, f"{path}: arms.{name}")
        out.append(Arm(name, str(arm.get("description", "")).strip(), dict(arm.get("hyperparams") or {}), arm.get("recipe")))
    return out
