"""A few discs covering each body, for cheap clearance constraints against a distance field.

Each body rectangle is cut into equal slices along its axis; one disc per slice, centred on the axis,
with the slice's half-diagonal as radius, so the discs together contain the rectangle. More slices
mean smaller discs (less conservative near obstacles) at the price of more constraint rows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from stack.core.kinematics import NUMPY_MATH
from stack.core.vehicle import VehicleParams


@dataclass(frozen=True, slots=True)
class DiscCover:
    """Disc centres along the two body axes and their radii."""

    car_offsets: np.ndarray
    """``[n_car]`` disc centres ahead of the car's rear axle along its axis [m]."""
    car_radius: float
    """Radius of the car's discs [m]."""
    trailer_offsets: np.ndarray
    """``[n_trailer]`` disc centres ahead of the trailer axle along its axis [m]."""
    trailer_radius: float
    """Radius of the trailer's discs [m]."""

    @property
    def count(self) -> int:
        """Number of discs over both bodies."""
        return len(self.car_offsets) + len(self.trailer_offsets)

    @property
    def radii(self) -> np.ndarray:
        """``[count]`` radii, car discs first."""
        return np.concatenate((np.full(len(self.car_offsets), self.car_radius),
                               np.full(len(self.trailer_offsets), self.trailer_radius)))


def _slices(behind: float, ahead: float, half_width: float, n: int) -> tuple[np.ndarray, float]:
    length = behind + ahead
    seg = length / n
    return -behind + seg * (np.arange(n) + 0.5), float(np.hypot(0.5 * seg, half_width))


def disc_cover(p: VehicleParams, n_car: int = 4, n_trailer: int = 3) -> DiscCover:
    """Cover the car with ``n_car`` and the trailer with ``n_trailer`` discs."""
    if n_car < 1 or n_trailer < 1:
        raise ValueError("each body needs at least one disc")
    car, r_car = _slices(p.rear_overhang, p.wheelbase + p.front_overhang, 0.5 * p.width, n_car)
    tr, r_tr = _slices(p.trailer_rear, p.trailer_front, 0.5 * p.trailer_width, n_trailer)
    for a in (car, tr):
        a.setflags(write=False)
    return DiscCover(car, r_car, tr, r_tr)


def trailer_axle_generic(x_r, y_r, psi1, psi2, p: VehicleParams, m: Any = NUMPY_MATH):
    """Trailer axle centre, the same geometry as :func:`stack.core.kinematics.trailer_axle`, over any math namespace.

    Written out here because the core version stacks numpy arrays and cannot take CasADi symbols.
    """
    x_t = x_r - p.hitch_offset * m.cos(psi1) - p.trailer_wheelbase * m.cos(psi2)
    y_t = y_r - p.hitch_offset * m.sin(psi1) - p.trailer_wheelbase * m.sin(psi2)
    return x_t, y_t


def disc_centres(x_r, y_r, psi1, psi2, cover: DiscCover, p: VehicleParams, m: Any = NUMPY_MATH):
    """Disc centres as two lists (xs, ys), car discs first, over any math namespace."""
    x_t, y_t = trailer_axle_generic(x_r, y_r, psi1, psi2, p, m)
    c1, s1, c2, s2 = m.cos(psi1), m.sin(psi1), m.cos(psi2), m.sin(psi2)
    xs = [x_r + a * c1 for a in cover.car_offsets] + [x_t + b * c2 for b in cover.trailer_offsets]
    ys = [y_r + a * s1 for a in cover.car_offsets] + [y_t + b * s2 for b in cover.trailer_offsets]
    return xs, ys


def disc_centres_array(x: np.ndarray, cover: DiscCover, p: VehicleParams) -> np.ndarray:
    """Disc centres ``[..., count, 2]`` for states ``x[..., 4]`` (numpy)."""
    xs, ys = disc_centres(x[..., 0], x[..., 1], x[..., 2], x[..., 3], cover, p)
    return np.stack((np.stack(xs, axis=-1), np.stack(ys, axis=-1)), axis=-1)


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
