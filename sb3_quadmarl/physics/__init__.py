"""Physics backends behind one interface; select one with the env kwarg ``physics=``."""

from sb3_quadmarl.physics.base import PhysicsBackend, QuadrotorState, make_backend, register_backend
from sb3_quadmarl.physics.ode import ODEBackend

register_backend("ode", ODEBackend)

__all__ = ["ODEBackend", "PhysicsBackend", "QuadrotorState", "make_backend", "register_backend"]
