"""Convex polygons in the plane, vectorised over leading axes.

Polygons are arrays ``[..., n, 2]`` of vertices in counter-clockwise order. Everything here is exact
(no grid), so it can serve as the ground truth for collision and clearance.
"""

from __future__ import annotations

import numpy as np


def rectangles(cx, cy, yaw, ahead, behind, half_width) -> np.ndarray:
    """Oriented rectangles ``[..., 4, 2]`` spanning ``ahead``/``behind`` a reference point along ``yaw``."""
    c, s = np.cos(yaw), np.sin(yaw)
    # Counter-clockwise: front-right, front-left, rear-left, rear-right.
    lon = np.array([ahead, ahead, -behind, -behind])
    lat = np.array([-half_width, half_width, half_width, -half_width])
    cx, cy, c, s = (np.asarray(v)[..., None] for v in (cx, cy, c, s))
    return np.stack((cx + c * lon - s * lat, cy + s * lon + c * lat), axis=-1)


def box_polygon(cx: float, cy: float, length: float, width: float, yaw: float) -> np.ndarray:
    """A ``length x width`` rectangle centred at ``(cx, cy)``, ``[4, 2]`` counter-clockwise."""
    return rectangles(cx, cy, yaw, 0.5 * length, 0.5 * length, 0.5 * width)


def signed_area(poly: np.ndarray) -> float:
    """Shoelace area, positive for counter-clockwise vertex order."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def is_convex(poly: np.ndarray) -> bool:
    """True for a simple convex polygon with counter-clockwise or clockwise vertices and no repeated points."""
    d = np.roll(poly, -1, axis=0) - poly
    if np.any(np.hypot(d[:, 0], d[:, 1]) <= 1e-12):
        return False
    cross = d[:, 0] * np.roll(d[:, 1], -1) - d[:, 1] * np.roll(d[:, 0], -1)
    if not (np.all(cross > -1e-12) or np.all(cross < 1e-12)):
        return False
    # A star polygon winds twice while turning one way: the exterior angles must add up to one turn.
    turn = np.arctan2(cross, np.sum(d * np.roll(d, -1, axis=0), axis=1))
    return bool(abs(abs(np.sum(turn)) - 2 * np.pi) < 1e-6)


def counter_clockwise(poly: np.ndarray) -> np.ndarray:
    """The polygon with its vertices in counter-clockwise order."""
    return poly if signed_area(poly) > 0 else poly[::-1].copy()


def _edge_normals(poly: np.ndarray) -> np.ndarray:
    """Unit outward normals of each edge ``[..., n, 2]`` of counter-clockwise polygons."""
    d = np.roll(poly, -1, axis=-2) - poly
    n = np.stack((d[..., 1], -d[..., 0]), axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def separation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Largest gap between projections of convex polygons ``a`` and ``b`` over their edge normals.

    Positive: separated by at least that much (a lower bound of the distance). Non-positive: they overlap
    and the value is minus the penetration depth (the shortest translation that separates them).
    Shapes broadcast over leading axes.
    """
    na = _edge_normals(a)
    nb = _edge_normals(b)
    lead = np.broadcast_shapes(a.shape[:-2], b.shape[:-2])
    axes = np.concatenate((np.broadcast_to(na, lead + na.shape[-2:]), np.broadcast_to(nb, lead + nb.shape[-2:])), axis=-2)
    pa = np.einsum("...kd,...vd->...kv", axes, np.broadcast_to(a, lead + a.shape[-2:]))
    pb = np.einsum("...kd,...vd->...kv", axes, np.broadcast_to(b, lead + b.shape[-2:]))
    gap = np.maximum(pb.min(axis=-1) - pa.max(axis=-1), pa.min(axis=-1) - pb.max(axis=-1))
    return gap.max(axis=-1)


def _point_segment_distance(p: np.ndarray, s0: np.ndarray, s1: np.ndarray) -> np.ndarray:
    d = s1 - s0
    t = np.clip(np.sum((p - s0) * d, axis=-1) / np.maximum(np.sum(d * d, axis=-1), 1e-300), 0.0, 1.0)
    return np.linalg.norm(p - (s0 + t[..., None] * d), axis=-1)


def _vertex_edge_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest distance from a vertex of ``a`` to an edge of ``b``."""
    p = a[..., :, None, :]
    s0 = b[..., None, :, :]
    s1 = np.roll(b, -1, axis=-2)[..., None, :, :]
    return _point_segment_distance(p, s0, s1).min(axis=(-1, -2))


def signed_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Exact Euclidean distance between convex polygons, negative penetration depth when they overlap."""
    sep = separation(a, b)
    dist = np.minimum(_vertex_edge_distance(a, b), _vertex_edge_distance(b, a))
    return np.where(sep > 0.0, dist, sep)


def points_in_convex(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Whether each point ``[..., 2]`` lies inside (or on) the counter-clockwise convex polygon ``[n, 2]``."""
    d = np.roll(poly, -1, axis=0) - poly
    rel = points[..., None, :] - poly
    cross = d[:, 0] * rel[..., 1] - d[:, 1] * rel[..., 0]
    return np.all(cross >= 0.0, axis=-1)
