"""Quadrotor envs: the shared core, the SARL and joint-action MARL tasks, and a batched VecEnv."""

from sb3_quadmarl.envs.config import InitialStateDistribution, QuadrotorEnvConfig
from sb3_quadmarl.envs.core import QuadrotorCore
from sb3_quadmarl.envs.gym_env import QuadrotorEnv, QuadrotorMARLEnv, QuadrotorSARLEnv
from sb3_quadmarl.envs.tasks import AgentSpec


def __getattr__(name: str):
    if name == "QuadrotorVecEnv":  # imported on first use: it is an SB3 VecEnv, and SB3 imports torch
        from sb3_quadmarl.envs.vec_env import QuadrotorVecEnv

        return QuadrotorVecEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["AgentSpec", "InitialStateDistribution", "QuadrotorCore", "QuadrotorEnv", "QuadrotorEnvConfig", "QuadrotorMARLEnv",
           "QuadrotorSARLEnv", "QuadrotorVecEnv"]
