"""The one clearance model of both optimisers: each body rectangle's exact clearance from the map.

Two convex outlines that do not overlap are nearest at a vertex of one of them, so a body's clearance is the
smallest of its terms (:mod:`stack.core.obstacle_kernels`):

- ``4 F`` corner terms: each corner of the body on the affine models of its F nearest obstacles (polygons or map
  edges), made where the terms were found. Exact there; the signed distance to a convex obstacle is convex, so
  a model never promises more than that obstacle leaves, wherever the corner goes;
- ``K`` vertex terms: the body rectangle's signed distance to each of its K nearest obstacle vertices, evaluated
  by the optimiser itself at every iterate (exact everywhere).

Per body, one row: a soft minimum of its terms, shifted by their smallest (so it stays finite wherever an
iterate goes).

Where the outlines overlap the terms still read negative wherever a corner is inside an obstacle or an obstacle
vertex inside the body, but a body lying across a thin wall with neither (a state no motion from a clear one
reaches without passing through contact) reads clear: the plant's exact polygon test and the refinement's check
decide contact, never these rows. It reads low by at most ``ln(4 F + K) / sharpness`` where all terms tie, by ``ln(2) / sharpness``
where two do (a side along a wall), and by nothing where one term is nearest by more than a few
``1 / sharpness``. The refinement (``planning``) and the tracker (``control``) both build their rows from
:func:`rows_function` and fill its parameters from :class:`ExactTerms`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from stack.core.footprint import body_extents
from stack.core.kinematics import NUMPY_MATH, casadi_math, trailer_axle_xy
from stack.core.obstacle_index import ObstacleIndex
from stack.core.obstacle_kernels import soft_rows_into
from stack.core.vehicle import VehicleParams
from stack.optim.blocks import rig_from, rig_symbol, soft_min, soft_min_np, with_lengths

FEATURES = 1
"""Obstacles per corner: the nearest. A corner in a nook (a bay's end wall and its side) sees one of them, and the
other corners and the vertex terms (the nook's own vertex among them) the rest; the terms are found again at each
linearisation. Two per corner made the refinement a fifth slower and the tracker's generated code half as large
again, and refined the same plans to the same clearance (measured on six walled bays, docks and kerbs)."""


@dataclass(frozen=True, slots=True)
class TermCounts:
    """How many terms a body's row has: ``features`` per corner and ``points`` vertices."""

    features: int = FEATURES
    """Obstacle models per body corner."""
    points: int = 4
    """Obstacle vertices per body."""

    @property
    def corner_slots(self) -> int:
        """Corner models over both bodies (each ``(g_x, g_y, a)``)."""
        return 2 * 4 * self.features

    @property
    def point_slots(self) -> int:
        """Vertices over both bodies (each ``(x, y)``)."""
        return 2 * self.points


def rectangle_sdf(ax, ay, c, s, ahead: float, behind: float, half_width: float, px, py, m: Any = NUMPY_MATH,
                  corner_region=None):
    """Signed distance [m] from the point ``(px, py)`` to the rectangle reaching ``ahead`` and ``behind`` its axle
    ``(ax, ay)`` along the heading ``(c, s)`` and ``half_width`` to each side; negative inside. Over any math
    namespace (numpy arrays broadcast; CasADi symbols, then ``corner_region`` is ``casadi.if_else``).

    Exact, and once differentiable wherever the point is not inside: beside a side the distance is the offset
    across that side, which has the side's unit normal as its gradient on both sides of the outline; only in a
    corner's region is it the Euclidean norm of both offsets, which are positive there (a norm written out
    everywhere has no gradient on the outline, and its rounded forms a band of vanishing gradient along it, in
    which IPOPT was seen to cycle for its whole iteration cap).
    """
    dx, dy = px - ax, py - ay
    along = c * dx + s * dy - 0.5 * (ahead - behind)
    across = c * dy - s * dx
    qx = m.fmax(along, -along) - 0.5 * (ahead + behind)
    qy = m.fmax(across, -across) - half_width
    ox, oy = m.fmax(qx, 0.0), m.fmax(qy, 0.0)
    inside = m.fmin(m.fmax(qx, qy), 0.0)
    if corner_region is None:  # numpy: both branches, then the one that holds
        return np.where(np.minimum(ox, oy) > 0.0, np.sqrt(ox * ox + oy * oy), ox + oy) + inside
    return corner_region(m.fmin(ox, oy) > 0.0, m.sqrt(ox * ox + oy * oy), ox + oy) + inside


def _corners(ax, ay, c, s, ahead: float, behind: float, half_width: float) -> list:
    """The rectangle's corners as in :func:`stack.core.footprint_kernels._rectangle_into` (front-right,
    front-left, rear-left, rear-right)."""
    out = []
    for k in range(4):
        lon = ahead if k < 2 else -behind
        lat = half_width if k in (1, 2) else -half_width
        out.append((ax + c * lon - s * lat, ay + s * lon + c * lat))
    return out


def body_terms(x_r, y_r, psi1, psi2, corners, points, p: VehicleParams, counts: TermCounts,
               m: Any = NUMPY_MATH) -> tuple[list, list]:
    """``(car, trailer)``: each body's terms at the state, ``corners[3, 8 F]`` the corner models (body, corner,
    feature order: :class:`ExactTerms` lays them out so) and ``points[2, 2 K]`` the vertices (the car's K first)."""
    tx, ty = trailer_axle_xy(x_r, y_r, psi1, psi2, p, m)
    f, k = counts.features, counts.points
    out = []
    for body, ((ax, ay, yaw), ext) in enumerate(zip(((x_r, y_r, psi1), (tx, ty, psi2)), body_extents(p))):
        c, s = m.cos(yaw), m.sin(yaw)
        ahead, behind, half_width = ext
        terms = []
        for j, (cx, cy) in enumerate(_corners(ax, ay, c, s, ahead, behind, half_width)):
            for q in range(f):
                col = (body * 4 + j) * f + q
                terms.append(corners[0, col] * cx + corners[1, col] * cy + corners[2, col])
        for q in range(body * k, (body + 1) * k):
            terms.append(rectangle_sdf(ax, ay, c, s, ahead, behind, half_width, points[0, q], points[1, q], m,
                                       None if m is NUMPY_MATH else ca.if_else))
        out.append(terms)
    return out[0], out[1]


def stable_soft_min(values: list, sharpness: float):
    """``least - log(sum(exp(-k (v - least)))) / k`` with ``least`` the smallest value (by ``if_else``: inline code
    rather than libm calls): finite for any finite values, and its value and derivatives do not depend on which
    term is the least."""
    least = values[0]
    for v in values[1:]:
        least = ca.if_else(v < least, v, least)
    return soft_min(values, least, sharpness)


EXPONENT_CAP = 600.0
"""The shifted soft-min's exponents are capped here (``exp(709)`` overflows): a term metres below the shift, where a
trial step of a line search may put an affine corner model, gives a large finite row instead of inf and NaN
derivatives."""


def _clamped_soft_min(values: list, shift, sharpness: float):
    """:func:`stack.optim.blocks.soft_min` with every exponent capped at :data:`EXPONENT_CAP` (the same value
    wherever no term is more than ``EXPONENT_CAP / sharpness`` below the shift)."""
    return shift - ca.log(sum(ca.exp(ca.fmin(-sharpness * (v - shift), EXPONENT_CAP)) for v in values)) / sharpness


def rows_function(counts: TermCounts, sharpness: float, shifted: bool = False,
                  geometry: bool = False) -> ca.Function:
    """``(x[4], corners[3, 8 F], points[2, 2 K], rig[R]) -> [2]``: each body's soft-min clearance [m] at the rig
    state ``x`` from its terms (see the module docstring), the rig's bodies from the rig vector ``rig``
    (:func:`stack.optim.blocks.rig_values`).

    ``shifted``: the soft-min's shift is a further input ``shift[2]`` before ``rig`` (any value near each body's
    smallest term, :attr:`StageTerms.least` at the guess) instead of the terms' own minimum. The tracker's problem
    is inlined stage by stage into generated code, where the minimum's chain of comparisons and its derivatives grew
    the code by half (measured); its iterates stay near its guess, where the shift keeps the exponentials in range.
    ``geometry``: the lengths (hitch offset, trailer wheelbase) are a last input ``lengths[2]`` that replaces the
    rig's.
    """
    x, rig = ca.SX.sym("x", 4), rig_symbol()
    corners, points = ca.SX.sym("corners", 3, counts.corner_slots), ca.SX.sym("points", 2, counts.point_slots)
    lengths = ca.SX.sym("lengths", 2)
    p = with_lengths(rig_from(rig), lengths) if geometry else rig_from(rig)
    car, trailer = body_terms(x[0], x[1], x[2], x[3], corners, points, p, counts, casadi_math())
    extra, extra_names = ([rig, lengths], ["rig", "lengths"]) if geometry else ([rig], ["rig"])
    if shifted:
        shift = ca.SX.sym("shift", 2)
        rows = ca.vertcat(_clamped_soft_min(car, shift[0], sharpness), _clamped_soft_min(trailer, shift[1], sharpness))
        return ca.Function("body_clearance", [x, corners, points, shift] + extra, [rows],
                           ["x", "corners", "points", "shift"] + extra_names, ["clearance"])
    rows = ca.vertcat(stable_soft_min(car, sharpness), stable_soft_min(trailer, sharpness))
    return ca.Function("body_clearance", [x, corners, points] + extra, [rows], ["x", "corners", "points"] + extra_names,
                       ["clearance"])


@dataclass(frozen=True, slots=True)
class StageTerms:
    """The terms' parameters at ``N`` stages, in the layout of :func:`rows_function`, and the rows there."""

    corners: np.ndarray
    """``[N, 8 F, 3]`` the corner models (body, corner, feature order)."""
    points: np.ndarray
    """``[N, 2 K, 2]`` the vertices (the car's K first)."""
    rows: np.ndarray
    """``[N, 2]`` each body's soft-min clearance at the states the terms were found at [m]."""
    least: np.ndarray
    """``[N, 2]`` each body's smallest term there: its exact clearance within the reach of the terms [m]."""


@dataclass(frozen=True, slots=True)
class ExactTerms:
    """Finds the terms of both bodies on one map (:class:`stack.core.obstacle_index.ObstacleIndex`)."""

    index: ObstacleIndex
    """The map's obstacles."""
    vehicle: VehicleParams
    """The rig the optimiser believes in."""
    counts: TermCounts
    """Terms per body."""
    sharpness: float
    """Soft-min sharpness [1/m]."""

    def at(self, states: np.ndarray) -> StageTerms:
        """The terms at ``states[N, 4]`` and the rows they give there."""
        t = self.index.terms(states, self.vehicle, self.counts.features, self.counts.points)
        n = len(t.corner_models)
        rows, least = np.empty((n, 2)), np.empty((n, 2))
        soft_rows_into(t.corner_values, t.point_values, self.sharpness, rows, least)
        bad = ~np.isfinite(np.reshape(states, (n, 4))).all(axis=1)
        rows[bad] = least[bad] = np.nan  # the kernels' comparisons pass NaN by: a non-finite state is not clear
        return StageTerms(t.corner_models.reshape(n, self.counts.corner_slots, 3),
                          t.points.reshape(n, self.counts.point_slots, 2), rows, least)

    def rows(self, states: np.ndarray, terms: StageTerms) -> np.ndarray:
        """``[N, 2]`` the rows that ``terms`` (found elsewhere) give at ``states[N, 4]``: what the optimiser sees."""
        x = np.asarray(states, dtype=float)
        corners = np.transpose(terms.corners, (2, 1, 0))  # [3, 8 F, N]: indexed as the symbols are
        points = np.transpose(terms.points, (2, 1, 0))  # [2, 2 K, N]
        bodies = body_terms(x[:, 0], x[:, 1], x[:, 2], x[:, 3], corners, points, self.vehicle, self.counts)
        return np.stack([soft_min_np(np.stack(np.broadcast_arrays(*body), axis=-1), self.sharpness)
                         for body in bodies], axis=1)
