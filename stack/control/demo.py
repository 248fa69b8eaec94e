"""A scenario-free reference for demos, tests and the benchmark: the rig reversing along a smooth S-curve."""

from __future__ import annotations

import numpy as np

from stack.core.inverse import rear_speed_for_trailer_speed, steer_for_virtual
from stack.core.kinematics import state_from_trailer
from stack.core.rig import hold
from stack.core.reference import Reference
from stack.core.vehicle import VehicleParams


def reverse_s_curve(vehicle: VehicleParams, duration: float = 15.0, dt: float = 0.1, trailer_speed: float = -1.0,
                    amplitude: float = 0.2, period: float = 10.0, substeps: int = 10) -> Reference:
    """Integrate the core model in reverse under a sinusoidal virtual (trailer) steer.

    The trailer is steered through the paper's inverse kinematics (eqs. 9-10): each sample turns the virtual
    steer ``amplitude * sin(2 pi t / period)`` [rad] into the front steer and rear speed that realise it, so
    the reversing trailer follows a smooth S without jackknifing. Starts with the trailer axle at the
    origin heading along +x (moving towards -x); the last sample rests.
    """
    n = int(round(duration / dt))
    t = dt * np.arange(n + 1)
    x = np.zeros((n + 1, 4))
    u = np.zeros((n + 1, 2))
    x[0] = state_from_trailer(0.0, 0.0, 0.0, 0.0, vehicle)
    for k in range(n):
        hitch = x[k, 2] - x[k, 3]
        delta_t = amplitude * np.sin(2.0 * np.pi * t[k] / period)
        u[k] = (rear_speed_for_trailer_speed(trailer_speed, hitch, delta_t),
                np.clip(steer_for_virtual(hitch, delta_t, vehicle), -vehicle.max_steer, vehicle.max_steer))
        xk = x[k]
        for _ in range(substeps):
            xk = hold(xk, u[k], dt / substeps, vehicle)
        x[k + 1] = xk
    return Reference.from_samples(t, x, u, vehicle)


def straight_reverse(vehicle: VehicleParams, duration: float = 10.0, dt: float = 0.1,
                     speed: float = -1.0) -> Reference:
    """The rig reversing straight along -x from the origin (trailer axle at the origin at t = 0)."""
    n = int(round(duration / dt))
    t = dt * np.arange(n + 1)
    x0 = state_from_trailer(0.0, 0.0, 0.0, 0.0, vehicle)
    x = np.tile(x0, (n + 1, 1))
    x[:, 0] += speed * t
    u = np.zeros((n + 1, 2))
    u[:-1, 0] = speed
    return Reference.from_samples(t, x, u, vehicle)
