"""Tracking errors of the paper, expressed in the goal frame, and the leaky integrals.

The goal frame G is the commanded heading: its first axis is b1d, its third is e3. Rotating
about e3 and translating are symmetries of the dynamics (gravity is along e3), so a policy
that sees errors in G flies the same for any x_d and any b1d.

The code lives in the standalone ``observation_builder`` (numpy only, what a deployed vehicle
runs); the envs use it from here, with the error kernel compiled by numba.
"""

from __future__ import annotations

from numba import njit

from sb3_quadmarl.envs import observation_builder
from sb3_quadmarl.envs.observation_builder import ErrorState, advance_integrals, leaky_integral_step

# the very function the deployed builder runs, compiled: one source for both
compute_errors = njit(cache=True)(observation_builder.compute_errors)

__all__ = ["ErrorState", "advance_integrals", "compute_errors", "leaky_integral_step"]
