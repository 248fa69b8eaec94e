"""Motion primitives: reverse moves steered through the trailer's virtual steering angle, forward moves.

A reverse primitive holds a virtual steer ``delta_T`` and re-maps it to ``(v_r, delta_f)`` with eqs.
(9)-(10) at every sample, so the trailer drives (almost exactly) an arc of radius ``L_T / tan(delta_T)``
whatever the hitch does, and the hitch, led by the trailer, settles instead of folding. That holds for a hitch
behind the rear axle only: on the axle eq. (10) has no answer (the virtual steer is the hitch angle), and ahead
of it the hitch held that way runs away in reverse (the remaining hitch dynamics, ``d(hitch - delta_T)/ds``
proportional to ``(hitch - delta_T) / L_H``, flips sign with ``L_H``). There a primitive steers the hitch
angle towards the one at which the rig turns rigidly at its virtual steer (:func:`reverse_command`), so
``delta_T`` is where the trailer's curvature settles rather than what it is at every sample. All primitives
of a node roll out together, vectorised over the primitive axis, through the one sample loop
:func:`drive` that the goal connection (:mod:`stack.planning.shot`) drives too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from stack.core.inverse import (admissible_virtual_steer, rear_speed_for_trailer_speed, steady_hitch,
                                steer_for_hitch_rate, steer_for_virtual, virtual_for_steer)
from stack.core.kinematics import NUMPY_MATH, SCALAR_MATH
from stack.core.rig import hold
from stack.core.vehicle import VehicleParams

STEER_TOLERANCE = 1e-9
"""How far past its limit [rad] a required front steer may be and still count as realisable (then clipped)."""

HITCH_GAIN = 1.0
"""[1/m] where the virtual steer is not held exactly (a hitch on or ahead of the rear axle): the hitch angle's
error to its target decays by this much per metre of reverse travel, so a primitive of 1 m covers 63 % of a
change the front steer can make without saturating (more steer saturates sooner; less lags a Dubins word more)."""
HITCH_PREVIEW = 1.0 / HITCH_GAIN
"""[m] how far ahead along a goal connection that hitch steering reads the curvature: a first-order lag of
``1 / HITCH_GAIN`` per metre trails a ramp by that distance."""
STEADY_STEER_FRACTION = 0.9
"""The front steer a rigid turn of the hitch-steering primitives may need, as a fraction of the limit (the rest
corrects the hitch)."""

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


def holds_virtual_steer(p: VehicleParams) -> bool:
    """Whether reverse primitives hold their virtual steer exactly by eq. (10): with the hitch behind the axle, by
    enough that eq. (15)'s band at zero hitch spans at least half the virtual-steer limit.

    A primitive that holds its virtual steer can take it at most the band away from the hitch angle, so with a
    hitch just behind the axle (the band shrinks with ``L_H``: 3.9 deg for a pickup's 0.3 m) a straight trailer
    needs many primitives to reach a turn, and the search runs out of budget; steering the hitch reaches it at the
    steer limit's own pace. (The paper's rig: 20.4 deg against 28.6 deg.)
    """
    band = math.atan(p.hitch_offset / p.wheelbase * math.tan(p.max_steer))
    return p.hitch_offset > 0.0 and band >= 0.5 * p.max_virtual_steer


def reverse_law(p: VehicleParams) -> tuple[float, float]:
    """``(holds, limit)``: 1 where reverse primitives hold their virtual steer exactly
    (:func:`holds_virtual_steer`), else 0, and the hitch-steering primitives' virtual-steer limit
    (:func:`hitch_steering_limit`). What :func:`reverse_command` and :func:`primitive_steer_range` derive from the
    rig by branching and bisection; a compiled kernel takes them as inputs, so that its code holds both laws and a
    new rig builds none."""
    holds = holds_virtual_steer(p)
    return (1.0 if holds else 0.0), (0.0 if holds else hitch_steering_limit(p))


def reverse_command(hitch, trailer_speed, delta_t, p: VehicleParams, m: Any = NUMPY_MATH, law=None):
    """``(v_r, delta_f)`` of a reverse sample aiming the trailer at virtual steer ``delta_t`` at trailer speed
    ``trailer_speed`` (negative), over any math namespace.

    Hitch behind the axle: eqs. (9)-(10), the virtual steer exactly (the steer unclipped, so a caller sees when it
    leaves its limit). On or ahead of it: the front steer (clipped: saturating is how it turns fastest) that
    closes :data:`HITCH_GAIN` of the gap to the steady hitch of ``delta_t`` per metre, and eq. (9) at the virtual
    steer that steer produces, so the trailer still moves at ``trailer_speed``. ``law`` (CasADi symbols of
    :func:`reverse_law`) chooses between the two in the graph instead of here.
    """
    if law is None:
        if holds_virtual_steer(p):
            return _exact_command(hitch, trailer_speed, delta_t, p, m)
        return _hitch_steering_command(hitch, trailer_speed, delta_t, p, m)
    import casadi as ca  # only the symbolic form needs casadi

    holds = law[0] > 0.5
    # eq. (10) divides by L_H: where the law is the other one its branch may be inf, which if_else leaves out.
    exact = _exact_command(hitch, trailer_speed, delta_t, p, m)
    steered = _hitch_steering_command(hitch, trailer_speed, delta_t, p, m)
    return ca.if_else(holds, exact[0], steered[0]), ca.if_else(holds, exact[1], steered[1])


def _exact_command(hitch, trailer_speed, delta_t, p: VehicleParams, m: Any):
    """Eqs. (9)-(10): the command that holds the virtual steer exactly (a hitch behind the axle)."""
    return rear_speed_for_trailer_speed(trailer_speed, hitch, delta_t, m), steer_for_virtual(hitch, delta_t, p, m)


def _hitch_steering_command(hitch, trailer_speed, delta_t, p: VehicleParams, m: Any):
    """The command that steers the hitch towards the steady hitch of ``delta_t`` (see :func:`reverse_command`)."""
    rate = HITCH_GAIN * (hitch - steady_hitch(delta_t, p, m))  # d(hitch)/dt = v_r rate: decays in reverse
    steer = m.clip(steer_for_hitch_rate(hitch, rate, p, m), -p.max_steer, p.max_steer)
    return rear_speed_for_trailer_speed(trailer_speed, hitch, virtual_for_steer(hitch, steer, p, m), m), steer


def hitch_steering_limit(p: VehicleParams) -> float:
    """The largest virtual steer [rad] the hitch-steering primitives aim at: at most ``max_virtual_steer``, with a
    rigid turn needing at most :data:`STEADY_STEER_FRACTION` of the steer limit and a hitch within ``max_hitch``."""

    def fits(delta_t: float) -> bool:
        hitch = steady_hitch(delta_t, p, SCALAR_MATH)
        steer = steer_for_hitch_rate(hitch, 0.0, p, SCALAR_MATH)
        return abs(steer) <= STEADY_STEER_FRACTION * p.max_steer and abs(hitch) <= p.max_hitch

    if fits(p.max_virtual_steer):
        return p.max_virtual_steer
    lo, hi = 0.0, p.max_virtual_steer
    for _ in range(50):  # bisection: the steady steer and hitch grow with the virtual steer
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return lo


def primitive_steer_range(hitch, p: VehicleParams, m: Any = NUMPY_MATH, law=None):
    """``(lo, hi)`` the virtual steers a node's reverse primitives span: eq. (16) where they hold it exactly (``lo >
    hi`` where there is none), else ``+-`` :func:`hitch_steering_limit` at every hitch. ``law`` as for
    :func:`reverse_command`."""
    if law is None:
        if holds_virtual_steer(p):
            return admissible_virtual_steer(hitch, p, m)
        limit = hitch_steering_limit(p)
        return 0.0 * hitch - limit, 0.0 * hitch + limit
    import casadi as ca

    holds = law[0] > 0.5
    lo, hi = admissible_virtual_steer(hitch, p, m)
    return ca.if_else(holds, lo, -law[1]), ca.if_else(holds, hi, law[1])


def virtual_command(x: np.ndarray, trailer_speed, delta_t: np.ndarray, active: np.ndarray,
                    p: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """:func:`reverse_command` at states ``x[P, 4]``: the ``(v_r, delta_f)`` that drive the trailer at
    ``trailer_speed`` towards virtual steer ``delta_t[P]``; the rear speed is 0 where not ``active``."""
    hitch = x[:, 2] - x[:, 3]
    v_r, steer = reverse_command(hitch, trailer_speed, delta_t, p)
    return np.stack(np.broadcast_arrays(np.where(active, v_r, 0.0), steer), axis=-1), active


def virtual_steer_set(hitch: float, count: int, p: VehicleParams) -> np.ndarray:
    """``count`` virtual steers over :func:`primitive_steer_range` (eq. 16 for a hitch behind the axle): both
    extremes, the middle, and between."""
    lo, hi = primitive_steer_range(hitch, p)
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
