"""What ``import sb3_quadmarl`` loads, the one-way layers of the package's imports, and the
explicit wiring of our algorithms into rl_zoo3."""

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "sb3_quadmarl"

# lowest first; a module may import its own layer and those before it (sb3_quadmarl/__init__.py says why)
LAYERS = [
    {"jit"},
    {"dynamics"},
    {"physics"},
    {"validation"},
    {"envs"},
    {"controllers", "evaluation"},
    {"common"},
    {"caps_td3", "matd3"},
    {""},  # the package itself: the gym registration and the exported classes
    {"callbacks", "resume", "plots", "deploy"},
    {"zoo"},
    {"zoo_scripts", "experiments"},
    {"enjoy", "record_video", "export", "trained_agents"},
]
HEAVY = ("rl_zoo3", "optuna", "matplotlib", "tensorboard")


def python(code: str) -> str:
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


def package_modules() -> dict[str, Path]:
    """Dotted name -> file of every module of the package (a package by its ``__init__.py``)."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def imported_modules(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The package's modules that ``name`` imports anywhere in its file (inside functions too):
    ``import a.b``, ``from a import b`` (b a module or a name in a) and ``importlib.import_module("a.b")``."""

    def known(dotted: str) -> str:
        while dotted and dotted not in modules:
            dotted = dotted.rpartition(".")[0]
        return dotted

    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base for alias in node.names]
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", None)) in ("import_module", "__import__")
              and node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            targets = [node.args[0].value]
        else:
            continue
        found |= {known(t) for t in targets if t == "sb3_quadmarl" or t.startswith("sb3_quadmarl.")}
    return found - {name}


def layer_of(module: str) -> int:
    top = module.split(".")[1] if "." in module else ""
    ranks = [rank for rank, names in enumerate(LAYERS) if top in names]
    assert ranks, f"{module}: sb3_quadmarl.{top} is in no layer; place it in LAYERS here and in sb3_quadmarl/__init__.py's docstring"
    return ranks[0]


@pytest.fixture(scope="module")
def import_graph() -> dict[str, set[str]]:
    modules = package_modules()
    return {name: imported_modules(name, path, modules) for name, path in modules.items()}


def test_importing_the_package_loads_neither_the_zoo_nor_plotting_nor_torch_and_patches_nothing():
    out = json.loads(python(
        "import json, sys\n"
        "import sb3_quadmarl\n"
        f"heavy = [m for m in {HEAVY!r} + ('torch', 'stable_baselines3') if m in sys.modules]\n"
        "import gymnasium as gym\n"
        "env = gym.make('QuadrotorMARL-v0'); env.reset(seed=0); env.step(env.action_space.sample())\n"
        "after_env = [m for m in ('torch', 'rl_zoo3', 'matplotlib') if m in sys.modules]\n"
        "import rl_zoo3, rl_zoo3.exp_manager, rl_zoo3.hyperparams_opt\n"
        "manager = rl_zoo3.exp_manager.ExperimentManager\n"
        "own = [n for n in ('create_callbacks', 'setup_experiment', '_save_config', 'learn', 'save_trained_model')\n"
        "       if getattr(manager, n).__module__ != 'rl_zoo3.exp_manager']\n"
        "print(json.dumps({'heavy': heavy, 'after_env': after_env, 'patched': own, 'spec': env.spec.entry_point,\n"
        "                  'algos': sorted({'matd3', 'caps_td3'} & (set(rl_zoo3.ALGOS) | set(rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER))),\n"
        "                  'exports': [getattr(sb3_quadmarl, n).__name__ for n in sb3_quadmarl.__all__ if n != '__version__']}))\n"
    ))
    assert out["heavy"] == [] and out["after_env"] == []  # building and stepping an env needs neither torch nor the zoo
    assert out["patched"] == [] and out["algos"] == []
    assert out["spec"] == "sb3_quadmarl.envs:QuadrotorMARLEnv"
    assert out["exports"] == ["CAPSTD3", "CAPSTD3Policy", "MATD3", "MATD3Policy", "QuadrotorEnvConfig", "QuadrotorMARLEnv", "QuadrotorSARLEnv", "QuadrotorVecEnv"]


def test_no_module_imports_a_higher_layer(import_graph):
    upward = sorted(f"{name} (layer {layer_of(name)}) imports {target} (layer {layer_of(target)})"
                    for name, targets in import_graph.items() for target in targets if layer_of(target) > layer_of(name))
    assert upward == []


def test_no_import_circle(import_graph):
    # Tarjan's strongly connected components: any of more than one module is a circle
    index, low, stack, on_stack, circles = {}, {}, [], set(), []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in sorted(import_graph[node]):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while not component or component[-1] != node:
                component.append(stack.pop())
                on_stack.discard(component[-1])
            if len(component) > 1:
                circles.append(sorted(component))

    for node in sorted(import_graph):
        if node not in index:
            visit(node)
    assert circles == []


def test_the_layer_check_sees_function_level_and_relative_imports(tmp_path):
    fake = {"sb3_quadmarl.common.x": tmp_path / "x.py", "sb3_quadmarl.matd3": tmp_path / "m.py", "sb3_quadmarl.common": tmp_path / "c.py"}
    fake["sb3_quadmarl.common.x"].write_text("def f():\n    from sb3_quadmarl.matd3 import MATD3\n\ndef g():\n    from ..matd3 import MATD3\n")
    assert imported_modules("sb3_quadmarl.common.x", fake["sb3_quadmarl.common.x"], fake) == {"sb3_quadmarl.matd3"}
    assert layer_of("sb3_quadmarl.matd3") > layer_of("sb3_quadmarl.common.x")


def test_register_wires_our_algorithms_into_the_zoo_once():
    out = json.loads(python(
        "import json\n"
        "import rl_zoo3, rl_zoo3.exp_manager, rl_zoo3.hyperparams_opt\n"
        "from sb3_quadmarl import zoo\n"
        "before = 'matd3' in rl_zoo3.ALGOS or hasattr(rl_zoo3.exp_manager.ExperimentManager.learn, 'zoo_original')\n"
        "zoo.register(); first = dict(vars(rl_zoo3.exp_manager.ExperimentManager))\n"
        "zoo.register()\n"
        "manager = rl_zoo3.exp_manager.ExperimentManager\n"
        "print(json.dumps({'before': before, 'algos': [rl_zoo3.ALGOS[a].__name__ for a in ('matd3', 'caps_td3', 'td3')],\n"
        "                  'sampler': [a in rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER for a in ('matd3', 'caps_td3')],\n"
        "                  'learn': manager.learn.__module__, 'original': manager.learn.zoo_original.__module__,\n"
        "                  'same': first == dict(vars(manager)), 'namespace': 'MATD3Policy' in vars(rl_zoo3.exp_manager)}))\n"
    ))
    assert out["before"] is False  # importing sb3_quadmarl.zoo registers nothing by itself
    assert out["algos"] == ["MATD3", "CAPSTD3", "TD3"] and out["sampler"] == [True, True] and out["namespace"]
    assert out["learn"] == "sb3_quadmarl.zoo" and out["original"] == "rl_zoo3.exp_manager"  # the zoo's own kept beneath ours
    assert out["same"]  # a second call changes nothing
