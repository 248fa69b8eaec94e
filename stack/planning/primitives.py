"""Motion primitives: reverse moves steered through the trailer's virtual steering angle, forward moves.

A reverse primitive holds a virtual steer ``delta_T`` and re-maps it to ``(v_r, delta_f)`` with eqs.
(9)-(10) at every sample, so the trailer drives (almost exactly) an arc of radius ``L_T / tan(delta_T)``
whatever the hitch does, and the hitch, led by the trailer, settles instead of folding. All primitives
of a node roll out together, vectorised over the primitive axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.core.inverse import admissible_virtual_steer, rear_speed_for_trailer_speed, steer_for_virtual
from stack.core.kinematics import rk4_step
from stack.core.vehicle import VehicleParams


@dataclass(frozen=True, slots=True)
class Rollout:
    """Primitives simulated from one state."""

    x: np.ndarray
    """``[P, S + 1, 4]`` states, row 0 the start."""
    u: np.ndarray
    """``[P, S, 2]`` the inputs held over each sample."""
    steer: np.ndarray
    """``[P]`` the primitive's steering parameter (virtual steer in reverse, front steer forward) [rad]."""
    gear: np.ndarray
    """``[P]`` -1 reverse, +1 forward."""
    feasible: np.ndarray
    """``[P]`` False where the required front steer left its limit at some sample."""


def virtual_steer_set(hitch: float, count: int, p: VehicleParams) -> np.ndarray:
    """``count`` virtual steers over the admissible range of eq. (16): both extremes, the middle, and between."""
    lo, hi = admissible_virtual_steer(hitch, p)
    if lo > hi:
        return np.zeros(0)
    return np.linspace(hi, lo, count)


def reverse_rollout(x0: np.ndarray, delta_t: np.ndarray, speed: float, dt: float, steps: int,
                    p: VehicleParams) -> Rollout:
    """Reverse primitives at trailer speed ``-speed`` holding each virtual steer of ``delta_t[P]``."""
    n = len(delta_t)
    xs = np.empty((n, steps + 1, 4))
    us = np.empty((n, steps, 2))
    xs[:, 0] = x0
    x = np.broadcast_to(x0, (n, 4)).copy()
    feasible = np.ones(n, dtype=bool)
    for k in range(steps):
        hitch = x[:, 2] - x[:, 3]
        u = np.stack((rear_speed_for_trailer_speed(-speed, hitch, delta_t), steer_for_virtual(hitch, delta_t, p)), -1)
        feasible &= np.abs(u[:, 1]) <= p.max_steer + 1e-9
        u[:, 1] = np.clip(u[:, 1], -p.max_steer, p.max_steer)
        x = rk4_step(x, u, dt, p)
        us[:, k] = u
        xs[:, k + 1] = x
    return Rollout(xs, us, delta_t, np.full(n, -1, dtype=np.int8), feasible)


def forward_rollout(x0: np.ndarray, count: int, speed: float, dt: float, steps: int, p: VehicleParams) -> Rollout:
    """Forward primitives: the car leads, so plain constant front steer over ``count`` values."""
    delta_f = np.linspace(p.max_steer, -p.max_steer, count)
    u = np.stack((np.full(count, speed), delta_f), axis=-1)
    xs = np.empty((count, steps + 1, 4))
    xs[:, 0] = x0
    x = np.broadcast_to(x0, (count, 4)).copy()
    for k in range(steps):
        x = rk4_step(x, u, dt, p)
        xs[:, k + 1] = x
    us = np.broadcast_to(u[:, None, :], (count, steps, 2)).copy()
    return Rollout(xs, us, delta_f, np.ones(count, dtype=np.int8), np.ones(count, dtype=bool))
