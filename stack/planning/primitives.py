"""Motion primitives: reverse moves steered through the trailer's virtual steering angle, forward moves.

A reverse primitive holds a virtual steer ``delta_T`` and re-maps it to ``(v_r, delta_f)`` with eqs.
(9)-(10) at every sample, so the trailer drives (almost exactly) an arc of radius ``L_T / tan(delta_T)``
whatever the hitch does, and the hitch, led by the trailer, settles instead of folding. All primitives
of a node roll out together, vectorised over the primitive axis, through the one sample loop
:func:`drive` that the goal connection (:mod:`stack.planning.shot`) drives too.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from stack.core.inverse import admissible_virtual_steer, rear_speed_for_trailer_speed, steer_for_virtual
from stack.core.rig import hold
from stack.core.vehicle import VehicleParams

STEER_TOLERANCE = 1e-9
"""How far past its limit [rad] a required front steer may be and still count as realisable (then clipped)."""

Command = Callable[[int, np.ndarray], tuple[np.ndarray, np.ndarray]]
"""``command(k, x[P, 4]) -> (u[P, 2], active[P])``: the inputs of sample ``k`` and which rollouts still move."""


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


def drive(x0: np.ndarray, count: int, steps: int, dt: float, command: Command,
          p: VehicleParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Simulate ``count`` rollouts from ``x0`` for ``steps`` samples: ``(x[P, S+1, 4], u[P, S, 2], feasible[P])``.

    At each sample the command's front steer is checked against its limit (where the rollout is active),
    clipped to it and held with the speed over the sample.
    """
    xs = np.empty((count, steps + 1, 4))
    us = np.empty((count, steps, 2))
    x = np.broadcast_to(x0, (count, 4)).copy()
    xs[:, 0] = x
    feasible = np.ones(count, dtype=bool)
    for k in range(steps):
        u, active = command(k, x)
        feasible &= ~active | (np.abs(u[:, 1]) <= p.max_steer + STEER_TOLERANCE)
        u[:, 1] = np.clip(u[:, 1], -p.max_steer, p.max_steer)
        x = hold(x, u, dt, p)
        us[:, k] = u
        xs[:, k + 1] = x
    return xs, us, feasible


def virtual_command(x: np.ndarray, trailer_speed, delta_t: np.ndarray, active: np.ndarray,
                    p: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """Eqs. (9)-(10) at states ``x[P, 4]``: the ``(v_r, delta_f)`` that drive the trailer at ``trailer_speed``
    with virtual steer ``delta_t[P]``; the rear speed is 0 where not ``active``."""
    hitch = x[:, 2] - x[:, 3]
    v_r = np.where(active, rear_speed_for_trailer_speed(trailer_speed, hitch, delta_t), 0.0)
    return np.stack((v_r, steer_for_virtual(hitch, delta_t, p)), axis=-1), active


def virtual_steer_set(hitch: float, count: int, p: VehicleParams) -> np.ndarray:
    """``count`` virtual steers over the admissible range of eq. (16): both extremes, the middle, and between."""
    lo, hi = admissible_virtual_steer(hitch, p)
    if lo > hi:
        return np.zeros(0)
    if count == 1:
        return np.array([hi])
    # np.linspace(hi, lo, count) number for number, without its generality (a call a node; 20 us of it).
    out = np.arange(count) * ((lo - hi) / (count - 1)) + hi
    out[-1] = lo
    return out


def reverse_rollout(x0: np.ndarray, delta_t: np.ndarray, speed: float, dt: float, steps: int,
                    p: VehicleParams) -> Rollout:
    """Reverse primitives at trailer speed ``-speed`` holding each virtual steer of ``delta_t[P]``."""
    n = len(delta_t)
    moving = np.ones(n, dtype=bool)
    xs, us, feasible = drive(x0, n, steps, dt, lambda k, x: virtual_command(x, -speed, delta_t, moving, p), p)
    return Rollout(xs, us, delta_t, np.full(n, -1, dtype=np.int8), feasible)


def forward_rollout(x0: np.ndarray, count: int, speed: float, dt: float, steps: int, p: VehicleParams) -> Rollout:
    """Forward primitives: the car leads, so plain constant front steer over ``count`` values."""
    delta_f = np.linspace(p.max_steer, -p.max_steer, count)
    u = np.stack((np.full(count, speed), delta_f), axis=-1)
    moving = np.ones(count, dtype=bool)
    xs, us, feasible = drive(x0, count, steps, dt, lambda k, x: (u.copy(), moving), p)
    return Rollout(xs, us, delta_f, np.ones(count, dtype=np.int8), feasible)
