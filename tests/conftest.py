import numpy as np
import pytest

import sb3_quadmarl  # noqa: F401  (registers the envs)
from sb3_quadmarl.dynamics import QuadrotorParams
from sb3_quadmarl.physics import ODEBackend, QuadrotorState


@pytest.fixture
def params() -> QuadrotorParams:
    return QuadrotorParams()


def rest_state(x=(0.0, 0.0, 0.0), R=None, W=(0.0, 0.0, 0.0), v=(0.0, 0.0, 0.0)) -> QuadrotorState:
    return QuadrotorState(np.array(x, float), np.array(v, float), np.eye(3) if R is None else np.array(R, float), np.array(W, float))


def make_backend(state: QuadrotorState, params: QuadrotorParams, n: int = 1) -> ODEBackend:
    backend = ODEBackend(n, 0.005)
    for k in range(n):
        backend.reset(k, state, params)
    return backend
