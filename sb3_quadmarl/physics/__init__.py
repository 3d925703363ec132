"""Physics backends behind one interface; select one with the env kwarg ``physics=``."""

from sb3_quadmarl.physics.base import PhysicsBackend, QuadrotorState, backend_names, make_backend, register_backend
from sb3_quadmarl.physics.ode import ODEBackend


def _pybullet(**kwargs):
    from sb3_quadmarl.physics.pybullet_backend import PyBulletBackend  # imports pybullet only when asked

    return PyBulletBackend(**kwargs)


register_backend("ode", ODEBackend)
register_backend("pybullet", _pybullet)

__all__ = ["ODEBackend", "PhysicsBackend", "QuadrotorState", "backend_names", "make_backend", "register_backend"]
