"""Problem blocks on the rig model: its discrete stage, the hitch bound, and clearance rows from a distance field."""

from __future__ import annotations

import casadi as ca
import numpy as np

from stack.core.footprint import DiscCover
from stack.core.grid import DistanceField
from stack.core.kinematics import casadi_math
from stack.core.rig import advance
from stack.core.vehicle import VehicleParams


def stage_model(p: VehicleParams, dt: float, substeps: int) -> ca.Function:
    """One period of the one rig model: ``F(x[4], steer, v, steer_cmd, bias, gain) -> x+``.

    The actuator ramps from ``steer`` to ``steer_cmd`` over the period, exactly as the plant applies a command
    inside its limits (the callers bound the command instead of clipping it); ``bias`` adds to the wheel angle
    and ``gain`` scales the speed.
    """
    x = ca.SX.sym("x", 4)
    steer, v, cmd, bias, gain = (ca.SX.sym(n) for n in ("steer", "v", "steer_cmd", "bias", "gain"))
    x_next, _ = advance(tuple(x[i] for i in range(4)), steer, v, cmd, dt, substeps, p, casadi_math(),
                        speed_gain=gain, wheel_offset=bias, limits=False)
    return ca.Function("F", [x, steer, v, cmd, bias, gain], [ca.vertcat(*x_next)],
                       ["x", "steer", "v", "steer_cmd", "bias", "gain"], ["x_next"])


def soft_min(values, shift, sharpness: float):
    """``shift - log(sum(exp(-k (v - shift)))) / k``: a smooth lower bound of ``min(values)``, within ln(n)/k."""
    return shift - ca.log(sum(ca.exp(-sharpness * (v - shift)) for v in values)) / sharpness


def soft_min_np(values: np.ndarray, sharpness: float) -> np.ndarray:
    """:func:`soft_min` over the last axis in numpy (shifted by the true minimum, so it never overflows)."""
    m = values.min(axis=-1)
    return m - np.log(np.exp(-sharpness * (values - m[..., None])).sum(axis=-1)) / sharpness


def distance_interpolant(field: DistanceField, method: str = "linear") -> ca.Function:
    """A CasADi function ``(x, y) -> clearance`` interpolating the distance field between cell centres."""
    ny, nx = field.distance.shape
    xs = field.origin[0] + (np.arange(nx) + 0.5) * field.resolution
    ys = field.origin[1] + (np.arange(ny) + 0.5) * field.resolution
    # CasADi wants the first grid axis varying fastest; the field is [iy, ix], so C order does that.
    return ca.interpolant("clearance", method, [xs, ys], np.asarray(field.distance, dtype=float).ravel(order="C"))


def disc_gaps(z, cover: DiscCover, p: VehicleParams, margin: float, clearance) -> list:
    """Each disc's clearance beyond its radius and ``margin`` at state ``z[:4]``; ``clearance(j, x, y)`` measures."""
    xs, ys = cover.centres_xy(z[0], z[1], z[2], z[3], p, casadi_math())
    radii = cover.radii
    return [clearance(j, xs[j], ys[j]) - float(radii[j]) - margin for j in range(cover.count)]


def body_soft_min(gaps: list, cover: DiscCover, shift, sharpness: float):
    """``[car, trailer]`` soft-min of the disc gaps per body (one row per body, see the tracker's OCP)."""
    n_car = len(cover.car_offsets)
    return ca.vertcat(soft_min(gaps[:n_car], shift[0], sharpness), soft_min(gaps[n_car:], shift[1], sharpness))
