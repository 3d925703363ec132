"""The tracking errors (goal frame) and leaky integrals of ``observation_builder``, the error
kernel compiled by numba for the envs."""

from __future__ import annotations

from numba import njit

from sb3_quadmarl.envs import observation_builder
from sb3_quadmarl.envs.observation_builder import ErrorState, advance_integrals, leaky_integral_step

compute_errors = njit(cache=True)(observation_builder.compute_errors)  # the deployed builder's very function

__all__ = ["ErrorState", "advance_integrals", "compute_errors", "leaky_integral_step"]
