"""Inverse kinematics through the trailer's virtual steering angle, paper eqs. (7)-(11) and (15)-(17).

Every relation here holds for a signed hitch offset ``L_H`` (behind, on or ahead of the rear axle) except eq.
(10), :func:`steer_for_virtual`, which divides by ``L_H``: with the hitch on the axle the virtual steer is the
hitch angle whatever the front wheels do (eq. 15 degenerates to ``delta_T = hitch``), so no front steer
realises any other one. :func:`steer_for_hitch_rate` is the inverse that holds for every ``L_H``: the front
steer that turns the hitch angle at a chosen rate.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from stack.core.kinematics import NUMPY_MATH, rates, trailer_speed
from stack.core.vehicle import VehicleParams


def rear_speed_for_trailer_speed(v_t, hitch, delta_t, m: Any = NUMPY_MATH):
    """Eq. (9) solved for V_R: the rear-axle speed that gives trailer speed ``v_t``."""
    return v_t * (m.cos(hitch) + m.sin(hitch) * m.tan(delta_t))


def trailer_speed_for_rear_speed(v_r, hitch, delta_t, m: Any = NUMPY_MATH):
    """Eq. (9): trailer axle speed V_T from rear-axle speed V_R under virtual steer ``delta_t``."""
    return v_r / (m.cos(hitch) + m.sin(hitch) * m.tan(delta_t))


def steer_for_virtual(hitch, delta_t, p: VehicleParams, m: Any = NUMPY_MATH):
    """Eq. (10): the front steer angle that realises virtual steer ``delta_t`` at hitch angle ``hitch``.

    Defined for ``L_H != 0`` (a negative ``L_H`` flips the steer's sign); with ``L_H = 0`` only
    ``delta_t = hitch`` is realisable and this raises (a symbolic ``L_H`` is the caller's to keep from 0).
    """
    if isinstance(p.hitch_offset, (int, float)) and p.hitch_offset == 0.0:
        raise ValueError("eq. (10) needs a hitch offset: on the axle the virtual steer is the hitch angle")
    s, c, t = m.sin(hitch), m.cos(hitch), m.tan(delta_t)
    return m.atan(p.wheelbase / p.hitch_offset * (s - c * t) / (c + s * t))


def virtual_for_steer(hitch, delta_f, p: VehicleParams, m: Any = NUMPY_MATH):
    """Eq. (15): the virtual steer angle produced by front steer ``delta_f`` at hitch angle ``hitch``.

    Eq. (15) is ``tan(hitch - atan(L_H / L tan(delta_f)))`` inside its atan; written as the difference it
    holds at every hitch angle, where the ratio form wraps once its denominator changes sign (~70 deg).
    """
    return hitch - m.atan(p.hitch_offset / p.wheelbase * m.tan(delta_f))


def virtual_steer_bounds(hitch, p: VehicleParams, m: Any = NUMPY_MATH):
    """Eq. (15) at the steering limits: ``(delta_T,lb1, delta_T,ub1)``, the range the car can realise."""
    a = virtual_for_steer(hitch, -p.max_steer, p, m)
    b = virtual_for_steer(hitch, p.max_steer, p, m)
    return m.fmin(a, b), m.fmax(a, b)


def admissible_virtual_steer(hitch, p: VehicleParams, m: Any = NUMPY_MATH):
    """Eq. (16): ``[delta_T,min, delta_T,max]``, the realisable range cut to ``|delta_T| <= max_virtual_steer``.

    Where the two ranges do not meet (at extreme hitch angles) the returned ``lo > hi``.
    """
    lb1, ub1 = virtual_steer_bounds(hitch, p, m)
    return m.fmax(lb1, -p.max_virtual_steer), m.fmin(ub1, p.max_virtual_steer)


def intermediate_virtual_steer(hitch, p: VehicleParams):
    """Eq. (17): the mid-point of the admissible virtual steer range."""
    lo, hi = admissible_virtual_steer(hitch, p)
    return 0.5 * (lo + hi)


def actual_virtual_steer(x: np.ndarray, u: np.ndarray, p: VehicleParams):
    """Eq. (11): the virtual steer angle the model actually shows, from the hitch-point velocity direction.

    ``atan(Ydot_H / Xdot_H) - psi2`` with the hitch velocity of the trailer's rigid body; the ratio form
    (atan, not atan2) keeps reverse motion, where the hitch moves backwards, at small angles as in the paper.
    """
    psi1, psi2 = x[..., 2], x[..., 3]
    v_t = trailer_speed(psi1, psi2, u[..., 0], u[..., 1], p)
    dpsi2 = rates(psi1, psi2, u[..., 0], u[..., 1], p)[3]
    lt = p.trailer_wheelbase
    num = v_t * np.sin(psi2) + lt * dpsi2 * np.cos(psi2)
    den = v_t * np.cos(psi2) - lt * dpsi2 * np.sin(psi2)
    a = np.arctan(num / den) - psi2
    return (a + 0.5 * np.pi) % np.pi - 0.5 * np.pi


def steer_for_hitch_rate(hitch, rate, p: VehicleParams, m: Any = NUMPY_MATH):
    """The front steer at which the hitch angle changes by ``rate`` [rad/m] per metre of rear-axle travel.

    Eqs. (3) and (6): ``d(hitch)/dt = v_r / L (tan(delta_f) (1 + L_H cos(hitch) / L_T) - L sin(hitch) / L_T)``,
    solved for ``delta_f`` with ``d(hitch)/dt = v_r rate``; it holds for every sign of ``L_H`` while
    ``L_T + L_H cos(hitch) > 0`` (the trailer axle behind the hitch's foot on the car axis, which the scenario
    reader's geometry check guarantees for ``L_H > -L_T``). ``rate`` 0 gives the steer that holds the hitch.
    """
    lt = p.trailer_wheelbase
    return m.atan((p.wheelbase * rate + p.wheelbase * m.sin(hitch) / lt) / (1.0 + p.hitch_offset * m.cos(hitch) / lt))


def steady_hitch(delta_t, p: VehicleParams, m: Any = NUMPY_MATH):
    """The hitch angle at which the rig turns rigidly with virtual steer ``delta_t`` (hitch rate zero).

    At a rigid turn the trailer's axle, hitch and the car's rear axle share one centre: ``L_T sin(hitch -
    delta_t) = L_H sin(delta_t)`` (eq. 15 with the steer of :func:`steer_for_hitch_rate` at rate 0), for every
    sign of ``L_H``; with ``L_H = 0`` the hitch angle is the virtual steer.
    """
    return delta_t + m.asin(m.fmax(-1.0, m.fmin(1.0, m.sin(delta_t) * p.hitch_offset / p.trailer_wheelbase)))
