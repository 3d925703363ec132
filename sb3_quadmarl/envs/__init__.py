"""Quadrotor envs: the shared core, the SARL and joint-action MARL tasks, and a batched VecEnv."""

from sb3_quadmarl.envs.config import InitialStateDistribution, QuadrotorEnvConfig
from sb3_quadmarl.envs.core import QuadrotorCore
from sb3_quadmarl.envs.gym_env import QuadrotorEnv, QuadrotorMARLEnv, QuadrotorSARLEnv
from sb3_quadmarl.envs.tasks import AgentSpec
from sb3_quadmarl.envs.vec_env import QuadrotorVecEnv

__all__ = [
    "AgentSpec",
    "InitialStateDistribution",
    "QuadrotorCore",
    "QuadrotorEnv",
    "QuadrotorEnvConfig",
    "QuadrotorMARLEnv",
    "QuadrotorSARLEnv",
    "QuadrotorVecEnv",
]
