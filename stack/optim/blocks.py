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


def body_soft_min_and_min_np(gaps: np.ndarray, n_car: int, sharpness: float) -> tuple[np.ndarray, np.ndarray]:
    """``([..., 2], [..., 2])``: :func:`body_soft_min_np` of the disc gaps ``gaps[..., D]`` (car discs first) and each
    body's smallest gap, the shift it uses, in one pass over both bodies (no per-body calls)."""
    starts = np.array([0, n_car])
    m = np.minimum.reduceat(gaps, starts, axis=-1)
    body = np.repeat(np.arange(2), (n_car, gaps.shape[-1] - n_car))
    total = np.add.reduceat(np.exp(-sharpness * (gaps - m[..., body])), starts, axis=-1)
    return m - np.log(total) / sharpness, m


def field_values(field: DistanceField, points: np.ndarray) -> np.ndarray:
    """:meth:`DistanceField.at` (bilinear between cell centres, the edge cells held out to the map's edge, 0 off
    the map and at non-finite points) written as four numpy gathers instead of ``ndimage.map_coordinates``,
    whose per-point cost made it most of the tracker's per-step clearance work (measured 250 us for the
    2,520 points of a step)."""
    d = field.distance
    ny, nx = d.shape
    gx = (points[..., 0] - field.origin[0]) / field.resolution - 0.5
    gy = (points[..., 1] - field.origin[1]) / field.resolution - 0.5
    inside = (gx >= -0.5) & (gx <= nx - 0.5) & (gy >= -0.5) & (gy <= ny - 0.5)
    cx = np.clip(np.where(inside, gx, 0.0), 0.0, nx - 1)
    cy = np.clip(np.where(inside, gy, 0.0), 0.0, ny - 1)
    ix = np.minimum(cx.astype(np.intp), max(nx - 2, 0))
    iy = np.minimum(cy.astype(np.intp), max(ny - 2, 0))
    fx, fy = cx - ix, cy - iy
    flat = d.ravel()
    k = iy * nx + ix
    kx, ky = min(1, nx - 1), nx if ny > 1 else 0
    low = flat[k] * (1.0 - fx) + flat[k + kx] * fx
    high = flat[k + ky] * (1.0 - fx) + flat[k + ky + kx] * fx
    return np.where(inside, low * (1.0 - fy) + high * fy, 0.0)


def linearise_disc_clearance(field: DistanceField, cover: DiscCover, p: VehicleParams, states: np.ndarray,
                             also_at: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every disc's affine clearance model at ``states[..., 4]`` and the disc gaps there and at ``also_at[..., 4]``,
    from one distance-field lookup over every stage and disc.

    Returns ``models[..., D, 3]`` as :func:`linearise_clearance` gives them at the disc centres of ``states``, the
    gaps beyond radius and ``margin`` at those centres ``[..., D]`` (the models' own value there: they are exact
    at the point), and the gaps of the field at the disc centres of ``also_at`` (``[..., D]`` of its leading
    shape).
    """
    lead, lead_also = states.shape[:-1], also_at.shape[:-1]
    n = int(np.prod(lead, dtype=int))
    both = np.concatenate((np.reshape(states, (n, 4)), np.reshape(also_at, (-1, 4))))
    centres = cover.centres(both, p)  # [n + m, D, 2]
    h = field.resolution
    offsets = np.array([[0.0, 0.0], [h, 0.0], [-h, 0.0], [0.0, h], [0.0, -h]])
    points = np.concatenate(((centres[:n][None] + offsets[:, None, None, :]).reshape((-1,) + centres.shape[1:]),
                             centres[n:]))
    d = field_values(field, points)  # [5 n + m, D]: the stencil of each linearised centre, then the others' centres
    d0, xp, xm, yp, ym = d[:5 * n].reshape((5, n) + d.shape[1:])
    gx = (xp - xm) / (2.0 * h)
    gy = (yp - ym) / (2.0 * h)
    c = centres[:n]
    models = np.stack((gx, gy, d0 - gx * c[..., 0] - gy * c[..., 1]), axis=-1)
    # The gap as the model gives it at the centre (d0 up to rounding; NaN at a non-finite state, as before).
    gap = affine_clearance(models, c) - cover.radii - margin
    other = d[5 * n:] - cover.radii - margin
    return (models.reshape(lead + models.shape[1:]), gap.reshape(lead + gap.shape[1:]),
            other.reshape(lead_also + other.shape[1:]))


def disc_gaps(z, cover: DiscCover, p: VehicleParams, margin: float, clearance) -> list:
    """Each disc's clearance beyond its radius and ``margin`` at state ``z[:4]``; ``clearance(j, x, y)`` measures."""
    xs, ys = cover.centres_xy(z[0], z[1], z[2], z[3], p, casadi_math())
    radii = cover.radii
    return [clearance(j, xs[j], ys[j]) - float(radii[j]) - margin for j in range(cover.count)]


def body_soft_min(gaps: list, cover: DiscCover, shift, sharpness: float):
    """``[car, trailer]`` soft-min of the disc gaps per body (one row per body, see the tracker's OCP)."""
    n_car = len(cover.car_offsets)
    return ca.vertcat(soft_min(gaps[:n_car], shift[0], sharpness), soft_min(gaps[n_car:], shift[1], sharpness))
