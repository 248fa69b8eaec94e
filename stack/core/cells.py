"""The one world-to-cell lookup shared by every grid of a map (occupancy, clearance, cost-to-go)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def cell_lookup(values: np.ndarray, origin: tuple[float, float], resolution: float, points: np.ndarray,
                fill) -> np.ndarray:
    """``values[iy, ix]`` of the cell holding each point ``points[..., 2]``; ``fill`` where a point is off the grid.

    Cell ``[iy, ix]`` covers ``origin + resolution * ([ix, iy], [ix + 1, iy + 1])``.
    """
    ix = np.floor((points[..., 0] - origin[0]) / resolution).astype(np.int64)
    iy = np.floor((points[..., 1] - origin[1]) / resolution).astype(np.int64)
    ny, nx = values.shape
    inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
    out = np.full(ix.shape, fill, dtype=values.dtype)
    out[inside] = values[iy[inside], ix[inside]]
    return out


@njit(cache=True)
def cell_value(values, origin_x, origin_y, resolution, px, py, fill):  # pragma: no cover - compiled
    """:func:`cell_lookup` of one point on numbers, for compiled loops."""
    ix = math.floor((px - origin_x) / resolution)
    iy = math.floor((py - origin_y) / resolution)
    if 0 <= ix < values.shape[1] and 0 <= iy < values.shape[0]:
        return values[iy, ix]
    return fill
