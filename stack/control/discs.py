"""Affine clearance models of a distance field around given points, as the NMPC linearises them each step."""

from __future__ import annotations

import numpy as np

from stack.core.footprint import DiscCover, disc_cover

__all__ = ["DiscCover", "disc_cover", "linearise_clearance"]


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
