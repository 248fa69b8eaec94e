"""Disc covers (:class:`stack.core.footprint.DiscCover`) as the NMPC needs them: symbolic centres and affine
clearance models of a distance field around given centres.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from stack.core.footprint import DiscCover, disc_cover
from stack.core.kinematics import NUMPY_MATH, trailer_axle_xy
from stack.core.vehicle import VehicleParams

__all__ = ["DiscCover", "disc_centres", "disc_cover", "linearise_clearance"]


def disc_centres(x_r, y_r, psi1, psi2, cover: DiscCover, p: VehicleParams, m: Any = NUMPY_MATH):
    """Disc centres as two lists (xs, ys), car discs first, over any math namespace."""
    x_t, y_t = trailer_axle_xy(x_r, y_r, psi1, psi2, p, m)
    c1, s1, c2, s2 = m.cos(psi1), m.sin(psi1), m.cos(psi2), m.sin(psi2)
    xs = [x_r + a * c1 for a in cover.car_offsets] + [x_t + b * c2 for b in cover.trailer_offsets]
    ys = [y_r + a * s1 for a in cover.car_offsets] + [y_t + b * s2 for b in cover.trailer_offsets]
    return xs, ys


def linearise_clearance(field, points: np.ndarray) -> np.ndarray:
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
