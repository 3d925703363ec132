"""sb3_quadmarl: Stable-Baselines3 extension for multi-agent RL low-level quadrotor control.

Importing the package registers ``QuadrotorSARL-v0`` and ``QuadrotorMARL-v0`` with gymnasium and
exports the algorithms, policies and env classes lazily; it imports no rl_zoo3, optuna,
matplotlib or tensorboard and patches nothing (:func:`sb3_quadmarl.zoo.register` wires the zoo).

Imports run one way (tests/test_imports.py): jit <- dynamics <- physics <- validation <- envs <-
controllers, evaluation <- common <- caps_td3, matd3 <- this package <- callbacks, resume, plots,
deploy <- zoo <- zoo_scripts, experiments <- enjoy, record_video, export, trained_agents, and the scripts.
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
_EXPORTS = {"CAPSTD3": "sb3_quadmarl.caps_td3", "CAPSTD3Policy": "sb3_quadmarl.caps_td3", "MATD3": "sb3_quadmarl.matd3",
            "MATD3Policy": "sb3_quadmarl.matd3", **dict.fromkeys(("QuadrotorEnvConfig", "QuadrotorMARLEnv", "QuadrotorSARLEnv", "QuadrotorVecEnv"), "sb3_quadmarl.envs")}


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})


__all__ = [*_EXPORTS, "__version__"]
