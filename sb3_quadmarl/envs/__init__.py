"""Quadrotor envs: the shared core, the SARL and joint-action MARL tasks, a batched VecEnv and
PettingZoo views of the MARL env (``parallel_env``, ``aec_env``: the ``marl`` extra)."""

from sb3_quadmarl.envs.config import InitialStateDistribution, QuadrotorEnvConfig
from sb3_quadmarl.envs.core import QuadrotorCore
from sb3_quadmarl.envs.gym_env import QuadrotorEnv, QuadrotorMARLEnv, QuadrotorSARLEnv
from sb3_quadmarl.envs.tasks import AgentSpec


def __getattr__(name: str):
    if name == "QuadrotorVecEnv":  # imported on first use: it is an SB3 VecEnv, and SB3 imports torch
        from sb3_quadmarl.envs.vec_env import QuadrotorVecEnv

        return QuadrotorVecEnv
    if name in ("QuadrotorParallelEnv", "parallel_env", "aec_env"):  # imported on first use: pettingzoo is optional
        from sb3_quadmarl.envs import pettingzoo_env

        return getattr(pettingzoo_env, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["AgentSpec", "InitialStateDistribution", "QuadrotorCore", "QuadrotorEnv", "QuadrotorEnvConfig", "QuadrotorMARLEnv",
           "QuadrotorSARLEnv", "QuadrotorVecEnv"]  # without the PettingZoo views: `import *` works without the extra
