"""sb3_quadmarl: Stable-Baselines3 extension for multi-agent RL low-level quadrotor control.

Importing the package registers ``QuadrotorSARL-v0`` and ``QuadrotorMARL-v0`` with gymnasium and
exports the classes below (each imported on first use, so that building an env or flying an
exported actor never loads torch). It imports neither rl_zoo3 nor optuna, matplotlib or
tensorboard, and patches nothing: :func:`sb3_quadmarl.zoo.register` wires ``caps_td3`` and
``matd3`` into rl_zoo3 (train.py, evaluate.py and the enjoy/record_video entry points call it).

Imports run one way, from a layer to those below it, never up (tests/test_imports.py checks it):

1. ``jit`` (numba's cache, imported first), ``dynamics``, ``physics``;
2. ``validation`` (the option ranges; it reads the physics registry), then ``envs``;
3. ``controllers`` and ``evaluation`` (they fly envs), then ``common`` (the shared TD3 pieces),
   then the algorithms ``caps_td3`` and ``matd3``, then this package's exports;
4. ``callbacks``, ``resume``, ``plots``, ``deploy`` (the library on top of the algorithms);
5. ``zoo`` (rl_zoo3), then ``zoo_scripts`` and ``experiments``, then the entry points ``enjoy``,
   ``record_video``, ``export`` and the scripts train.py, evaluate.py, benchmarks/.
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
