"""Pure-numpy/numba quadrotor dynamics: parameters, SO(3) maps, mixer, EOM and integrator."""

from sb3_quadmarl.dynamics.eom import equations_of_motion, rk4_step
from sb3_quadmarl.dynamics.mixer import allocate_thrusts, mixer_matrix, thrusts_to_wrench, wrench_matrix
from sb3_quadmarl.dynamics.params import QuadrotorParams
from sb3_quadmarl.dynamics.so3 import hat, is_rotation, project_to_so3, rotation_from_euler, rotation_z, vee

__all__ = [
    "QuadrotorParams", "allocate_thrusts", "equations_of_motion", "hat", "is_rotation", "mixer_matrix", "project_to_so3",
    "rk4_step", "rotation_from_euler", "rotation_z", "thrusts_to_wrench", "vee", "wrench_matrix",
]
