"""Helpers shared across the test packages."""

from __future__ import annotations

import numpy as np
import pytest

from stack.core.kinematics import state_from_trailer
from stack.core.reference import Reference
from stack.core.vehicle import VehicleParams


@pytest.fixture
def out_and_back():
    """A factory of references of the default rig at 0.1 s: the trailer pulled straight forward along +x at
    1 m/s for ``forward`` samples, a stop of ``rest`` samples, then reversed straight back for ``back`` samples."""

    def make(forward: int = 30, rest: int = 5, back: int = 30) -> Reference:
        p, dt = VehicleParams(), 0.1
        speed = np.concatenate((np.full(forward, 1.0), np.zeros(rest), np.full(back, -1.0), [0.0]))
        trailer_x = np.concatenate(([0.0], np.cumsum(speed[:-1] * dt)))
        x = np.array([state_from_trailer(tx, 0.0, 0.0, 0.0, p) for tx in trailer_x])
        return Reference.from_samples(dt * np.arange(len(speed)), x, np.column_stack((speed, np.zeros_like(speed))), p)

    return make
