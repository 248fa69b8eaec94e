"""Where the two bodies are: outlines and centre lines from the state, vectorised over states."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from stack.core.footprint_kernels import body_polygons_into, disc_centres_into
from stack.core.geometry import rectangles, separation
from stack.core.kinematics import NUMPY_MATH, trailer_axle, trailer_axle_xy
from stack.core.vehicle import VehicleParams


def car_polygon(x: np.ndarray, p: VehicleParams) -> np.ndarray:
    """Car body outline ``[..., 4, 2]`` (counter-clockwise) for states ``x[..., 4]``."""
    ahead, behind, half_width = body_extents(p)[0]
    return rectangles(x[..., 0], x[..., 1], x[..., 2], ahead, behind, half_width)


def trailer_polygon(x: np.ndarray, p: VehicleParams) -> np.ndarray:
    """Trailer body outline ``[..., 4, 2]`` (counter-clockwise) for states ``x[..., 4]``."""
    t = trailer_axle(x, p)
    ahead, behind, half_width = body_extents(p)[1]
    return rectangles(t[..., 0], t[..., 1], x[..., 3], ahead, behind, half_width)


def body_polygons(x: np.ndarray, p: VehicleParams) -> np.ndarray:
    """Both outlines stacked ``[..., 2, 4, 2]``: index 0 the car (:func:`car_polygon`), 1 the trailer
    (:func:`trailer_polygon`).

    In compiled loops (:func:`~stack.core.footprint_kernels.body_polygons_into`): the exact collision test asks
    this of a few samples at a time, thousands of times a plan, where the numpy form cost 60 us a call.
    """
    x = np.asarray(x, dtype=float)
    flat = np.ascontiguousarray(x.reshape(-1, 4))
    out = np.empty((len(flat), 2, 4, 2))
    car, trailer = body_extents(p)
    body_polygons_into(flat, p.hitch_offset, p.trailer_wheelbase, car, trailer, out)
    return out.reshape(x.shape[:-1] + (2, 4, 2))


POINT_GAP_SMOOTHING = 0.01
"""[m] The corner rounding of :func:`body_point_gaps`: their smooth distances exceed the exact ones by less than
2.2 times this, which the gaps subtract."""


def body_point_gaps(x_r, y_r, psi1, psi2, px, py, p: VehicleParams, m: Any = NUMPY_MATH) -> tuple:
    """``(car, trailer)``: a smooth lower bound of the distance from each body's rectangle to the point ``(px, py)``
    [m], over any math namespace (numpy arrays broadcast; CasADi symbols).

    Smooth so that a solver can use its derivatives, and one term per body and point instead of a disc cover's
    one per disc: the point's offsets beyond the rectangle's half sides along its two axes, each through a smooth
    maximum with zero, combined by their Euclidean norm. Each smoothing adds at most ``POINT_GAP_SMOOTHING``
    (the absolute values) or half of it (the maxima) per axis, so the norm exceeds the exact distance by less
    than ``1.5 sqrt(2)`` times it, and ``2.2`` times it is taken off (measured against the exact distance: 1.7 to
    2.2 cm below it at the default smoothing). Inside a body the value is negative.
    """
    eps = POINT_GAP_SMOOTHING
    tx, ty = trailer_axle_xy(x_r, y_r, psi1, psi2, p, m)
    out = []
    for (ax, ay, yaw), (ahead, behind, half_width) in zip(((x_r, y_r, psi1), (tx, ty, psi2)), body_extents(p)):
        c, s = m.cos(yaw), m.sin(yaw)
        dx, dy = px - ax, py - ay
        along = c * dx + s * dy - 0.5 * (ahead - behind)
        across = c * dy - s * dx
        qx = m.sqrt(along * along + eps * eps) - 0.5 * (ahead + behind)
        qy = m.sqrt(across * across + eps * eps) - half_width
        ox = 0.5 * (qx + m.sqrt(qx * qx + eps * eps))
        oy = 0.5 * (qy + m.sqrt(qy * qy + eps * eps))
        out.append(m.sqrt(ox * ox + oy * oy) - 2.2 * eps)
    return tuple(out)


def body_extents(p: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """Each body's ``(ahead, behind, half width)`` about its axle [m], car then trailer: the outlines'
    rectangles."""
    return (np.array([p.wheelbase + p.front_overhang, p.rear_overhang, 0.5 * p.width]),
            np.array([p.trailer_front, p.trailer_rear, 0.5 * p.trailer_width]))


def cab_polygon(x: np.ndarray, p: VehicleParams) -> np.ndarray:
    """The towing vehicle's cab ``[..., 4, 2]``: its body from the back of the cab (``cab_back`` ahead of the rear
    axle) to the front bumper, what a semitrailer's body must keep clear of over a fifth wheel."""
    return rectangles(x[..., 0], x[..., 1], x[..., 2], p.wheelbase + p.front_overhang, -p.cab_back, 0.5 * p.width)


def self_overlap(x: np.ndarray, p: VehicleParams) -> np.ndarray:
    """Whether the trailer body overlaps the car's (a folded hitch) ``[...]``: the whole car body behind a ball,
    the cab alone over a fifth wheel (the trailer reaches over the chassis behind it)."""
    towing = cab_polygon(x, p) if p.fifth_wheel else car_polygon(x, p)
    return separation(towing, trailer_polygon(x, p)) <= 0.0


def centreline_points(x: np.ndarray, p: VehicleParams, spacing: float) -> np.ndarray:
    """The paper's body reconstruction (Section IV-D, Fig. 9): points ``[..., K, 2]`` along both centre lines.

    The car's runs from rear to front bumper, the trailer's from its rear face to the hitch, at most
    ``spacing`` apart, placed with the transport formula from the axle centres.
    """
    n_car = max(2, int(np.ceil(p.car_length / spacing)) + 1)
    n_tr = max(2, int(np.ceil((p.trailer_rear + p.trailer_wheelbase) / spacing)) + 1)
    s_car = np.linspace(-p.rear_overhang, p.wheelbase + p.front_overhang, n_car)
    s_tr = np.linspace(-p.trailer_rear, p.trailer_wheelbase, n_tr)
    t = trailer_axle(x, p)
    car = x[..., None, :2] + s_car[:, None] * np.stack((np.cos(x[..., 2]), np.sin(x[..., 2])), axis=-1)[..., None, :]
    tr = t[..., None, :] + s_tr[:, None] * np.stack((np.cos(x[..., 3]), np.sin(x[..., 3])), axis=-1)[..., None, :]
    return np.concatenate((car, tr), axis=-2)


def fold_angle(p: VehicleParams, step: float = np.radians(0.25)) -> float:
    """The smallest |hitch| [rad] at which the trailer body touches the car body (geometry only).

    Self-overlap depends on the hitch angle alone, so this one number replaces a polygon test per sample.
    Found by scanning both signs at ``step`` and narrowing the first contact by 64 probes at a time (one array
    test each, where a bisection took forty scalar ones: a planner builds this once per plan); pi when they
    never touch.
    """
    worst = np.pi
    for sign in (1.0, -1.0):
        lo, hi = _first_contact(np.arange(0.0, np.pi, step), sign, p)
        if hi is None:
            continue
        for _ in range(6):  # 0.25 deg / 64**6: below 1e-12 rad
            lo, hi = _first_contact(np.linspace(lo, hi, 65), sign, p)
        worst = min(worst, hi)
    return float(worst)


def _first_contact(angles: np.ndarray, sign: float, p: VehicleParams) -> tuple[float, float | None]:
    """The probes just before and at the first of ``angles`` (ascending) where the bodies touch at hitch
    ``sign * angle``; ``(angles[-1], None)`` when none touches. The first probe is taken as free."""
    x = np.zeros((len(angles), 4))
    x[:, 2] = sign * angles
    hit = self_overlap(x, p)
    hit[0] = False
    if not hit.any():
        return float(angles[-1]), None
    i = int(np.argmax(hit))
    return float(angles[i - 1]), float(angles[i])


def hitch_limit(p: VehicleParams) -> float:
    """The hitch bound every layer respects [rad]: the smaller of ``max_hitch`` and the angle where the bodies touch."""
    return min(p.max_hitch, fold_angle(p) - 1e-6)


@dataclass(frozen=True, slots=True)
class DiscCover:
    """Discs that together cover both body rectangles, placed in body frames."""

    car_offsets: np.ndarray
    """``[Nc]`` disc centres along the car axis from the rear axle [m]."""
    car_radius: float
    """Radius of every car disc [m]."""
    trailer_offsets: np.ndarray
    """``[Nt]`` disc centres along the trailer axis from the trailer axle [m]."""
    trailer_radius: float
    """Radius of every trailer disc [m]."""

    def centres(self, x: np.ndarray, p: VehicleParams) -> np.ndarray:
        """Disc centres ``[..., Nc + Nt, 2]`` for states ``x[..., 4]`` (car discs first).

        :meth:`centres_xy` on whole arrays, in compiled loops
        (:func:`~stack.core.footprint_kernels.disc_centres_into`): the search and the tracker call this thousands
        of times on a few states each, where numpy's per-call overhead was most of the cost (60 us a call).
        """
        x = np.asarray(x, dtype=float)
        flat = np.ascontiguousarray(x.reshape(-1, 4))
        out = np.empty((len(flat), self.count, 2))
        disc_centres_into(flat, p.hitch_offset, p.trailer_wheelbase, self.on_trailer, self.offsets, out)
        return out.reshape(x.shape[:-1] + (self.count, 2))

    @property
    def on_trailer(self) -> np.ndarray:
        """``[Nc + Nt]`` whether each disc (in the order of :meth:`centres`) is on the trailer."""
        return np.arange(self.count) >= len(self.car_offsets)

    @property
    def offsets(self) -> np.ndarray:
        """``[Nc + Nt]`` each disc's centre along its body's axis from that body's axle [m]."""
        return np.concatenate((self.car_offsets, self.trailer_offsets))

    def centres_xy(self, x_r, y_r, psi1, psi2, p: VehicleParams, m: Any = NUMPY_MATH) -> tuple[list, list]:
        """Disc centres as two lists ``(xs, ys)``, car discs first, over any math namespace (numpy or CasADi)."""
        x_t, y_t = trailer_axle_xy(x_r, y_r, psi1, psi2, p, m)
        c1, s1, c2, s2 = m.cos(psi1), m.sin(psi1), m.cos(psi2), m.sin(psi2)
        xs = [x_r + a * c1 for a in self.car_offsets] + [x_t + b * c2 for b in self.trailer_offsets]
        ys = [y_r + a * s1 for a in self.car_offsets] + [y_t + b * s2 for b in self.trailer_offsets]
        return xs, ys

    @property
    def count(self) -> int:
        """Number of discs over both bodies."""
        return len(self.car_offsets) + len(self.trailer_offsets)

    def body_excess(self, p: VehicleParams) -> tuple[float, float]:
        """How far the (car, trailer) discs stand out beyond their body's sides [m]: a disc gap plus this is the
        side's clearance where the disc's closest point lies on the side."""
        return self.car_radius - 0.5 * p.width, self.trailer_radius - 0.5 * p.trailer_width

    def side_offsets(self, p: VehicleParams) -> np.ndarray:
        """``[Nc + Nt]`` :meth:`body_excess` per disc, in the order of :meth:`centres`."""
        car, trailer = self.body_excess(p)
        return np.concatenate((np.full(len(self.car_offsets), car), np.full(len(self.trailer_offsets), trailer)))

    @property
    def radii(self) -> np.ndarray:
        """``[Nc + Nt]`` radii in the order of :meth:`centres`."""
        return np.concatenate((np.full(len(self.car_offsets), self.car_radius),
                               np.full(len(self.trailer_offsets), self.trailer_radius)))


def disc_cover(p: VehicleParams, n_car: int = 4, n_trailer: int = 3) -> DiscCover:
    """``n`` equal discs per body, centred on the body axis, covering its rectangle exactly at the corners."""
    def along(behind: float, ahead: float, n: int, half_width: float) -> tuple[np.ndarray, float]:
        seg = (behind + ahead) / n
        return -behind + seg * (np.arange(n) + 0.5), float(np.hypot(half_width, 0.5 * seg))

    car, rc = along(p.rear_overhang, p.wheelbase + p.front_overhang, n_car, 0.5 * p.width)
    tr, rt = along(p.trailer_rear, p.trailer_front, n_trailer, 0.5 * p.trailer_width)
    return DiscCover(car, rc, tr, rt)
