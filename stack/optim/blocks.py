"""Problem blocks on the rig model: its discrete stage, and clearance rows from a distance field (exact or affine)."""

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


def plant_function(p: VehicleParams, dt: float, substeps: int, steer_lag: float = 0.0) -> ca.Function:
    """One period of the plant, limits applied: ``P(z[5], u[2], gain, offset, rate[4]) -> z+[5]`` with ``z = (x,
    steer)``, the speed scaled by ``gain``, ``offset`` added to the wheel angle and ``rate`` to the state rates
    (:func:`stack.core.rig.advance` evaluated by CasADi: some fifty times faster than on numpy scalars)."""
    z, u, gain, offset, rate = (ca.SX.sym(n, k) for n, k in (("z", 5), ("u", 2), ("gain", 1), ("offset", 1),
                                                             ("rate", 4)))
    x_next, steer_next = advance(tuple(z[i] for i in range(4)), z[4], u[0], u[1], dt, substeps, p, casadi_math(),
                                 speed_gain=gain, wheel_offset=offset, rate=tuple(rate[i] for i in range(4)),
                                 steer_lag=steer_lag)
    return ca.Function("plant", [z, u, gain, offset, rate], [ca.vertcat(*x_next, steer_next)])


def replay_function(p: VehicleParams, dt: float, substeps: int, steps: int) -> ca.Function:
    """The plant's replay of ``steps`` commands, limits applied, nothing disturbing it: ``R(z0[5], u[2, steps])
    -> z[5, steps]`` with ``z = (x, steer)`` after each period (one call instead of a Python loop over periods)."""
    z, u = ca.SX.sym("z", 5), ca.SX.sym("u", 2)
    undisturbed = ca.Function("step", [z, u], [plant_function(p, dt, substeps)(z, u, 1.0, 0.0, ca.DM.zeros(4))])
    return undisturbed.mapaccum("replay", steps)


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


def linearise_clearance(field: DistanceField, points: np.ndarray) -> np.ndarray:
    """Affine models ``(g_x, g_y, a)[..., 3]`` of the distance field at ``points[..., 2]``: clearance ~ g . c + a.

    The gradient is a central difference over one cell each way, which smooths the cell-level ripple of
    the distance transform; ``a`` makes the model exact at the point itself.
    """
    h = field.resolution
    offsets = np.array([[0.0, 0.0], [h, 0.0], [-h, 0.0], [0.0, h], [0.0, -h]])
    # One interpolation call for the point and its four neighbours (the per-call overhead dominates here).
    d0, xp, xm, yp, ym = field.at(points[None] + offsets.reshape((5,) + (1,) * (points.ndim - 1) + (2,)))
    gx = (xp - xm) / (2.0 * h)
    gy = (yp - ym) / (2.0 * h)
    a = d0 - gx * points[..., 0] - gy * points[..., 1]
    return np.stack((gx, gy, a), axis=-1)


def affine_clearance(models: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The clearance ``[...]`` the affine models ``[..., 3]`` of :func:`linearise_clearance` give at ``points[..., 2]``."""
    return np.einsum("...i,...i->...", models[..., :2], points) + models[..., 2]


def body_soft_min_np(gaps: np.ndarray, n_car: int, sharpness: float) -> np.ndarray:
    """``[..., 2]`` :func:`body_soft_min` in numpy: the soft-min of each body's disc gaps ``gaps[..., D]`` (car
    discs first)."""
    return np.stack((soft_min_np(gaps[..., :n_car], sharpness), soft_min_np(gaps[..., n_car:], sharpness)), axis=-1)


def disc_gaps(z, cover: DiscCover, p: VehicleParams, margin: float, clearance) -> list:
    """Each disc's clearance beyond its radius and ``margin`` at state ``z[:4]``; ``clearance(j, x, y)`` measures."""
    xs, ys = cover.centres_xy(z[0], z[1], z[2], z[3], p, casadi_math())
    radii = cover.radii
    return [clearance(j, xs[j], ys[j]) - float(radii[j]) - margin for j in range(cover.count)]


def body_soft_min(gaps: list, cover: DiscCover, shift, sharpness: float):
    """``[car, trailer]`` soft-min of the disc gaps per body (one row per body, see the tracker's OCP)."""
    n_car = len(cover.car_offsets)
    return ca.vertcat(soft_min(gaps[:n_car], shift[0], sharpness), soft_min(gaps[n_car:], shift[1], sharpness))
