"""sb3_quadmarl: Stable-Baselines3 extension for multi-agent RL low-level quadrotor control.

Importing the package registers ``QuadrotorSARL-v0`` and ``QuadrotorMARL-v0`` with gymnasium, and
``caps_td3`` and ``matd3`` (with our config names and optuna samplers) with rl_zoo3.
"""

from sb3_quadmarl import jit as _jit  # noqa: F401  (first: numba caches keyed on every inlined source)

import gymnasium as gym

from sb3_quadmarl.caps_td3 import CAPSTD3, CAPSTD3Policy
from sb3_quadmarl.matd3 import MATD3, MATD3Policy
from sb3_quadmarl.envs import QuadrotorEnvConfig, QuadrotorMARLEnv, QuadrotorSARLEnv, QuadrotorVecEnv

__version__ = "0.1.0"

EPISODE_STEPS = 2000  # 10 s at 200 Hz

for _env_id, _entry in (("QuadrotorSARL-v0", "QuadrotorSARLEnv"), ("QuadrotorMARL-v0", "QuadrotorMARLEnv")):
    if _env_id not in gym.registry:
        gym.register(id=_env_id, entry_point=f"sb3_quadmarl.envs:{_entry}", max_episode_steps=EPISODE_STEPS)

from sb3_quadmarl import zoo as _zoo  # noqa: E402  (after the envs: the zoo module uses them)

_zoo.register()

__all__ = ["CAPSTD3", "CAPSTD3Policy", "MATD3", "MATD3Policy", "QuadrotorEnvConfig", "QuadrotorMARLEnv", "QuadrotorSARLEnv", "QuadrotorVecEnv", "__version__"]
