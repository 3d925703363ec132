"""sb3_quadmarl: Stable-Baselines3 extension for multi-agent RL low-level quadrotor control.

Importing the package registers ``QuadrotorSARL-v0`` and ``QuadrotorMARL-v0`` with gymnasium and
exports MATD3, CAPSTD3, their policies and the env classes, each imported on first use (building
an env loads no torch). It imports neither rl_zoo3 nor optuna, matplotlib or tensorboard and
patches nothing: :func:`sb3_quadmarl.zoo.register` wires ``matd3`` and ``caps_td3`` into rl_zoo3
(train.py, evaluate.py, benchmarks/reproduce.py and the enjoy/record_video entry points call it).

Imports run one way: a module imports its own layer and those to its left, never one to its
right, at module or function level (tests/test_imports.py checks it, and that there is no circle):
jit <- dynamics <- physics <- validation (option ranges) <- envs <- controllers, evaluation <-
common <- caps_td3, matd3 <- this package <- callbacks, resume, plots, deploy <- zoo (rl_zoo3) <-
zoo_scripts, experiments <- the entry points enjoy, record_video, export, and train.py,
evaluate.py, benchmarks/.
"""

from sb3_quadmarl import jit as _jit  # noqa: F401  (first: numba caches keyed on every inlined source)

import importlib

import gymnasium as gym

__version__ = "0.1.0"

EPISODE_STEPS = 2000  # 10 s at 200 Hz

for _env_id, _entry in (("QuadrotorSARL-v0", "QuadrotorSARLEnv"), ("QuadrotorMARL-v0", "QuadrotorMARLEnv")):
    if _env_id not in gym.registry:
        gym.register(id=_env_id, entry_point=f"sb3_quadmarl.envs:{_entry}", max_episode_steps=EPISODE_STEPS)

# exported name -> the module that defines it (imported when the name is first read)
_EXPORTS = {
    "CAPSTD3": "sb3_quadmarl.caps_td3",
    "CAPSTD3Policy": "sb3_quadmarl.caps_td3",
    "MATD3": "sb3_quadmarl.matd3",
    "MATD3Policy": "sb3_quadmarl.matd3",
    "QuadrotorEnvConfig": "sb3_quadmarl.envs",
    "QuadrotorMARLEnv": "sb3_quadmarl.envs",
    "QuadrotorSARLEnv": "sb3_quadmarl.envs",
    "QuadrotorVecEnv": "sb3_quadmarl.envs",
}


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})


__all__ = ["CAPSTD3", "CAPSTD3Policy", "MATD3", "MATD3Policy", "QuadrotorEnvConfig", "QuadrotorMARLEnv", "QuadrotorSARLEnv", "QuadrotorVecEnv", "__version__"]
